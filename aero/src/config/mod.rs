//! Serde configuration of an aero case (the `[aero]` table of a wingdyn case file).
//!
//! Every field is in SI units (angles in degrees where the name ends in `_deg`).
//! [`AeroConfig::validate`] checks ranges and names the offending field.
//!
//! The tables live in submodules, every type re-exported here: `surface` (planform
//! and lattice), `flow` (free stream, prescribed motion, time stepping), `wake`
//! (wake, vortex core and summation), `environment` (ground and gust) and `output` (load
//! references and recording).

use serde::{Deserialize, Serialize};

use crate::error::AeroError;

mod environment;
mod flow;
mod output;
mod surface;
mod wake;

pub use environment::{FlightProfile, GroundConfig, GustConfig};
pub use flow::{FlowConfig, MotionConfig, TimeConfig};
pub use output::{LoadsConfig, OutputConfig};
pub use surface::{chord_at, CamberConfig, ChordConfig, Spacing, SurfaceConfig};
pub use wake::{CoreConfig, SummationConfig, WakeConfig};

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
    /// Summation of the wake's induced velocities.
    pub summation: SummationConfig,
    /// Gust field.
    pub gust: GustConfig,
    /// Time stepping.
    pub time: TimeConfig,
    /// Reference quantities for coefficients and moments.
    pub loads: LoadsConfig,
    /// What the history keeps.
    pub output: OutputConfig,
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
            a += 0.5 * (chord_at(&s.chord, e0) + chord_at(&s.chord, e1)) * (e1 - e0);
        }
        a * s.span
    }
}
