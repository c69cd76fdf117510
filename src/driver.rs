//! From a case to a run: model, initial state, formulation and backend dispatch.
use crate::case::{BackendConfig, Case, CaseError, Initial};
use crate::coupling::{run_coupled, Coupled, CouplingConfig, LatticeMap};
use crate::formulation::{FormulationKind, Ggl, Index1, Index3, JointCoordinates, Structural};
use crate::model::{Model, ModelError};
use crate::modes::static_equilibrium;
use crate::sim::{run, RunError, Sink, Summary};
use faer::linalg::solvers::Solve;
use wingdyn_aero::UvlmSolver;
use wingdyn_diffsol::{DiffsolBdf, DiffsolSdirk};
use wingdyn_rk::{Dopri5, Rk4};
use wingdyn_solver::Method;

/// A run that could not start or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum DriverError {
    /// The case is invalid.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// The model rejected the case.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The run failed (records up to the failure were delivered).
    #[error(transparent)]
    Run(#[from] RunError),
}

/// Initial joint coordinates (at rest) for the case's initial condition.
pub fn initial_theta(case: &Case, model: &Model) -> Result<Vec<f64>, ModelError> {
    match &case.initial {
        Initial::Rest => Ok(match &case.system {
            Some(s) => s.initial_joint_state().0,
            None => vec![0.0; model.ndof()],
        }),
        Initial::Static => static_equilibrium(&mut JointCoordinates::new(model.clone())?),
        Initial::ReleasedTipLoad { force } => {
            let mut loaded = model.clone();
            loaded.point_loads.push(case.tip_load(model, *force));
            static_equilibrium(&mut JointCoordinates::new(loaded)?)
        }
    }
}

/// What to do with a formulation on a backend: integrate the structure alone, or
/// couple it to the UVLM.
pub trait Job {
    /// Run `problem` from `y0` at t = 0 with `method`.
    fn go<P: Structural, M: Method>(
        &mut self,
        method: &M,
        problem: P,
        y0: &[f64],
    ) -> Result<Summary, RunError>;
}

/// A structure-only run with records at `t_out`.
pub struct Plain<'a> {
    /// Output times.
    pub t_out: &'a [f64],
    /// Where records go.
    pub sink: &'a mut dyn Sink,
}

impl Job for Plain<'_> {
    fn go<P: Structural, M: Method>(
        &mut self,
        method: &M,
        problem: P,
        y0: &[f64],
    ) -> Result<Summary, RunError> {
        run(method, problem, 0.0, y0, self.t_out, self.sink)
    }
}

/// A coupled run.
pub struct CoupledJob<'a> {
    /// The UVLM at its initial state (cloned for each run).
    pub aero: &'a UvlmSolver,
    /// Lattice nodes on the bodies.
    pub map: &'a LatticeMap,
    /// Coupling options.
    pub config: &'a CouplingConfig,
    /// End time.
    pub t_end: f64,
    /// A record every this many aero steps.
    pub output_every: usize,
    /// Where records go.
    pub sink: &'a mut dyn Sink,
}

impl Job for CoupledJob<'_> {
    fn go<P: Structural, M: Method>(
        &mut self,
        method: &M,
        problem: P,
        y0: &[f64],
    ) -> Result<Summary, RunError> {
        let mut aero = self.aero.clone();
        let c = Coupled {
            aero: &mut aero,
            map: self.map,
            config: self.config,
            t_end: self.t_end,
            output_every: self.output_every,
        };
        run_coupled(method, problem, y0, c, self.sink)
    }
}

/// Run `job` with the backend `backend` builds.
pub fn with_backend<P: Structural, J: Job>(
    backend: BackendConfig,
    problem: P,
    y0: &[f64],
    job: &mut J,
) -> Result<Summary, RunError> {
    match backend {
        BackendConfig::Rk4 { dt } => job.go(&Rk4::new(dt), problem, y0),
        BackendConfig::Dopri5 { rtol, atol } => job.go(&Dopri5::new(rtol, atol), problem, y0),
        BackendConfig::DiffsolBdf { rtol, atol } => {
            job.go(&DiffsolBdf::new(rtol, atol), problem, y0)
        }
        BackendConfig::DiffsolSdirk { rtol, atol } => {
            job.go(&DiffsolSdirk::new(rtol, atol), problem, y0)
        }
        #[cfg(feature = "ida")]
        BackendConfig::Ida {
            rtol,
            atol,
            max_order,
        } => {
            let mut m = wingdyn_ida::Ida::new(rtol, atol);
            m.max_order = max_order;
            job.go(&m, problem, y0)
        }
        #[cfg(not(feature = "ida"))]
        BackendConfig::Ida { .. } => Err(RunError::Solver(
            wingdyn_solver::SolverError::UnsupportedForm {
                method: "ida",
                form: "any problem".into(),
                hint: "this build has no SUNDIALS IDA (built without the `ida` feature); \
                       use diffsol-bdf or diffsol-sdirk"
                    .into(),
            },
        )),
    }
}

/// Initial joint rates: zero for `[wing]`, from the joints and bodies of `[system]`.
pub fn initial_rates(
    case: &Case,
    jc: &mut JointCoordinates,
    theta0: &[f64],
) -> Result<Vec<f64>, ModelError> {
    match &case.system {
        Some(s) => s.initial_rates(jc, theta0, &s.initial_joint_state().1),
        None => Ok(vec![0.0; theta0.len()]),
    }
}

fn start<P: Structural>(
    mut p: P,
    theta: &[f64],
    theta_d: &[f64],
    q: &[f64],
    qd: &[f64],
) -> (P, Vec<f64>) {
    let y0 = p.state_from(0.0, theta, theta_d, q, qd);
    (p, y0)
}

/// The UVLM and the lattice map of a coupled case (`None` for a structure-only case).
pub fn coupled_parts(
    case: &Case,
    model: &Model,
) -> Result<Option<(UvlmSolver, LatticeMap)>, DriverError> {
    let Some(cfg) = case.coupled_aero()? else {
        return Ok(None);
    };
    let aero_err = |e: wingdyn_aero::AeroError| {
        ModelError::invalid("aero", e.to_string(), "a valid [aero] table")
    };
    let mesh = wingdyn_aero::build_mesh(&cfg).map_err(aero_err)?;
    let map = LatticeMap::new(model, &case.span_stations(), &mesh.nodes)?;
    let aero = UvlmSolver::from_config(&cfg).map_err(aero_err)?;
    Ok(Some((aero, map)))
}

/// The start of a model the joint coordinates cannot describe: at rest in the
/// reference configuration, if the case asks for nothing else.
fn closed_loop_start(
    case: &Case,
    model: &Model,
) -> Option<crate::formulation::kinematics::Kinematics> {
    let sys = case.system.as_ref()?;
    let (th, thd) = sys.initial_joint_state();
    let moving = sys
        .bodies
        .iter()
        .any(|b| b.velocity.is_some() || b.angular_velocity.is_some());
    if !matches!(case.initial, Initial::Rest) || moving || th.iter().chain(&thd).any(|v| *v != 0.0)
    {
        return None;
    }
    // At rest relative to the root: every slot moves rigidly with the root's pose
    // at t = 0, which keeps Phi = 0 and Phi_q q' + Phi_t = 0.
    let mut k = crate::formulation::kinematics::Kinematics::new(model);
    let pose = model.root_pose(0.0);
    for s in 0..model.slot_kinds.len() {
        let (x, xd, _) = model.root_slot(&pose, s);
        k.q[3 * s..3 * s + 3].copy_from_slice(x.as_slice());
        k.qd[3 * s..3 * s + 3].copy_from_slice(xd.as_slice());
    }
    Some(k)
}

/// Tolerance on `|Phi|` after moving the start onto the drives (m): the
/// Gauss-Newton correction converges quadratically to round-off, so anything left
/// above this means the drives cannot be met from this configuration.
const DRIVE_START_TOL: f64 = 1e-9;

/// Put the tree's joint coordinates where the drives ask at t = 0: the
/// minimum-norm Gauss-Newton correction of `theta` that satisfies the drive rows,
/// so joints that do not move a driven point keep their initial values. The drive
/// rows are linear in `q`, their Jacobian in `theta` is `Phi_drive,q R(theta)`.
fn drive_theta(
    model: &Model,
    jc: &mut JointCoordinates,
    theta: &mut [f64],
    rates: &[f64],
) -> Result<(), DriverError> {
    let (row0, nd, dof) = (model.drive_row(), model.drives.len(), theta.len());
    if nd == 0 || dof == 0 {
        return Ok(());
    }
    let mut phi = vec![0.0; model.nc()];
    for _ in 0..20 {
        let k = jc.kinematics(theta, rates, 0.0);
        model.phi(&k.q, 0.0, &mut phi);
        let d = &phi[row0..];
        let jac = faer::Mat::from_fn(nd, dof, |i, j| {
            let drive = &model.drives[i];
            drive
                .point
                .terms
                .iter()
                .map(|&(c, s)| c * k.r[(3 * s + drive.axis, j)])
                .sum::<f64>()
        });
        let jjt = &jac * jac.transpose();
        let Ok(llt) = jjt.llt(faer::Side::Lower) else {
            // A row of zeros, or two drives asking the same of the tree.
            let i = (0..nd)
                .find(|&i| (0..dof).all(|j| jac[(i, j)].abs() < 1e-12))
                .unwrap_or(0);
            let drive = &model.drives[i];
            return Err(ModelError::invalid(
                format!("drives.{}.{}", drive.name, ["x", "y", "z"][drive.axis]),
                "a coordinate the joints cannot move, or one another drive also sets",
                "drives on coordinates the mechanism is free to move, each set once",
            )
            .into());
        };
        if d.iter().all(|v| v.abs() < 1e-13) {
            return Ok(());
        }
        let mut mu = faer::Mat::from_fn(nd, 1, |i, _| d[i]);
        llt.solve_in_place(mu.as_mut());
        let step = jac.transpose() * &mu;
        for (j, th) in theta.iter_mut().enumerate() {
            *th -= step[(j, 0)];
        }
    }
    // Not converged: `drive_start` reports what is left.
    Ok(())
}

/// Move the state `(q, q')` of the tree at t = 0 onto the drives: positions by the
/// least-squares (Gauss-Newton) correction onto `Phi(q, 0) = 0`, which leaves a start
/// that already satisfies them alone; velocities by the impulse the drives apply if
/// their motion does not start at rest ([`Index1::impulsive_velocities`]).
fn drive_start(model: &Model, q: &mut [f64], qd: &mut [f64]) -> Result<(), DriverError> {
    let n = model.nq();
    let mut y: Vec<f64> = q.iter().chain(qd.iter()).copied().collect();
    let mut phi_q = faer::Mat::zeros(model.nc(), n);
    let (mut phi, mut phit) = (vec![0.0; model.nc()], vec![0.0; model.nc()]);
    crate::formulation::project_onto(model, 0.0, &mut y, &mut phi_q, &mut phi, &mut phit);
    model.phi(&y[..n], 0.0, &mut phi);
    let worst = phi.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    if !phi.iter().all(|v| v.abs() < DRIVE_START_TOL) {
        let d = &model.drives[0];
        return Err(ModelError::invalid(
            format!("drives.{}", d.name),
            format!("a start the constraints miss by {worst:.3e} after correction"),
            "drives whose positions at t = 0 the mechanism can reach from its initial configuration",
        )
        .into());
    }
    q.copy_from_slice(&y[..n]);
    let mut i1 = Index1::new(model.clone(), 0.0, 0.0, false);
    // From the tree's own velocities: `project_onto` also made the velocities
    // consistent, but by the Euclidean norm, which is not what an impulse does.
    let v = i1.impulsive_velocities(0.0, q, qd)?;
    qd.copy_from_slice(&v);
    Ok(())
}

/// Run `job` for the case's formulation and backend from its initial condition.
pub fn run_job<J: Job>(case: &Case, model: Model, job: &mut J) -> Result<Summary, DriverError> {
    // Driven points: the tree without the drives positions the system, which is
    // then moved onto the drives at t = 0 (`drive_start`).
    let tree = model.without_drives();
    let (jc, theta0, rates, mut k) = match JointCoordinates::new(tree.clone()) {
        Ok(mut jc) => {
            let mut theta0 = initial_theta(case, &tree)?;
            let rates = initial_rates(case, &mut jc, &theta0)?;
            drive_theta(&model, &mut jc, &mut theta0, &rates)?;
            let k = jc.kinematics(&theta0, &rates, 0.0).clone();
            (Some(jc), theta0, rates, k)
        }
        // A closed loop or a free body: the natural-coordinate formulations start
        // at rest in the reference configuration (which satisfies Phi = 0).
        Err(e) => match closed_loop_start(case, &tree) {
            Some(k) => (None, vec![], vec![], k),
            None => return Err(e.into()),
        },
    };
    let drives = !model.drives.is_empty();
    if drives {
        drive_start(&model, &mut k.q, &mut k.qd)?;
    }
    let b = case.solver.backend;
    let summary = match case.solver.formulation {
        FormulationKind::JointCoordinates => {
            let jc = if drives { None } else { jc };
            let Some(jc) = jc else {
                return Err(JointCoordinates::new(model).err().map_or_else(
                    || {
                        DriverError::Model(ModelError::invalid(
                            "solver.formulation",
                            "joint-coordinates",
                            "an open tree",
                        ))
                    },
                    DriverError::Model,
                ));
            };
            let (p, y0) = start(jc, &theta0, &rates, &k.q, &k.qd);
            with_backend(b, p, &y0, job)
        }
        FormulationKind::Index1 {
            alpha,
            beta,
            projection,
        } => {
            let (p, y0) = start(
                Index1::new(model, alpha, beta, projection),
                &theta0,
                &rates,
                &k.q,
                &k.qd,
            );
            with_backend(b, p, &y0, job)
        }
        FormulationKind::Ggl => {
            let (p, y0) = start(Ggl::new(model), &theta0, &rates, &k.q, &k.qd);
            with_backend(b, p, &y0, job)
        }
        FormulationKind::Index3 => {
            let (p, y0) = start(Index3::new(model), &theta0, &rates, &k.q, &k.qd);
            with_backend(b, p, &y0, job)
        }
    }?;
    Ok(summary)
}

/// Run a case (structure-only or coupled), handing records to `sink`.
pub fn run_case(case: &Case, sink: &mut dyn Sink) -> Result<Summary, DriverError> {
    let (model, _) = case.model()?;
    match coupled_parts(case, &model)? {
        None => {
            let t_out = case.output_times();
            run_job(
                case,
                model,
                &mut Plain {
                    t_out: &t_out,
                    sink,
                },
            )
        }
        Some((aero, map)) => {
            let output_every = (case.solver.output_dt / aero.dt()).round().max(1.0) as usize;
            let mut job = CoupledJob {
                aero: &aero,
                map: &map,
                config: &case.coupling,
                t_end: case.solver.t_end,
                output_every,
                sink,
            };
            run_job(case, model, &mut job)
        }
    }
}
