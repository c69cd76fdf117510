//! Range checks of an [`AeroConfig`] ([`AeroConfig::validate`]), table by table, and
//! the clearance of its lattice above the ground plane (which needs the mesh, hence
//! this module sits above both [`crate::config`] and [`crate::geometry`]).

use crate::config::{
    AeroConfig, CamberConfig, ChordConfig, CoreConfig, GustConfig, LoadsConfig, MotionConfig,
    SummationConfig, SurfaceConfig, TimeConfig,
};
use crate::error::AeroError;
use crate::geometry::build_mesh;

pub(crate) fn check_pos(field: &str, v: f64) -> Result<(), AeroError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(AeroError::invalid(field, v, "finite and > 0"))
    }
}

fn check_range(field: &str, v: f64, lo: f64, hi: f64) -> Result<(), AeroError> {
    if v.is_finite() && v > lo && v < hi {
        Ok(())
    } else {
        Err(AeroError::invalid(field, v, &format!("in ({lo}, {hi})")))
    }
}

fn check_finite3(field: &str, v: &[f64; 3]) -> Result<(), AeroError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(AeroError::invalid(field, format!("{v:?}"), "finite"))
    }
}

impl AeroConfig {
    /// Check every field; the first fault found is returned, naming the field.
    pub fn validate(&self) -> Result<(), AeroError> {
        check_surface(&self.surface)?;
        check_pos("flow.speed", self.flow.speed)?;
        check_pos("flow.density", self.flow.density)?;
        check_dynamic_pressure(self.flow.speed, self.flow.density)?;
        check_motion(&self.motion)?;
        if let Some(g) = &self.ground {
            check_pos("ground.height", g.height)?;
        }
        let sf = self.wake.shed_fraction();
        if !(sf.is_finite() && (0.0..=1.0).contains(&sf)) {
            return Err(AeroError::invalid("wake.shed_fraction", sf, "in [0, 1]"));
        }
        if self.wake.max_rows() == Some(0) {
            return Err(AeroError::invalid("wake.max_rows", 0, ">= 1"));
        }
        if self.wake.freeze_after() == Some(0) {
            return Err(AeroError::invalid("wake.freeze_after", 0, ">= 1"));
        }
        if let Some(r) = self.core.radius() {
            let panel = build_mesh(self)?.smallest_edge();
            if !(r.is_finite() && r > 0.0 && r <= panel) {
                return Err(AeroError::invalid(
                    "core.radius",
                    r,
                    &format!(
                        "in (0, {:.4}] m, the smallest panel edge (default {} of it)",
                        panel,
                        CoreConfig::PANEL_FRACTION
                    ),
                ));
            }
        }
        check_summation(&self.summation)?;
        check_gust(&self.gust, self.flow.speed)?;
        check_time(&self.time)?;
        check_loads(&self.loads)?;
        self.check_ground_clearance()
    }

    /// Every lattice node above the ground plane (when there is one).
    fn check_ground_clearance(&self) -> Result<(), AeroError> {
        if self.ground.is_some() {
            let mesh = build_mesh(self)?;
            for (i, p) in mesh.nodes.iter().enumerate() {
                if p[2] <= 0.0 {
                    return Err(AeroError::invalid(
                        "ground.height",
                        format!("node {i} at z = {}", p[2]),
                        "every surface node above the ground plane (z > 0)",
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The load coefficients divide by the dynamic pressure: it must be a normal
/// positive number, not one that underflows to zero or overflows (a speed of
/// 1e-300 m/s or 1e200 m/s passes the range checks of speed and density alone).
fn check_dynamic_pressure(speed: f64, density: f64) -> Result<(), AeroError> {
    let q = 0.5 * density * speed * speed;
    if q.is_normal() {
        Ok(())
    } else {
        Err(AeroError::invalid(
            "flow.speed",
            speed,
            &format!("a speed whose dynamic pressure 1/2 rho U^2 (rho = {density}) is a finite number > 0"),
        ))
    }
}

/// The treecode's tolerance within the range its (theta, order) table covers.
fn check_summation(s: &SummationConfig) -> Result<(), AeroError> {
    if let SummationConfig::Tree { tolerance } = *s {
        let (lo, hi) = SummationConfig::TOLERANCE_RANGE;
        if !(tolerance.is_finite() && (lo..=hi).contains(&tolerance)) {
            return Err(AeroError::invalid(
                "summation.tolerance",
                tolerance,
                &format!(
                    "in [{lo:e}, {hi:e}] (default {:e}), or summation.kind = \"direct\"",
                    SummationConfig::DEFAULT_TOLERANCE
                ),
            ));
        }
    }
    Ok(())
}

/// The `[surface]` table: chord distribution, planform angles, camber and panel counts.
fn check_surface(s: &SurfaceConfig) -> Result<(), AeroError> {
    match &s.chord {
        ChordConfig::Linear { root, tip } => {
            check_pos("surface.chord.root", *root)?;
            check_pos("surface.chord.tip", *tip)?;
        }
        ChordConfig::Table { eta, chord } => {
            if eta.len() < 2 || eta.len() != chord.len() {
                return Err(AeroError::invalid(
                    "surface.chord.eta",
                    format!("{} stations, {} chords", eta.len(), chord.len()),
                    ">= 2 stations, as many chords as stations",
                ));
            }
            let ok = eta.first() == Some(&0.0)
                && eta.last() == Some(&1.0)
                && eta.windows(2).all(|w| w[1] > w[0]);
            if !ok {
                return Err(AeroError::invalid(
                    "surface.chord.eta",
                    format!("{eta:?}"),
                    "strictly increasing from 0 to 1",
                ));
            }
            for c in chord {
                check_pos("surface.chord.chord", *c)?;
            }
        }
    }
    check_pos("surface.span", s.span)?;
    check_range("surface.sweep_deg", s.sweep_deg, -60.0, 60.0)?;
    check_range("surface.dihedral_deg", s.dihedral_deg, -30.0, 30.0)?;
    check_range("surface.twist_tip_deg", s.twist_tip_deg, -20.0, 20.0)?;
    check_range("surface.incidence_deg", s.incidence_deg, -30.0, 30.0)?;
    if !(s.pitch_axis.is_finite() && (0.0..=1.0).contains(&s.pitch_axis)) {
        return Err(AeroError::invalid(
            "surface.pitch_axis",
            s.pitch_axis,
            "in [0, 1]",
        ));
    }
    check_finite3("surface.origin", &s.origin)?;
    if let CamberConfig::Naca4 {
        max_camber,
        position,
    } = s.camber
    {
        if !(max_camber.is_finite() && (0.0..=0.1).contains(&max_camber)) {
            return Err(AeroError::invalid(
                "surface.camber.max_camber",
                max_camber,
                "in [0, 0.1]",
            ));
        }
        check_range("surface.camber.position", position, 0.0, 1.0)?;
    }
    if s.nc < 1 {
        return Err(AeroError::invalid("surface.nc", s.nc, ">= 1"));
    }
    if s.ns < 1 {
        return Err(AeroError::invalid("surface.ns", s.ns, ">= 1"));
    }
    let panels = s.nc.saturating_mul(s.ns);
    if panels > MAX_PANELS {
        return Err(AeroError::invalid(
            "surface.nc x surface.ns",
            format!("{} x {} = {panels} panels", s.nc, s.ns),
            &format!(
                "at most {MAX_PANELS} panels (the dense influence matrix of {panels} panels \
                 would take {:.1e} bytes)",
                8.0 * panels as f64 * panels as f64
            ),
        ));
    }
    Ok(())
}

/// The most panels of a lattice: its dense influence matrix and LU factor (10 000
/// panels: 800 MB each).
pub const MAX_PANELS: usize = 10_000;

/// The most aero steps of a run (each keeps a wake row; 1e6 steps of a 16-panel span
/// are already 16 million wake rings).
pub const MAX_STEPS: f64 = 1e6;

/// The `[motion]` table: amplitudes, frequency and tables.
fn check_motion(motion: &MotionConfig) -> Result<(), AeroError> {
    match motion {
        MotionConfig::Fixed => {}
        MotionConfig::Harmonic {
            heave_amplitude,
            pitch_amplitude_deg,
            pitch_phase_deg,
            omega,
            reduced_frequency,
            pivot,
        } => {
            if !(heave_amplitude.is_finite() && *heave_amplitude >= 0.0) {
                return Err(AeroError::invalid(
                    "motion.heave_amplitude",
                    heave_amplitude,
                    "finite and >= 0",
                ));
            }
            if !(pitch_amplitude_deg.is_finite() && (0.0..30.0).contains(pitch_amplitude_deg)) {
                return Err(AeroError::invalid(
                    "motion.pitch_amplitude_deg",
                    pitch_amplitude_deg,
                    "in [0, 30)",
                ));
            }
            if !pitch_phase_deg.is_finite() {
                return Err(AeroError::invalid(
                    "motion.pitch_phase_deg",
                    pitch_phase_deg,
                    "finite",
                ));
            }
            match (omega, reduced_frequency) {
                (Some(w), None) => check_pos("motion.omega", *w)?,
                (None, Some(k)) => check_pos("motion.reduced_frequency", *k)?,
                _ => {
                    return Err(AeroError::invalid(
                        "motion.omega",
                        format!("omega {omega:?}, reduced_frequency {reduced_frequency:?}"),
                        "exactly one of omega and reduced_frequency",
                    ))
                }
            }
            if let Some(p) = pivot {
                check_finite3("motion.pivot", p)?;
            }
        }
        MotionConfig::Table {
            time,
            heave,
            pitch_deg,
            pivot,
        } => {
            if time.len() < 2 || !time.windows(2).all(|w| w[1] > w[0]) {
                return Err(AeroError::invalid(
                    "motion.time",
                    format!("{time:?}"),
                    ">= 2 strictly increasing times",
                ));
            }
            if heave.len() != time.len() {
                return Err(AeroError::invalid(
                    "motion.heave",
                    format!("{} entries", heave.len()),
                    &format!("{} entries (one per time)", time.len()),
                ));
            }
            if !pitch_deg.is_empty() && pitch_deg.len() != time.len() {
                return Err(AeroError::invalid(
                    "motion.pitch_deg",
                    format!("{} entries", pitch_deg.len()),
                    &format!("0 or {} entries", time.len()),
                ));
            }
            if heave.iter().chain(pitch_deg).any(|v| !v.is_finite()) {
                return Err(AeroError::invalid("motion.heave", "non-finite", "finite"));
            }
            if let Some(p) = pivot {
                check_finite3("motion.pivot", p)?;
            }
        }
    }
    Ok(())
}

/// F_g given, or the flight profile it follows from (not both).
fn check_alleviation(
    alleviation: Option<f64>,
    profile: Option<&crate::config::FlightProfile>,
) -> Result<(), AeroError> {
    match (alleviation, profile) {
        (Some(_), Some(_)) => Err(AeroError::invalid(
            "gust.alleviation",
            "given with gust.profile",
            "one of them: F_g itself, or the flight profile it follows from",
        )),
        (Some(f), None) if !(f.is_finite() && f > 0.0 && f <= 1.0) => {
            Err(AeroError::invalid("gust.alleviation", f, "in (0, 1]"))
        }
        (None, Some(p)) => {
            check_pos("gust.profile.zmo", p.zmo)?;
            check_pos("gust.profile.mtow", p.mtow)?;
            for (field, m) in [("gust.profile.mlw", p.mlw), ("gust.profile.mzfw", p.mzfw)] {
                if !(m.is_finite() && m > 0.0 && m <= p.mtow) {
                    return Err(AeroError::invalid(field, m, "in (0, mtow] kg"));
                }
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// The `[gust]` table; `u` is the free-stream speed, which bounds the amplitudes.
fn check_gust(gust: &GustConfig, u: f64) -> Result<(), AeroError> {
    match gust {
        GustConfig::None => {}
        GustConfig::SharpEdged { amplitude, x0 } => {
            check_range("gust.amplitude", *amplitude, -u, u)?;
            check_range("gust.x0", *x0, f64::NEG_INFINITY, f64::INFINITY)?;
        }
        GustConfig::OneMinusCosine {
            gradient,
            u_ref,
            alleviation,
            altitude,
            profile,
            x0,
            allow_any_gradient,
        } => {
            if *allow_any_gradient {
                check_pos("gust.gradient", *gradient)?;
            } else if !(gradient.is_finite() && (9.0..=107.0).contains(gradient)) {
                return Err(AeroError::invalid(
                    "gust.gradient",
                    gradient,
                    "in [9, 107] m (CS-25.341) unless allow_any_gradient = true",
                ));
            }
            if let Some(u) = u_ref {
                check_pos("gust.u_ref", *u)?;
            }
            if !(altitude.is_finite() && (0.0..=crate::gust::FT_60000).contains(altitude)) {
                return Err(AeroError::invalid(
                    "gust.altitude",
                    altitude,
                    "in [0, 18288] m (CS-25.341(a)(5): up to 60000 ft)",
                ));
            }
            check_alleviation(*alleviation, profile.as_ref())?;
            check_range("gust.x0", *x0, f64::NEG_INFINITY, f64::INFINITY)?;
        }
        GustConfig::Sinusoidal {
            amplitude,
            wavelength,
            x0,
        } => {
            check_range("gust.amplitude", *amplitude, -u, u)?;
            check_pos("gust.wavelength", *wavelength)?;
            check_range("gust.x0", *x0, f64::NEG_INFINITY, f64::INFINITY)?;
        }
    }
    Ok(())
}

/// The `[time]` table.
fn check_time(time: &TimeConfig) -> Result<(), AeroError> {
    if let Some(dt) = time.dt {
        check_pos("time.dt", dt)?;
    }
    if let (Some(_), Some(_)) = (time.steps, time.t_end) {
        return Err(AeroError::invalid(
            "time.steps",
            "both steps and t_end",
            "at most one of steps and t_end",
        ));
    }
    if time.steps == Some(0) {
        return Err(AeroError::invalid("time.steps", 0, ">= 1"));
    }
    if let Some(n) = time.steps.filter(|&n| n as f64 > MAX_STEPS) {
        return Err(AeroError::invalid(
            "time.steps",
            n,
            &format!("1 ..= {MAX_STEPS:e} aero steps"),
        ));
    }
    if let (Some(dt), Some(t)) = (time.dt, time.t_end) {
        if t / dt > MAX_STEPS {
            return Err(AeroError::invalid(
                "time.t_end / time.dt",
                format!("{t} s / {dt} s = {:.3e} steps", t / dt),
                &format!("at most {MAX_STEPS:e} aero steps"),
            ));
        }
    }
    if let Some(t) = time.t_end {
        check_pos("time.t_end", t)?;
    }
    Ok(())
}

/// The `[loads]` table.
fn check_loads(loads: &LoadsConfig) -> Result<(), AeroError> {
    if let Some(p) = &loads.moment_ref {
        check_finite3("loads.moment_ref", p)?;
    }
    if let Some(a) = loads.ref_area {
        check_pos("loads.ref_area", a)?;
    }
    if let Some(c) = loads.ref_chord {
        check_pos("loads.ref_chord", c)?;
    }
    Ok(())
}
