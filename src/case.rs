//! Case files: TOML, SI units, parsed with serde (unknown fields rejected) and
//! validated into a model, initial state and run settings. Documented field by
//! field in docs/cases.md.
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use wingdyn_aero::{AeroConfig, MotionConfig};

use crate::coupling::{aero_steps, CouplingConfig};
use crate::formulation::FormulationKind;
use crate::model::wing::{
    build_chain, BodyMass, BoxSection, ChainSlots, ChainSpec, RootKind, Stiffness,
};
use crate::model::{Model, ModelError, Motion, PointLoad};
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
    /// General bodies, joints, springs and loads (src/system.rs).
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
    pub output: OutputConfig,
    /// Air loads: the UVLM (docs/aero.md) riding on the wing, which makes the case a
    /// coupled one (docs/cases.md). Its `time.dt` is the aero step.
    #[serde(default)]
    pub aero: Option<AeroConfig>,
    /// How structure and air are coupled (coupled cases).
    #[serde(default)]
    pub coupling: CouplingConfig,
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
}

/// Integrator backend and its options.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum BackendConfig {
    /// Classic RK4, fixed step (s).
    Rk4 {
        /// Step (s).
        dt: f64,
    },
    /// Dormand-Prince 5(4).
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
    /// SUNDIALS IDA (variable-order BDF; every formulation).
    Ida {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Largest BDF order (1 to 5).
        #[serde(default = "five")]
        max_order: u8,
    },
    /// diffsol's BDF (ODEs and index-1 DAEs).
    DiffsolBdf {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
    /// diffsol's ESDIRK34 singly diagonally implicit Runge-Kutta.
    DiffsolSdirk {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
}

fn five() -> u8 {
    5
}

impl BackendConfig {
    /// The relative tolerance, for adaptive methods.
    pub fn rtol(&self) -> Option<f64> {
        match self {
            Self::Rk4 { .. } => None,
            Self::Dopri5 { rtol, .. }
            | Self::Ida { rtol, .. }
            | Self::DiffsolBdf { rtol, .. }
            | Self::DiffsolSdirk { rtol, .. } => Some(*rtol),
        }
    }

    /// The absolute tolerance, for adaptive methods.
    pub fn atol(&self) -> Option<f64> {
        match self {
            Self::Rk4 { .. } => None,
            Self::Dopri5 { atol, .. }
            | Self::Ida { atol, .. }
            | Self::DiffsolBdf { atol, .. }
            | Self::DiffsolSdirk { atol, .. } => Some(*atol),
        }
    }

    /// Name for tables and output.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Rk4 { .. } => "rk4",
            Self::Dopri5 { .. } => "dopri5",
            Self::Ida { .. } => "ida",
            Self::DiffsolBdf { .. } => "diffsol-bdf",
            Self::DiffsolSdirk { .. } => "diffsol-sdirk",
        }
    }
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
pub struct OutputConfig {
    /// HDF5 file path (relative to the working directory).
    pub path: String,
    /// Flush every this many records.
    #[serde(default = "default_flush")]
    pub flush_every: usize,
}

fn default_flush() -> usize {
    50
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self {
            path: "wingdyn.h5".into(),
            flush_every: default_flush(),
        }
    }
}

/// A case file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// Could not read the file.
    #[error("cannot read {path}: {source}")]
    Io {
        /// Path.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// TOML syntax or schema error (unknown field, wrong type, missing field).
    #[error("{0}")]
    Parse(String),
    /// A value outside its allowed range.
    #[error(transparent)]
    Model(#[from] ModelError),
}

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
    /// Parse a case from TOML text.
    pub fn from_toml(text: &str) -> Result<Self, CaseError> {
        let case: Case = toml::from_str(text).map_err(|e| CaseError::Parse(e.to_string()))?;
        case.validate()?;
        Ok(case)
    }

    /// Read and parse a case file.
    pub fn read(path: &str) -> Result<(Self, String), CaseError> {
        let text = std::fs::read_to_string(path).map_err(|source| CaseError::Io {
            path: path.into(),
            source,
        })?;
        Ok((Self::from_toml(&text)?, text))
    }

    /// Check every range that serde cannot.
    pub fn validate(&self) -> Result<(), ModelError> {
        let s = &self.solver;
        positive("solver.t_end", s.t_end, "s")?;
        positive("solver.output_dt", s.output_dt, "s")?;
        match s.backend {
            BackendConfig::Rk4 { dt } => positive("solver.backend.dt", dt, "s")?,
            BackendConfig::Dopri5 { rtol, atol }
            | BackendConfig::DiffsolBdf { rtol, atol }
            | BackendConfig::DiffsolSdirk { rtol, atol } => {
                positive("solver.backend.rtol", rtol, "")?;
                positive("solver.backend.atol", atol, "")?;
            }
            BackendConfig::Ida {
                rtol,
                atol,
                max_order,
            } => {
                positive("solver.backend.rtol", rtol, "")?;
                positive("solver.backend.atol", atol, "")?;
                if !(1..=5).contains(&max_order) {
                    return Err(ModelError::invalid(
                        "solver.backend.max_order",
                        max_order,
                        "1 ..= 5",
                    ));
                }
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
        let w = match (&self.wing, &self.system) {
            (Some(w), None) => w,
            (None, Some(_)) => {
                self.motion.validate("motion")?;
                if let Initial::ReleasedTipLoad { .. } = self.initial {
                    return Err(ModelError::invalid(
                        "initial.kind",
                        "released-tip-load",
                        "rest or static with [system] (the tip load belongs to [wing])",
                    ));
                }
                return Ok(());
            }
            (w, _) => {
                return Err(ModelError::invalid(
                    "wing / system",
                    if w.is_some() { "both" } else { "neither" },
                    "exactly one of [wing] (the chain generator) and [system] (general bodies and joints)",
                ))
            }
        };
        if w.bodies == 0 {
            return Err(ModelError::invalid("wing.bodies", 0, ">= 1"));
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
        match &w.stiffness {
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
        match &w.mass {
            MassConfig::Table {
                mass,
                inertia,
                cg_offset,
            } => {
                if mass.len() != w.bodies || inertia.len() != w.bodies {
                    return Err(ModelError::invalid(
                        "wing.mass",
                        format!("{} masses and {} inertias", mass.len(), inertia.len()),
                        format!("one of each per body ({})", w.bodies),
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
        self.motion.validate("motion")?;
        self.coupling.validate()?;
        if self.aero.is_some() {
            self.coupled_aero()?;
        }
        Ok(())
    }

    /// The UVLM configuration of a coupled case, with the lattice placed on the
    /// structure (the mesh's z raised to the wing's height where there is no ground;
    /// with a ground plane the mesh is raised by `aero.ground.height`, which must be
    /// the wing's height). `None` for a structure-only case.
    pub fn coupled_aero(&self) -> Result<Option<AeroConfig>, ModelError> {
        let Some(a) = &self.aero else {
            return Ok(None);
        };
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
        let Some(wing) = &self.wing else {
            return bad(
                "aero",
                "an [aero] table with [system]".into(),
                "[aero] with the [wing] generator only: the lattice is attached to the \
                 wing's bodies by their span stations"
                    .into(),
            );
        };
        let mut a = a.clone();
        match &a.ground {
            Some(g) if (g.height - wing.height).abs() > 1e-9 => {
                return bad(
                    "aero.ground.height",
                    format!("{} m", g.height),
                    format!("the wing's height wing.height = {} m", wing.height),
                );
            }
            Some(_) => {}
            None => a.surface.origin[2] += wing.height,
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

    /// Span stations of the bodies along y (m): y_0 = 0 .. y_N = semi-span (empty for
    /// a `[system]` case).
    pub fn span_stations(&self) -> Vec<f64> {
        match &self.wing {
            Some(w) => {
                let h = w.semi_span / w.bodies as f64;
                (0..=w.bodies).map(|i| i as f64 * h).collect()
            }
            None => Vec::new(),
        }
    }

    /// The chain specification of the wing.
    pub fn chain_spec(&self) -> Result<ChainSpec, ModelError> {
        let w = self
            .wing
            .as_ref()
            .ok_or_else(|| ModelError::invalid("wing", "missing", "a [wing] table"))?;
        let h = w.semi_span / w.bodies as f64;
        let masses = match &w.mass {
            MassConfig::Table {
                mass,
                inertia,
                cg_offset,
            } => mass
                .iter()
                .zip(inertia)
                .map(|(m, i)| BodyMass {
                    mass: *m,
                    inertia: *i,
                    cg_offset: *cg_offset,
                })
                .collect(),
            MassConfig::Uniform {
                per_length,
                polar_per_length,
            } => {
                let own = per_length * h.powi(3) / 12.0;
                vec![
                    BodyMass {
                        mass: per_length * h,
                        inertia: [own, polar_per_length * h, own + polar_per_length * h],
                        cg_offset: 0.0,
                    };
                    w.bodies
                ]
            }
        };
        let stiffness = match &w.stiffness {
            StiffnessConfig::Uniform { ei, gj } => Stiffness::Uniform { ei: *ei, gj: *gj },
            StiffnessConfig::Box {
                root_chord,
                taper,
                thickness_root,
                thickness_tip,
                skin,
                box_width_fraction,
                young,
                shear,
            } => Stiffness::Box(BoxSection {
                root_chord: *root_chord,
                taper: *taper,
                semi_span: w.semi_span,
                thickness_root: *thickness_root,
                thickness_tip: *thickness_tip,
                skin: *skin,
                box_width_fraction: *box_width_fraction,
                young: *young,
                shear: *shear,
            }),
        };
        Ok(ChainSpec {
            lengths: vec![h; w.bodies],
            masses,
            root: if w.root == "ground" {
                RootKind::Ground
            } else {
                RootKind::WeldedBody
            },
            stiffness,
            stiffness_damping: w.stiffness_damping,
            z0: w.height,
            motion: self.motion.clone(),
            gravity: Vector3::from(self.gravity),
        })
    }

    /// Build the model (the chain's slots are empty for `[system]`).
    pub fn model(&self) -> Result<(Model, ChainSlots), ModelError> {
        match &self.system {
            Some(s) => Ok((
                s.build(&self.motion, Vector3::from(self.gravity))?.model,
                ChainSlots::default(),
            )),
            None => build_chain(&self.chain_spec()?),
        }
    }

    /// The tip load of the initial condition, as a point load on the tip body.
    pub fn tip_load(&self, model: &Model, force: [f64; 3]) -> PointLoad {
        // The tip point is the last body's first generator: weights [0, 1, 0, 0].
        let b = model.bodies.len() - 1;
        PointLoad {
            body: b,
            weights: nalgebra::Vector4::new(0.0, 1.0, 0.0, 0.0),
            force: Vector3::from(force),
        }
    }

    /// Output times from the solver settings.
    pub fn output_times(&self) -> Vec<f64> {
        let n = (self.solver.t_end / self.solver.output_dt).round().max(1.0) as usize;
        (1..=n)
            .map(|i| (i as f64 * self.solver.output_dt).min(self.solver.t_end))
            .collect()
    }
}
