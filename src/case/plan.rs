//! The plan of a run: a case validated once, with everything the run loop needs
//! built once (the model, the start, the UVLM and the lattice on the bodies, the
//! step schedule). `wingdyn check` builds the same plan and stops before the first
//! step, so a case `check` accepts is a case `run` starts.
use wingdyn_aero::geometry::{build_mesh, root_pitch_point};
use wingdyn_aero::motion::RigidMotion;
use wingdyn_aero::{time_grid, AeroConfig, AeroError, UvlmSolver};

use super::{AeroCase, BackendConfig, Case, CaseError, CaseFile, OutputFileConfig, Start};
use crate::coupling::{aero_steps, LatticeMap, Nyquist};
use crate::formulation::modes::{modes, Modes};
use crate::formulation::JointCoordinates;
use crate::model::{Model, ModelError};

/// Everything a run needs, validated and built.
pub struct Plan {
    /// Case name (the file stem where the case gives none).
    pub name: String,
    /// The case file's text (written to the output file).
    pub text: String,
    /// Output file settings.
    pub output: OutputFileConfig,
    /// What runs.
    pub kind: PlanKind,
}

/// What a plan runs.
pub enum PlanKind {
    /// The structure alone.
    Structure(Box<StructurePlan>),
    /// The structure loaded by the UVLM.
    Coupled(Box<StructurePlan>, Box<CoupledAeroPlan>),
    /// A rigid lifting surface on a prescribed motion.
    Prescribed(Box<PrescribedPlan>),
}

/// The structural part of a plan.
pub struct StructurePlan {
    /// The case, validated, with the command's overrides applied.
    pub case: Case,
    /// The model, built once.
    pub model: Model,
    /// The initial state.
    pub start: Start,
    /// Output times of a structure-only run (s), increasing, after t = 0.
    pub output_times: Vec<f64>,
    /// Every mode of the joint-coordinate linearization about the static
    /// equilibrium, computed once for the output file's `/modes` and the coupling
    /// guard: `None` where they are not asked for (`coupling.modes = 0` and no air) or
    /// the model has none (closed loops, drives, no degrees of freedom); an error
    /// where the static equilibrium cannot be found.
    pub modes: Option<Result<Modes, ModelError>>,
}

/// The aerodynamic part of a coupled plan.
pub struct CoupledAeroPlan {
    /// The `[aero]` table with the lattice placed on the structure.
    pub config: AeroConfig,
    /// The UVLM at its initial state.
    pub uvlm: UvlmSolver,
    /// Lattice nodes on the bodies.
    pub map: LatticeMap,
    /// Aero step (s).
    pub dt: f64,
    /// Number of aero steps to `solver.t_end`.
    pub steps: usize,
    /// A record every this many aero steps.
    pub output_every: usize,
    /// The structural modes above the aero step's Nyquist frequency (empty where
    /// the model has no joint-coordinate linearization: closed loops, drives).
    pub nyquist: Nyquist,
}

/// An aerodynamics-only plan.
pub struct PrescribedPlan {
    /// The case.
    pub case: AeroCase,
    /// The UVLM at its initial state.
    pub uvlm: UvlmSolver,
    /// Lattice nodes at t = 0 (m).
    pub nodes: Vec<[f64; 3]>,
    /// The prescribed rigid motion.
    pub motion: RigidMotion,
    /// Aero step (s).
    pub dt: f64,
    /// Number of steps (the first at t = 0).
    pub steps: usize,
}

fn aero_err(e: AeroError) -> ModelError {
    ModelError::invalid("aero", e.to_string(), "a valid [aero] table")
}

impl Plan {
    /// Validate `file` (read from `text`) and build its plan; `default_name` names a
    /// case that has no `name`.
    pub fn build(file: CaseFile, text: &str, default_name: &str) -> Result<Self, CaseError> {
        let name = match file.name() {
            "" => default_name.to_string(),
            n => n.to_string(),
        };
        super::memory::check_memory(&file)?;
        let (output, kind) = match file {
            CaseFile::Structure(case) => {
                let output = case.output.clone();
                (output, structure_kind(case)?)
            }
            CaseFile::Aerodynamic(case) => {
                let output = case.output.clone();
                let p = PrescribedPlan::build(case)?;
                (output, PlanKind::Prescribed(Box::new(p)))
            }
        };
        let mut output = output;
        if output.path.is_empty() {
            // No [output]: the file is named after the case file, in the working
            // directory.
            let stem = if default_name.is_empty() {
                "wingdyn"
            } else {
                default_name
            };
            output.path = format!("{stem}.h5");
        }
        Ok(Self {
            name,
            text: text.to_string(),
            output,
            kind,
        })
    }

    /// The plan of a structural or coupled case already parsed.
    pub fn from_case(case: &Case) -> Result<Self, CaseError> {
        let text = toml::to_string(case).unwrap_or_default();
        Self::build(CaseFile::Structure(case.clone()), &text, "")
    }

    /// The structural part, if the plan has a structure.
    pub fn structure(&self) -> Option<&StructurePlan> {
        match &self.kind {
            PlanKind::Structure(s) | PlanKind::Coupled(s, _) => Some(s),
            PlanKind::Prescribed(_) => None,
        }
    }

    /// The coupled UVLM part, if the plan is coupled.
    pub fn coupled_aero(&self) -> Option<&CoupledAeroPlan> {
        match &self.kind {
            PlanKind::Coupled(_, a) => Some(a),
            _ => None,
        }
    }

    /// End time of the run (s).
    pub fn t_end(&self) -> f64 {
        match &self.kind {
            PlanKind::Structure(s) | PlanKind::Coupled(s, _) => s.case.solver.t_end,
            PlanKind::Prescribed(p) => (p.steps.max(1) - 1) as f64 * p.dt,
        }
    }
}

fn structure_kind(mut case: Case) -> Result<PlanKind, CaseError> {
    case.validate_structure()?;
    let placed = case.placed_aero()?;
    // A fixed-step backend without a step runs at the aero step.
    if let (
        BackendConfig::GeneralizedAlpha { dt: dt @ None, .. }
        | BackendConfig::Ali3p { dt: dt @ None, .. },
        Some(a),
    ) = (&mut case.solver.backend, &placed)
    {
        *dt = Some(wingdyn_aero::time_grid(a).1);
    }
    let (model, _) = case.model()?;
    if model.ndof() == 0 && model.drives.is_empty() && model.nq() <= model.nc() {
        // Only welds, and no free body (whose coordinates no weld holds): nothing
        // is free and nothing driven. A loop of moving joints may count more
        // constraint rows than coordinates (redundant rows) and still move: the
        // joints' own freedoms decide, not the row count.
        return Err(ModelError::invalid(
            "system.joints",
            format!(
                "{} natural coordinates held by {} constraints",
                model.nq(),
                model.nc()
            ),
            "a system with a degree of freedom or a drive (every body is welded: nothing moves)",
        )
        .into());
    }
    let b = case.solver.backend;
    if !b.available() {
        return Err(ModelError::invalid(
            "solver.backend.kind",
            b.name(),
            "a backend of this build (it has no SUNDIALS IDA: built without the `ida` feature)",
        )
        .into());
    }
    let f = case.solver.formulation;
    if let Err(e) = b.check_form(f.form()) {
        return Err(ModelError::invalid(
            "solver.backend.kind",
            format!("{} with the {} formulation", b.name(), f.name()),
            format!("a backend that takes it ({e})"),
        )
        .into());
    }
    if let Some(st) = &case.stability {
        check_stability_table(st, &case, placed.is_some(), model.ndof())?;
    }
    let start = Start::new(&case, &model, f)?;
    let wanted = case.coupling.modes > 0 || placed.is_some();
    let modes = match JointCoordinates::new(model.clone()) {
        Ok(mut jc) if wanted && model.ndof() > 0 => Some(modes(&mut jc, model.ndof())),
        _ => None,
    };
    let aero = match placed {
        Some(config) => Some(CoupledAeroPlan::build(&case, &model, &modes, config)?),
        None => None,
    };
    let structure = Box::new(StructurePlan {
        output_times: case.output_times(),
        model,
        start,
        modes,
        case,
    });
    Ok(match aero {
        Some(a) => PlanKind::Coupled(structure, Box::new(a)),
        None => PlanKind::Structure(structure),
    })
}

/// The `[stability]` table: coupled cases only, heights for `[wing]` ones only.
fn check_stability_table(
    st: &crate::analysis::stability::StabilityConfig,
    case: &Case,
    coupled: bool,
    dof: usize,
) -> Result<(), ModelError> {
    if !coupled {
        return Err(ModelError::invalid(
            "stability",
            "given for a case without [aero]",
            "a coupled case (the analysis couples the structure to the air)",
        ));
    }
    if st.heights.is_some() && case.wing.is_none() {
        return Err(ModelError::invalid(
            "stability.heights",
            "given for a [system] case",
            "coupled [wing] cases (a [system] places its bodies and aero.ground itself)",
        ));
    }
    st.validate(dof)
}

impl CoupledAeroPlan {
    fn build(
        case: &Case,
        model: &Model,
        modes: &Option<Result<Modes, ModelError>>,
        config: AeroConfig,
    ) -> Result<Self, CaseError> {
        let mesh = build_mesh(&config).map_err(aero_err)?;
        let map = LatticeMap::new(model, &case.surface_bodies(model)?, &mesh.nodes)?;
        let uvlm = UvlmSolver::from_config(&config).map_err(aero_err)?;
        count_uvlm_build();
        let dt = uvlm.dt();
        let steps = aero_steps(case.solver.t_end, dt, "solver.t_end")?;
        let output_every = (case.solver.output_dt / dt).round().max(1.0) as usize;
        // Every mode of the linearization, for the guard's message (a model without
        // a static equilibrium runs without the figure).
        let frequencies = match modes {
            Some(Ok(m)) => m.frequencies_hz.clone(),
            _ => Vec::new(),
        };
        Ok(Self {
            config,
            uvlm,
            map,
            dt,
            steps,
            output_every,
            nyquist: Nyquist::new(dt, &frequencies),
        })
    }
}

impl PrescribedPlan {
    fn build(case: AeroCase) -> Result<Self, CaseError> {
        let cfg = &case.aero;
        super::validate::count_aero_validation();
        cfg.validate()
            .map_err(|e| CaseError::Parse(e.to_string()))?;
        let mesh = build_mesh(cfg).map_err(aero_err)?;
        let uvlm = UvlmSolver::from_config(cfg).map_err(aero_err)?;
        count_uvlm_build();
        let (steps, dt) = time_grid(cfg);
        let motion = RigidMotion::new(
            &cfg.motion,
            cfg.flow.speed,
            cfg.ref_chord(),
            root_pitch_point(cfg),
        );
        Ok(Self {
            uvlm,
            nodes: mesh.nodes,
            motion,
            dt,
            steps,
            case,
        })
    }
}

static UVLM_BUILDS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

fn count_uvlm_build() {
    UVLM_BUILDS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
}

/// How many UVLM solvers plans have built in this process (a debug counter: one
/// per coupled or aerodynamics-only run).
pub fn uvlm_builds() -> usize {
    UVLM_BUILDS.load(std::sync::atomic::Ordering::Relaxed)
}
