//! The schema of a structural or coupled case file (`[wing]` or `[system]`, with
//! `[aero]` for a coupled one): TOML, SI units, parsed with serde (unknown fields
//! rejected). Documented field by field in docs/cases.md.
use serde::{Deserialize, Serialize};
use wingdyn_aero::AeroConfig;

use super::BackendConfig;
use crate::analysis::stability::StabilityConfig;
use crate::coupling::CouplingConfig;
use crate::formulation::FormulationKind;
use crate::model::Motion;
use crate::system::SystemConfig;

/// A whole case file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Name and description.
    #[serde(default)]
    pub name: String,
    /// Free text: sources and assumptions.
    #[serde(default)]
    pub description: String,
    /// The wing (chain) generator; exactly one of `wing` and `system`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wing: Option<WingConfig>,
    /// General bodies, joints, springs, loads and drives (`crate::system`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<SystemConfig>,
    /// Prescribed root (fuselage) motion: vertical heave or a general rigid motion.
    #[serde(default)]
    pub motion: Motion,
    /// Gravity vector (m/s^2).
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// Initial condition.
    #[serde(default)]
    pub initial: Initial,
    /// Formulation, backend, times.
    pub solver: SolverConfig,
    /// Output file.
    #[serde(default)]
    pub output: OutputFileConfig,
    /// Air loads: the UVLM (docs/aero.md) riding on the wing, which makes the case a
    /// coupled one (docs/cases.md). Its `time.dt` is the aero step.
    #[serde(default)]
    pub aero: Option<AeroConfig>,
    /// How structure and air are coupled (coupled cases).
    #[serde(default)]
    pub coupling: CouplingConfig,
    /// What `wingdyn sweep` varies (docs/sweeps.md); read by the sweep, not by a run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<toml::Table>,
    /// What `wingdyn stability` sweeps (coupled cases; docs/stability.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stability: Option<StabilityConfig>,
}

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}

/// The wing generator: a straight chain of boxes along y.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WingConfig {
    /// Number of bodies per semi-wing (including a welded root body).
    pub bodies: usize,
    /// Semi-span (m).
    pub semi_span: f64,
    /// `welded`: the first body is rigid with the fuselage (the seed paper);
    /// `ground`: a clamped cantilever, every body flexible.
    #[serde(default = "default_root")]
    pub root: String,
    /// Height of the elastic axis above the ground (m).
    #[serde(default)]
    pub height: f64,
    /// Section stiffness.
    pub stiffness: StiffnessConfig,
    /// Body masses.
    pub mass: MassConfig,
    /// Stiffness-proportional damping coefficient beta (s): c = beta k per joint axis.
    #[serde(default)]
    pub stiffness_damping: f64,
}

fn default_root() -> String {
    "welded".into()
}

/// Section stiffness of the wing.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum StiffnessConfig {
    /// Constant EI, GJ (N m^2).
    Uniform {
        /// Bending stiffness (N m^2).
        ei: f64,
        /// Torsional stiffness (N m^2).
        gj: f64,
    },
    /// Thin-walled spar box from the planform.
    Box {
        /// Root chord (m).
        root_chord: f64,
        /// Taper ratio (tip / root chord).
        taper: f64,
        /// Depth at root (m).
        thickness_root: f64,
        /// Depth at tip (m).
        thickness_tip: f64,
        /// Skin thickness (m).
        skin: f64,
        /// Box width / local chord.
        box_width_fraction: f64,
        /// Young's modulus (Pa).
        young: f64,
        /// Shear modulus (Pa).
        shear: f64,
    },
}

/// Body masses.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MassConfig {
    /// Per-body table (the seed's Table 1).
    Table {
        /// Mass of each body (kg).
        mass: Vec<f64>,
        /// Principal moments of inertia about each body's centre of mass
        /// [chordwise, spanwise, normal] (kg m^2).
        inertia: Vec<[f64; 3]>,
        /// Chordwise offset of the centres of mass aft of the elastic axis (m).
        #[serde(default)]
        cg_offset: f64,
    },
    /// Uniform distribution.
    Uniform {
        /// Mass per length (kg/m).
        per_length: f64,
        /// Polar mass moment of inertia per length (kg m).
        polar_per_length: f64,
    },
}

/// Initial condition.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Initial {
    /// At rest in the reference (straight) configuration.
    #[default]
    Rest,
    /// At rest in static equilibrium under a tip force, which is released at t = 0.
    ReleasedTipLoad {
        /// Force at the tip (N, global axes).
        force: [f64; 3],
    },
    /// At rest in static equilibrium under gravity.
    Static,
    /// In static equilibrium, moving in one structural mode: joint rates
    /// `rate phi / max |phi_i|`, phi the mode's shape in joint coordinates (the mode
    /// of `wingdyn modes`), added to a `[system]`'s joint `initial_rate`s.
    ModalVelocity {
        /// The mode, 1 = the lowest.
        mode: usize,
        /// The largest joint rate (rad/s or m/s).
        rate: f64,
    },
}

/// Formulation, backend and times.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverConfig {
    /// Formulation.
    #[serde(default)]
    pub formulation: FormulationKind,
    /// Backend.
    pub backend: BackendConfig,
    /// End time (s).
    pub t_end: f64,
    /// Output interval (s).
    pub output_dt: f64,
}

/// Output settings.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputFileConfig {
    /// HDF5 file path (relative to the working directory); empty where the case has
    /// no `[output]`: the plan names it after the case file.
    pub path: String,
    /// Flush every this many records.
    #[serde(default = "default_flush")]
    pub flush_every: usize,
}

fn default_flush() -> usize {
    50
}

impl Default for OutputFileConfig {
    fn default() -> Self {
        Self {
            path: String::new(),
            flush_every: default_flush(),
        }
    }
}
