//! Changes a command makes to a case (`wingdyn run --t-end ...`), applied to the
//! parsed data before it is validated, so the plan checks the case that runs. A flag
//! that does not apply to the case's kind is refused with the reason.
use super::{BackendConfig, CaseError, CaseFile, CaseKind};
use crate::coupling::Scheme;
use crate::formulation::FormulationKind;
use crate::model::ModelError;

/// Command-line overrides of a case.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `--formulation`: replaces `solver.formulation`.
    pub formulation: Option<FormulationKind>,
    /// `--backend`: replaces `solver.backend`, keeping its tolerances where both
    /// methods have them.
    pub backend: Option<BackendConfig>,
    /// `--t-end` (s): replaces `solver.t_end` (`aero.time.t_end` for an
    /// aerodynamics-only case).
    pub t_end: Option<f64>,
    /// `--free-air`: removes the ground plane (`aero.ground`).
    pub free_air: bool,
    /// `--coupling`: replaces `coupling.scheme`.
    pub coupling: Option<Scheme>,
    /// `--speed` (m/s): replaces `aero.flow.speed` of a coupled case ([`set_speed`]).
    pub speed: Option<f64>,
    /// `--height` (m): flies a coupled `[wing]` case at this height above the ground
    /// (`wing.height` and `aero.ground.height` together).
    pub height: Option<f64>,
}

fn refuse(flag: &str, kind: CaseKind, why: &str) -> CaseError {
    ModelError::invalid(flag, format!("given for a {} case", kind.name()), why).into()
}

impl Overrides {
    /// Apply to `file`, or refuse a flag its kind does not take.
    pub fn apply(&self, file: &mut CaseFile) -> Result<(), CaseError> {
        let kind = file.kind();
        match file {
            CaseFile::Aerodynamic(c) => {
                let why = "cases with a structure ([wing] or [system]); an aerodynamics-only \
                           case moves its rigid surface by aero.motion";
                if self.formulation.is_some() {
                    return Err(refuse("--formulation", kind, why));
                }
                if self.backend.is_some() {
                    return Err(refuse("--backend", kind, why));
                }
                for (flag, given) in [
                    ("--coupling", self.coupling.is_some()),
                    ("--speed", self.speed.is_some()),
                    ("--height", self.height.is_some()),
                ] {
                    if given {
                        return Err(refuse(flag, kind, "coupled cases ([wing] with [aero])"));
                    }
                }
                if let Some(t) = self.t_end {
                    c.aero.time.t_end = Some(t);
                    c.aero.time.steps = None;
                }
                if self.free_air && c.aero.ground.take().is_some() {
                    c.name.push_str(" (free air)");
                }
            }
            CaseFile::Structure(c) => {
                if kind == CaseKind::Structural {
                    let why = "coupled cases ([wing] with [aero]); this case has no air loads";
                    if self.free_air {
                        return Err(refuse("--free-air", kind, why));
                    }
                    if self.coupling.is_some() {
                        return Err(refuse("--coupling", kind, why));
                    }
                    if self.speed.is_some() {
                        return Err(refuse("--speed", kind, why));
                    }
                    if self.height.is_some() {
                        return Err(refuse("--height", kind, why));
                    }
                }
                if let Some(h) = self.height {
                    set_height(c, h)?;
                }
                if let Some(a) = &mut c.aero {
                    if self.free_air && a.ground.take().is_some() {
                        c.name.push_str(" (free air)");
                    }
                }
                if let Some(s) = self.coupling {
                    c.coupling.scheme = s;
                }
                if let Some(f) = self.formulation {
                    c.solver.formulation = f;
                }
                if let Some(b) = self.backend {
                    c.solver.backend = b.with_tolerances_of(&c.solver.backend);
                }
                if let Some(t) = self.t_end {
                    c.solver.t_end = t;
                }
                if let Some(u) = self.speed {
                    set_speed(c, u)?;
                }
            }
        }
        Ok(())
    }
}

/// Fly a coupled `[wing]` case at `height` (m) above a ground plane: the wing and
/// the lattice's ground both there. `[system]` cases place their bodies themselves.
fn set_height(c: &mut super::Case, height: f64) -> Result<(), CaseError> {
    if !(height.is_finite() && height > 0.0) {
        return Err(ModelError::invalid("--height", height, "a finite height > 0 m").into());
    }
    let Some(w) = c.wing.as_mut() else {
        return Err(ModelError::invalid(
            "--height",
            "given for a [system] case",
            "coupled [wing] cases (a [system] places its bodies and aero.ground itself)",
        )
        .into());
    };
    w.height = height;
    if let Some(a) = c.aero.as_mut() {
        a.ground = Some(wingdyn_aero::GroundConfig { height });
    }
    c.name.push_str(&format!(" ({height} m above the ground)"));
    Ok(())
}

/// Fly a coupled case at `speed`: the aero step (where the case gives one) and the
/// output interval scale with 1 / speed, so the wake panels keep their length and a
/// record still falls every so many aero steps; the run keeps its length, rounded to
/// a whole number of the new output intervals (so the records stay evenly spaced).
fn set_speed(c: &mut super::Case, speed: f64) -> Result<(), CaseError> {
    if !(speed.is_finite() && speed > 0.0) {
        return Err(ModelError::invalid("--speed", speed, "a finite speed > 0 m/s").into());
    }
    let Some(a) = c.aero.as_mut() else {
        return Ok(());
    };
    let ratio = a.flow.speed / speed;
    a.flow.speed = speed;
    if let Some(dt) = a.time.dt.as_mut() {
        *dt *= ratio;
    }
    c.solver.output_dt *= ratio;
    let every = c.solver.output_dt;
    c.solver.t_end = (c.solver.t_end / every).round().max(1.0) * every;
    c.name.push_str(&format!(" ({speed} m/s)"));
    Ok(())
}
