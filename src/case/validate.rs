//! The rules a structural or coupled case must meet beyond its schema: every range
//! serde cannot check, each error naming the field, the value and what is allowed.
//! The bounds the solvers apply are taken from them (the tolerance floor from
//! [`super::BackendConfig::validate`], whole multiples of the aero step from
//! [`aero_steps`]), so a case valid here starts.
use wingdyn_aero::{AeroConfig, MotionConfig};

use super::schema::{Case, Initial, MassConfig, StiffnessConfig, WingConfig};
use super::BackendConfig;
use crate::coupling::{aero_steps, Scheme};
use crate::formulation::FormulationKind;
use crate::model::{readable, ModelError};

fn positive(field: &str, v: f64, unit: &str) -> Result<(), ModelError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ModelError::invalid(
            field,
            v,
            format!("a finite number > 0 {unit}"),
        ))
    }
}

impl Case {
    /// Check every range that serde cannot, the `[aero]` table included.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.validate_structure()?;
        self.placed_aero().map(|_| ())
    }

    /// Check everything but the `[aero]` table, which [`Case::placed_aero`] checks
    /// while placing it.
    pub(crate) fn validate_structure(&self) -> Result<(), ModelError> {
        self.validate_solver()?;
        match (&self.wing, &self.system) {
            (Some(w), None) => w.validate()?,
            (None, Some(sys)) => {
                if sys.bodies.len() > MAX_BODIES {
                    return Err(ModelError::invalid(
                        "system.bodies",
                        sys.bodies.len(),
                        format!("at most {MAX_BODIES} bodies (dense matrices of the natural coordinates)"),
                    ));
                }
                if let Initial::ReleasedTipLoad { .. } = self.initial {
                    return Err(ModelError::invalid(
                        "initial.kind",
                        "released-tip-load",
                        "rest or static with [system] (the tip load belongs to [wing])",
                    ));
                }
            }
            (w, _) => {
                return Err(ModelError::invalid(
                    "wing / system",
                    if w.is_some() { "both" } else { "neither" },
                    "exactly one of [wing] (the chain generator) and [system] (general bodies and joints)",
                ))
            }
        }
        if let Initial::ReleasedTipLoad { force } = self.initial {
            if let Some(i) = force.iter().position(|f| !f.is_finite()) {
                return Err(ModelError::invalid(
                    format!("initial.force[{i}]"),
                    force[i],
                    "a finite force (N)",
                ));
            }
        }
        if let Initial::ModalVelocity { rate, .. } = self.initial {
            if !rate.is_finite() {
                return Err(ModelError::invalid(
                    "initial.rate",
                    rate,
                    "a finite joint rate (rad/s or m/s)",
                ));
            }
        }
        self.motion.validate("motion")?;
        if self.aero.is_some() {
            self.coupling.validate()?;
            let form = self.solver.formulation;
            if self.coupling.scheme == Scheme::Linearized
                && form != FormulationKind::JointCoordinates
            {
                return Err(ModelError::invalid(
                    "coupling.scheme",
                    format!("linearized with the {} formulation", form.name()),
                    "linearized with the joint-coordinates formulation (the load's Jacobian \
                     acts in joint coordinates); loose, strong or auto with any",
                ));
            }
        }
        Ok(())
    }

    fn validate_solver(&self) -> Result<(), ModelError> {
        let s = &self.solver;
        positive("solver.t_end", s.t_end, "s")?;
        positive("solver.output_dt", s.output_dt, "s")?;
        let records = s.t_end / s.output_dt;
        if records > MAX_RECORDS {
            return Err(ModelError::invalid(
                "solver.t_end / solver.output_dt",
                format!(
                    "{} s / {} s = {records:.3e} records",
                    readable(s.t_end),
                    readable(s.output_dt)
                ),
                format!(
                    "at most {MAX_RECORDS:e} records (a longer output interval or a shorter run)"
                ),
            ));
        }
        s.backend.validate()?;
        if let BackendConfig::Ali3p { dt: None, .. } = s.backend {
            if self.aero.is_none() {
                return Err(ModelError::invalid(
                    "solver.backend.dt",
                    "absent",
                    "a step (s) for ali3p in a structural case (a coupled case takes the \
                     aero step)",
                ));
            }
        }
        if let BackendConfig::Ali3p { .. } = s.backend {
            if s.formulation != FormulationKind::Index3 {
                return Err(ModelError::invalid(
                    "solver.backend.kind",
                    format!("ali3p with the {} formulation", s.formulation.name()),
                    "ali3p with the index-3 formulation only (it integrates the index-3 DAE)",
                ));
            }
        }
        if let BackendConfig::GeneralizedAlpha {
            dt: None,
            rtol: None,
            ..
        } = s.backend
        {
            if self.aero.is_none() {
                return Err(ModelError::invalid(
                    "solver.backend.dt",
                    "absent",
                    "a step (s) for generalized-alpha in a structural case, or rtol and atol \
                     for an adaptive step (a coupled case takes the aero step)",
                ));
            }
        }
        if let (FormulationKind::Index3, BackendConfig::GeneralizedAlpha { rho_inf, .. }) =
            (s.formulation, s.backend)
        {
            if rho_inf > wingdyn_rk::INDEX3_RHO_MAX {
                return Err(ModelError::invalid(
                    "solver.backend.rho_inf",
                    rho_inf,
                    format!(
                        "0 <= rho_inf <= {} with the index-3 formulation (at 1 the errors of \
                         its multipliers never decay; joint coordinates take 1)",
                        wingdyn_rk::INDEX3_RHO_MAX
                    ),
                ));
            }
        }
        if let BackendConfig::GeneralizedAlpha {
            project_velocities: true,
            ..
        } = s.backend
        {
            if s.formulation != FormulationKind::Index3 {
                return Err(ModelError::invalid(
                    "solver.backend.project_velocities",
                    format!("true with the {} formulation", s.formulation.name()),
                    "true only with the index-3 formulation (joint coordinates meet the \
                     constraints identically; index-1 has its own projection)",
                ));
            }
        }
        if let FormulationKind::Index1 { alpha, beta, .. } = s.formulation {
            for (f, v) in [("alpha", alpha), ("beta", beta)] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(ModelError::invalid(
                        format!("solver.formulation.{f}"),
                        v,
                        ">= 0 1/s",
                    ));
                }
            }
        }
        Ok(())
    }

    /// The UVLM configuration of a coupled case, with the lattice placed on the
    /// structure. On a `[wing]`, see [`place_on_wing`]. On a `[system]`, the lattice
    /// lies where `[aero]` builds it, in the system's coordinates (the ground plane,
    /// if any, is z = 0 and the mesh is raised by `aero.ground.height`), carried by
    /// `coupling.bodies`. `None` for a structure-only case.
    pub fn placed_aero(&self) -> Result<Option<AeroConfig>, ModelError> {
        let Some(a) = &self.aero else {
            return Ok(None);
        };
        count_aero_validation();
        let bad = |field: &str, value: String, allowed: String| {
            Err(ModelError::invalid(field, value, allowed))
        };
        a.validate()
            .map_err(|e| ModelError::invalid("aero", e.to_string(), "a valid [aero] table"))?;
        if a.motion != MotionConfig::Fixed {
            return bad(
                "aero.motion",
                format!("{:?}", a.motion),
                "absent (kind = \"fixed\"): in a coupled case the structure moves the lattice; \
                 give the fuselage motion in [motion]"
                    .into(),
            );
        }
        if a.time.steps.is_some() || a.time.t_end.is_some() {
            return bad(
                "aero.time",
                "steps / t_end".into(),
                "only dt in a coupled case (the run's length is solver.t_end)".into(),
            );
        }
        let mut a = a.clone();
        match &self.wing {
            Some(wing) => place_on_wing(&mut a, wing, &self.coupling)?,
            None if self.coupling.bodies.is_empty() => {
                return bad(
                    "coupling.bodies",
                    "absent".into(),
                    "the [system] bodies that carry the [aero] lattice, root to tip (e.g. \
                     bodies = [\"wing\"])"
                        .into(),
                )
            }
            None => {}
        }
        let (_, dt) = wingdyn_aero::time_grid(&a);
        aero_steps(self.solver.t_end, dt, "solver.t_end")?;
        let ratio = self.solver.output_dt / dt;
        if (ratio - ratio.round()).abs() > 1e-9 * ratio.max(1.0) || ratio.round() < 1.0 {
            return bad(
                "solver.output_dt",
                format!("{} s", self.solver.output_dt),
                format!("a positive whole multiple of the aero step dt = {dt} s"),
            );
        }
        Ok(Some(a))
    }
}

/// The `[wing]` generator places the lattice: the mesh's z raised to the wing's
/// height where there is no ground; with a ground plane, `aero.ground.height` must
/// be the wing's height. The surface's bodies are the generator's.
fn place_on_wing(
    a: &mut AeroConfig,
    wing: &WingConfig,
    coupling: &crate::coupling::CouplingConfig,
) -> Result<(), ModelError> {
    if !(coupling.bodies.is_empty() && coupling.span_stations.is_empty()) {
        return Err(ModelError::invalid(
            "coupling.bodies / coupling.span_stations",
            "given with [wing]",
            "absent: the lattice rides on the [wing] generator's bodies ([system] cases name \
             theirs)",
        ));
    }
    match &a.ground {
        Some(g) if (g.height - wing.height).abs() > 1e-9 => Err(ModelError::invalid(
            "aero.ground.height",
            format!("{} m", g.height),
            format!("the wing's height wing.height = {} m", wing.height),
        )),
        Some(_) => Ok(()),
        None => {
            a.surface.origin[2] += wing.height;
            Ok(())
        }
    }
}

/// The most records a run may write: 1e7 records of a few hundred coordinates are
/// tens of GB, beyond any use of one file.
pub const MAX_RECORDS: f64 = 1e7;

/// The most bodies of a model: its dense mass and iteration matrices grow with the
/// square of the natural coordinates (12 per body; 500 bodies: 6000 coordinates, a
/// 288 MB matrix).
pub const MAX_BODIES: usize = 500;

impl WingConfig {
    fn validate(&self) -> Result<(), ModelError> {
        let w = self;
        if w.bodies == 0 || w.bodies > MAX_BODIES {
            let n = 12.0 * w.bodies as f64;
            return Err(ModelError::invalid(
                "wing.bodies",
                w.bodies,
                format!(
                    "1 ..= {MAX_BODIES} (dense matrices of the natural coordinates: {:.1e} \
                     coordinates would need {:.1e} bytes each)",
                    n,
                    8.0 * n * n
                ),
            ));
        }
        positive("wing.semi_span", w.semi_span, "m")?;
        if w.root != "welded" && w.root != "ground" {
            return Err(ModelError::invalid(
                "wing.root",
                &w.root,
                "\"welded\" or \"ground\"",
            ));
        }
        if w.height < 0.0 || !w.height.is_finite() {
            return Err(ModelError::invalid(
                "wing.height",
                w.height,
                ">= 0 m (above the ground plane z = 0)",
            ));
        }
        if !(w.stiffness_damping.is_finite() && w.stiffness_damping >= 0.0) {
            return Err(ModelError::invalid(
                "wing.stiffness_damping",
                w.stiffness_damping,
                ">= 0 s",
            ));
        }
        w.stiffness.validate()?;
        w.mass.validate(w.bodies)
    }
}

impl StiffnessConfig {
    fn validate(&self) -> Result<(), ModelError> {
        match self {
            StiffnessConfig::Uniform { ei, gj } => {
                positive("wing.stiffness.ei", *ei, "N m^2")?;
                positive("wing.stiffness.gj", *gj, "N m^2")?;
            }
            StiffnessConfig::Box {
                root_chord,
                taper,
                thickness_root,
                thickness_tip,
                skin,
                box_width_fraction,
                young,
                shear,
            } => {
                positive("wing.stiffness.root_chord", *root_chord, "m")?;
                positive("wing.stiffness.taper", *taper, "")?;
                positive("wing.stiffness.thickness_root", *thickness_root, "m")?;
                positive("wing.stiffness.thickness_tip", *thickness_tip, "m")?;
                positive("wing.stiffness.skin", *skin, "m")?;
                positive("wing.stiffness.young", *young, "Pa")?;
                positive("wing.stiffness.shear", *shear, "Pa")?;
                if !(*box_width_fraction > 0.0 && *box_width_fraction <= 1.0) {
                    return Err(ModelError::invalid(
                        "wing.stiffness.box_width_fraction",
                        box_width_fraction,
                        "0 < fraction <= 1 of the local chord",
                    ));
                }
            }
        }
        Ok(())
    }
}

impl MassConfig {
    fn validate(&self, bodies: usize) -> Result<(), ModelError> {
        match self {
            MassConfig::Table {
                mass,
                inertia,
                cg_offset,
            } => {
                if mass.len() != bodies || inertia.len() != bodies {
                    return Err(ModelError::invalid(
                        "wing.mass",
                        format!("{} masses and {} inertias", mass.len(), inertia.len()),
                        format!("one of each per body ({})", bodies),
                    ));
                }
                for (i, m) in mass.iter().enumerate() {
                    positive(&format!("wing.mass.mass[{i}]"), *m, "kg")?;
                }
                if !cg_offset.is_finite() {
                    return Err(ModelError::invalid(
                        "wing.mass.cg_offset",
                        cg_offset,
                        "a finite offset (m)",
                    ));
                }
            }
            MassConfig::Uniform {
                per_length,
                polar_per_length,
            } => {
                positive("wing.mass.per_length", *per_length, "kg/m")?;
                positive("wing.mass.polar_per_length", *polar_per_length, "kg m")?;
            }
        }
        Ok(())
    }
}

/// How many times an `[aero]` table has been validated in this process (a debug
/// counter: the plan validates each case's table once).
pub fn aero_validations() -> usize {
    AERO_VALIDATIONS.load(std::sync::atomic::Ordering::Relaxed)
}

static AERO_VALIDATIONS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

pub(crate) fn count_aero_validation() {
    AERO_VALIDATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
}
