//! Serde configuration of an aero case (the `[aero]` table of a wingdyn case file).
//!
//! Every field is in SI units (angles in degrees where the name ends in `_deg`).
//! `validate()` checks ranges and names the offending field.

use serde::{Deserialize, Serialize};

use crate::error::AeroError;

/// Complete UVLM case: one lifting surface, the flow, its motion, ground, wake,
/// vortex core, gust, time stepping, load references and output options.
///
/// # Example
/// ```
/// let cfg = wingdyn_aero::AeroConfig::from_toml_str(
///     "[surface]\nspan = 4.0\nnc = 4\nns = 8\nincidence_deg = 5.0\n[time]\nsteps = 10\n",
/// )
/// .unwrap();
/// cfg.validate().unwrap();
/// let history = wingdyn_aero::run_prescribed(&cfg).unwrap();
/// assert!(history.cl.last().unwrap() > &0.1);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct AeroConfig {
    /// Lifting-surface planform and mesh.
    pub surface: SurfaceConfig,
    /// Free stream.
    pub flow: FlowConfig,
    /// Prescribed rigid motion (ignored when lattice nodes are driven from outside).
    pub motion: MotionConfig,
    /// Ground plane z = 0; `None` means free air.
    pub ground: Option<GroundConfig>,
    /// Wake model.
    pub wake: WakeConfig,
    /// Vortex core model.
    pub core: CoreConfig,
    /// Gust field.
    pub gust: GustConfig,
    /// Time stepping.
    pub time: TimeConfig,
    /// Reference quantities for coefficients and moments.
    pub loads: LoadsConfig,
    /// What the history keeps.
    pub output: OutputConfig,
}

/// Spanwise chord distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ChordConfig {
    /// Linear taper from the root chord to the tip chord (m).
    Linear {
        /// Root chord, m (> 0).
        root: f64,
        /// Tip chord, m (> 0).
        tip: f64,
    },
    /// Table of chord against eta = |y| / (b/2), linearly interpolated.
    Table {
        /// Spanwise stations eta in [0, 1], strictly increasing, first 0 and last 1.
        eta: Vec<f64>,
        /// Chord at each station, m (> 0).
        chord: Vec<f64>,
    },
}

impl Default for ChordConfig {
    fn default() -> Self {
        ChordConfig::Linear {
            root: 1.0,
            tip: 1.0,
        }
    }
}

/// Mean-surface shape of the sections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CamberConfig {
    /// Flat plate.
    #[default]
    Flat,
    /// NACA 4-digit mean line, e.g. 2412: `max_camber = 0.02`, `position = 0.4`.
    Naca4 {
        /// Maximum camber as a fraction of chord, in [0, 0.1].
        max_camber: f64,
        /// Chordwise position of the maximum camber as a fraction of chord, in (0, 1).
        position: f64,
    },
}

/// Distribution of the lattice lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Spacing {
    /// Equal intervals.
    #[default]
    Uniform,
    /// Cosine clustering at both ends (chordwise: leading and trailing edge; spanwise: tips).
    Cosine,
}

/// Planform and lattice of the lifting surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SurfaceConfig {
    /// Chord distribution. Default linear 1 m to 1 m.
    pub chord: ChordConfig,
    /// Full span b tip to tip, m (> 0). Default 4.
    pub span: f64,
    /// Leading-edge sweep, degrees, in (-60, 60). Default 0.
    pub sweep_deg: f64,
    /// Dihedral, degrees, in (-30, 30). Default 0.
    pub dihedral_deg: f64,
    /// Geometric twist at the tip (linear from 0 at the root), degrees, nose up positive,
    /// in (-20, 20). Default 0.
    pub twist_tip_deg: f64,
    /// Incidence (geometric angle of attack), degrees, nose up positive, in (-30, 30). Default 0.
    pub incidence_deg: f64,
    /// Chordwise position of the spanwise pitch axis (incidence, twist, pitch motion) as
    /// a fraction of the local chord, in [0, 1]. Default 0.25.
    pub pitch_axis: f64,
    /// Position of the root leading edge before rotation, m. Default [0, 0, 0].
    pub origin: [f64; 3],
    /// Mean-surface shape. Default flat.
    pub camber: CamberConfig,
    /// Chordwise panels, >= 1. Default 4.
    pub nc: usize,
    /// Spanwise panels (of the modelled part), >= 1. Default 16.
    pub ns: usize,
    /// Chordwise spacing. Default uniform.
    pub chord_spacing: Spacing,
    /// Spanwise spacing. Default uniform.
    pub span_spacing: Spacing,
    /// Model only the right half (y >= 0) with a mirror image across y = 0. Default false.
    pub symmetry: bool,
}

impl Default for SurfaceConfig {
    fn default() -> Self {
        SurfaceConfig {
            chord: ChordConfig::default(),
            span: 4.0,
            sweep_deg: 0.0,
            dihedral_deg: 0.0,
            twist_tip_deg: 0.0,
            incidence_deg: 0.0,
            pitch_axis: 0.25,
            origin: [0.0; 3],
            camber: CamberConfig::Flat,
            nc: 4,
            ns: 16,
            chord_spacing: Spacing::Uniform,
            span_spacing: Spacing::Uniform,
            symmetry: false,
        }
    }
}

/// Free stream V_inf = (speed, 0, 0) in the ground-fixed frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlowConfig {
    /// Free-stream speed U, m/s (> 0). Default 10.
    pub speed: f64,
    /// Air density rho, kg/m^3 (> 0). Default 1.225.
    pub density: f64,
}

impl Default for FlowConfig {
    fn default() -> Self {
        FlowConfig {
            speed: 10.0,
            density: 1.225,
        }
    }
}

/// Prescribed rigid motion of the surface: heave h(t) along +z and pitch theta(t)
/// (nose up positive) about a spanwise axis through `pivot`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MotionConfig {
    /// No motion: steady translation through the air.
    #[default]
    Fixed,
    /// h = h0 sin(omega t), theta = theta0 sin(omega t + phase).
    Harmonic {
        /// Heave amplitude h0, m (>= 0, z positive up).
        #[serde(default)]
        heave_amplitude: f64,
        /// Pitch amplitude theta0, degrees, in [0, 30).
        #[serde(default)]
        pitch_amplitude_deg: f64,
        /// Phase of pitch ahead of heave, degrees.
        #[serde(default)]
        pitch_phase_deg: f64,
        /// Circular frequency omega, rad/s (> 0). Give this or `reduced_frequency`.
        #[serde(default)]
        omega: Option<f64>,
        /// Reduced frequency k = omega c_ref / (2 U) (> 0); omega = 2 U k / c_ref.
        #[serde(default)]
        reduced_frequency: Option<f64>,
        /// Pitch axis point, m. Default: the root pitch-axis point.
        #[serde(default)]
        pivot: Option<[f64; 3]>,
    },
    /// Tables of heave (m) and pitch (degrees) against time (s), linearly interpolated
    /// (held constant outside the table); the rates are the linearly interpolated
    /// central-difference slopes at the table times (continuous).
    Table {
        /// Times, s, strictly increasing, at least 2.
        time: Vec<f64>,
        /// Heave at each time, m.
        heave: Vec<f64>,
        /// Pitch at each time, degrees (empty: no pitch).
        #[serde(default)]
        pitch_deg: Vec<f64>,
        /// Pitch axis point, m. Default: the root pitch-axis point.
        #[serde(default)]
        pivot: Option<[f64; 3]>,
    },
}

/// Ground plane at z = 0 (image method).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundConfig {
    /// Height of the surface above the ground: added to every z of the mesh, m (> 0).
    /// With the default origin this is the height of the root pitch-axis point.
    pub height: f64,
}

/// Wake model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum WakeConfig {
    /// Wake nodes convect with the free stream only.
    Prescribed {
        /// Keep at most this many wake rows (oldest dropped), >= 1. Default unlimited.
        #[serde(default)]
        max_rows: Option<usize>,
        /// Newest wake line placed at this fraction of the trailing edge's travel in the
        /// step, in [0, 1]. Default 0.25 (Katz & Plotkin 13.12 suggest 0.2-0.3).
        #[serde(default = "default_shed_fraction")]
        shed_fraction: f64,
    },
    /// Every wake node moves with the local velocity (Adams-Bashforth 2).
    Free {
        /// Keep at most this many wake rows, >= 1. Default unlimited.
        #[serde(default)]
        max_rows: Option<usize>,
        /// Rows older than this many steps convect with the free stream only (frozen far
        /// wake), >= 1. Default: never frozen.
        #[serde(default)]
        freeze_after: Option<usize>,
        /// See the prescribed variant. Default 0.25.
        #[serde(default = "default_shed_fraction")]
        shed_fraction: f64,
    },
}

fn default_shed_fraction() -> f64 {
    0.25
}

impl Default for WakeConfig {
    fn default() -> Self {
        WakeConfig::Free {
            max_rows: None,
            freeze_after: None,
            shed_fraction: 0.25,
        }
    }
}

impl WakeConfig {
    /// Maximum number of wake rows kept.
    pub fn max_rows(&self) -> Option<usize> {
        match self {
            WakeConfig::Prescribed { max_rows, .. } | WakeConfig::Free { max_rows, .. } => {
                *max_rows
            }
        }
    }
    /// Fraction of the trailing edge's travel at which the newest wake line sits.
    pub fn shed_fraction(&self) -> f64 {
        match self {
            WakeConfig::Prescribed { shed_fraction, .. }
            | WakeConfig::Free { shed_fraction, .. } => *shed_fraction,
        }
    }
    /// True for the free wake.
    pub fn is_free(&self) -> bool {
        matches!(self, WakeConfig::Free { .. })
    }
    /// Age in steps beyond which free-wake rows convect with the free stream only.
    pub fn freeze_after(&self) -> Option<usize> {
        match self {
            WakeConfig::Free { freeze_after, .. } => *freeze_after,
            WakeConfig::Prescribed { .. } => None,
        }
    }
}

/// Vortex core model (applied to every segment: wing, wake and images).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CoreConfig {
    /// Vatistas n = 2: v = Gamma h / (2 pi sqrt(r_c^4 + h^4)).
    Vatistas {
        /// Core radius r_c, m (> 0).
        radius: f64,
    },
    /// Lamb-Oseen: v = Gamma / (2 pi h) (1 - exp(-1.25643 h^2 / r_c^2)).
    LambOseen {
        /// Core radius r_c, m (> 0).
        radius: f64,
    },
    /// Rankine-type cut-off: no induced velocity within distance r_c of the segment line.
    CutOff {
        /// Cut-off radius r_c, m (> 0).
        radius: f64,
    },
}

impl Default for CoreConfig {
    fn default() -> Self {
        CoreConfig::Vatistas { radius: 0.02 }
    }
}

impl CoreConfig {
    /// The core radius, m.
    pub fn radius(&self) -> f64 {
        match *self {
            CoreConfig::Vatistas { radius }
            | CoreConfig::LambOseen { radius }
            | CoreConfig::CutOff { radius } => radius,
        }
    }
}

/// Vertical gust field w(s), s = x0 + U t - x the distance penetrated behind the gust
/// front, which starts at x = x0 and convects with the free stream. w > 0 is upward.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum GustConfig {
    /// No gust.
    #[default]
    None,
    /// w = amplitude for s >= 0.
    SharpEdged {
        /// Gust velocity, m/s (finite, |w| < speed).
        amplitude: f64,
        /// Initial x of the gust front, m.
        #[serde(default)]
        x0: f64,
    },
    /// CS-25.341(a): w = (U_ds/2)(1 - cos(pi s / H)) for 0 <= s <= 2H,
    /// U_ds = U_ref F_g (H / 107 m)^(1/6).
    OneMinusCosine {
        /// Gust gradient H, m, in [9, 107] unless `allow_any_gradient`.
        gradient: f64,
        /// Reference gust velocity U_ref (EAS), m/s (> 0). Default 17.07 (sea level).
        #[serde(default = "default_u_ref")]
        u_ref: f64,
        /// Flight-profile alleviation factor F_g, in (0, 1]. Default 1.
        #[serde(default = "default_alleviation")]
        alleviation: f64,
        /// Initial x of the gust front, m.
        #[serde(default)]
        x0: f64,
        /// Accept any gradient > 0 (for tests and scaled models). Default false.
        #[serde(default)]
        allow_any_gradient: bool,
    },
    /// w = amplitude sin(2 pi s / wavelength) for s >= 0.
    Sinusoidal {
        /// Amplitude, m/s.
        amplitude: f64,
        /// Wavelength, m (> 0).
        wavelength: f64,
        /// Initial x of the gust front, m.
        #[serde(default)]
        x0: f64,
    },
}

fn default_u_ref() -> f64 {
    17.07
}
fn default_alleviation() -> f64 {
    1.0
}

/// Time stepping: a fixed step dt, and either a number of steps or an end time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct TimeConfig {
    /// Time step, s (> 0). Default (`None`): the smallest chordwise panel length at the
    /// root divided by U.
    pub dt: Option<f64>,
    /// Number of steps (>= 1). Give this or `t_end`; default 100 when neither is given.
    pub steps: Option<usize>,
    /// End time, s (> 0): steps = ceil(t_end / dt).
    pub t_end: Option<f64>,
}

/// Reference quantities.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct LoadsConfig {
    /// Moment reference point, m. Default: the root pitch-axis point.
    pub moment_ref: Option<[f64; 3]>,
    /// Reference area, m^2 (> 0). Default: the planform area of the full wing.
    pub ref_area: Option<f64>,
    /// Reference chord, m (> 0). Default: the mean geometric chord S / b.
    pub ref_chord: Option<f64>,
}

/// What `run_prescribed` records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Keep a wake snapshot every this many steps (0: only the final wake). Default 1.
    pub wake_every: usize,
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig { wake_every: 1 }
    }
}

fn check_pos(field: &str, v: f64) -> Result<(), AeroError> {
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
    /// Parse a bare aero table (the content of `[aero]` without the header).
    pub fn from_toml_str(text: &str) -> Result<Self, AeroError> {
        toml::from_str(text).map_err(|e| AeroError::Parse {
            message: e.to_string(),
        })
    }

    /// Parse the `[aero]` table of a case file; other top-level tables are ignored
    /// (they belong to the rest of wingdyn).
    pub fn from_case_str(text: &str) -> Result<Self, AeroError> {
        #[derive(Deserialize)]
        struct Case {
            aero: AeroConfig,
        }
        let case: Case = toml::from_str(text).map_err(|e| AeroError::Parse {
            message: e.to_string(),
        })?;
        Ok(case.aero)
    }

    /// Reference chord used for the reduced frequency and Cm (see [`LoadsConfig`]).
    pub fn ref_chord(&self) -> f64 {
        if let Some(c) = self.loads.ref_chord {
            return c;
        }
        self.planform_area() / self.surface.span
    }

    /// Reference area (see [`LoadsConfig`]).
    pub fn ref_area(&self) -> f64 {
        self.loads.ref_area.unwrap_or_else(|| self.planform_area())
    }

    /// Planform area of the full wing (both halves), m^2, trapezoidal in eta.
    pub fn planform_area(&self) -> f64 {
        let s = &self.surface;
        let n = 200;
        let mut a = 0.0;
        for k in 0..n {
            let e0 = k as f64 / n as f64;
            let e1 = (k + 1) as f64 / n as f64;
            a += 0.5
                * (crate::geometry::chord_at(&s.chord, e0)
                    + crate::geometry::chord_at(&s.chord, e1))
                * (e1 - e0);
        }
        a * s.span
    }

    /// Check every field; the first fault found is returned, naming the field.
    pub fn validate(&self) -> Result<(), AeroError> {
        let s = &self.surface;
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
        check_pos("flow.speed", self.flow.speed)?;
        check_pos("flow.density", self.flow.density)?;
        match &self.motion {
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
        check_pos("core.radius", self.core.radius())?;
        let u = self.flow.speed;
        match &self.gust {
            GustConfig::None => {}
            GustConfig::SharpEdged { amplitude, x0 } => {
                check_range("gust.amplitude", *amplitude, -u, u)?;
                check_range("gust.x0", *x0, f64::NEG_INFINITY, f64::INFINITY)?;
            }
            GustConfig::OneMinusCosine {
                gradient,
                u_ref,
                alleviation,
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
                check_pos("gust.u_ref", *u_ref)?;
                if !(alleviation.is_finite() && *alleviation > 0.0 && *alleviation <= 1.0) {
                    return Err(AeroError::invalid(
                        "gust.alleviation",
                        alleviation,
                        "in (0, 1]",
                    ));
                }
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
        if let Some(dt) = self.time.dt {
            check_pos("time.dt", dt)?;
        }
        if let (Some(_), Some(_)) = (self.time.steps, self.time.t_end) {
            return Err(AeroError::invalid(
                "time.steps",
                "both steps and t_end",
                "at most one of steps and t_end",
            ));
        }
        if self.time.steps == Some(0) {
            return Err(AeroError::invalid("time.steps", 0, ">= 1"));
        }
        if let Some(t) = self.time.t_end {
            check_pos("time.t_end", t)?;
        }
        if let Some(p) = &self.loads.moment_ref {
            check_finite3("loads.moment_ref", p)?;
        }
        if let Some(a) = self.loads.ref_area {
            check_pos("loads.ref_area", a)?;
        }
        if let Some(c) = self.loads.ref_chord {
            check_pos("loads.ref_chord", c)?;
        }
        // Geometry against the ground plane.
        if self.ground.is_some() {
            let mesh = crate::geometry::build_mesh(self)?;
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
