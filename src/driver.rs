//! From a case to a run: model, initial state, formulation and backend dispatch.
use crate::case::{BackendConfig, Case, CaseError, Initial};
use crate::formulation::{FormulationKind, Ggl, Index1, Index3, JointCoordinates, Structural};
use crate::model::{Model, ModelError};
use crate::modes::static_equilibrium;
use crate::sim::{run, RunError, Sink, Summary};
use wingdyn_diffsol::{DiffsolBdf, DiffsolSdirk};
use wingdyn_rk::{Dopri5, Rk4};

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

fn with_backend<P: Structural>(
    backend: BackendConfig,
    problem: P,
    y0: &[f64],
    t_out: &[f64],
    sink: &mut dyn Sink,
) -> Result<Summary, RunError> {
    match backend {
        BackendConfig::Rk4 { dt } => run(&Rk4::new(dt), problem, 0.0, y0, t_out, sink),
        BackendConfig::Dopri5 { rtol, atol } => {
            run(&Dopri5::new(rtol, atol), problem, 0.0, y0, t_out, sink)
        }
        BackendConfig::DiffsolBdf { rtol, atol } => {
            run(&DiffsolBdf::new(rtol, atol), problem, 0.0, y0, t_out, sink)
        }
        BackendConfig::DiffsolSdirk { rtol, atol } => run(
            &DiffsolSdirk::new(rtol, atol),
            problem,
            0.0,
            y0,
            t_out,
            sink,
        ),
        #[cfg(feature = "ida")]
        BackendConfig::Ida {
            rtol,
            atol,
            max_order,
        } => {
            let mut m = wingdyn_ida::Ida::new(rtol, atol);
            m.max_order = max_order;
            run(&m, problem, 0.0, y0, t_out, sink)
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
    let mut k = crate::formulation::kinematics::Kinematics::new(model);
    k.q.copy_from_slice(&model.q_ref);
    for &s in &model.root.slots {
        for c in 0..3 {
            let (x, xd, _) = model.root_coordinate(s, c, 0.0);
            k.q[3 * s + c] = x;
            k.qd[3 * s + c] = xd;
        }
    }
    Some(k)
}

/// Run a case, handing records to `sink`.
pub fn run_case(case: &Case, sink: &mut dyn Sink) -> Result<Summary, DriverError> {
    let (model, _) = case.model()?;
    let (jc, theta0, rates, k) = match JointCoordinates::new(model.clone()) {
        Ok(mut jc) => {
            let theta0 = initial_theta(case, &model)?;
            let rates = initial_rates(case, &mut jc, &theta0)?;
            let k = jc.kinematics(&theta0, &rates, 0.0).clone();
            (Some(jc), theta0, rates, k)
        }
        // A closed loop or a free body: the natural-coordinate formulations start
        // at rest in the reference configuration (which satisfies Phi = 0).
        Err(e) => match closed_loop_start(case, &model) {
            Some(k) => (None, vec![], vec![], k),
            None => return Err(e.into()),
        },
    };
    let t_out = case.output_times();
    let b = case.solver.backend;
    let summary = match case.solver.formulation {
        FormulationKind::JointCoordinates => {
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
            with_backend(b, p, &y0, &t_out, sink)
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
            with_backend(b, p, &y0, &t_out, sink)
        }
        FormulationKind::Ggl => {
            let (p, y0) = start(Ggl::new(model), &theta0, &rates, &k.q, &k.qd);
            with_backend(b, p, &y0, &t_out, sink)
        }
        FormulationKind::Index3 => {
            let (p, y0) = start(Index3::new(model), &theta0, &rates, &k.q, &k.qd);
            with_backend(b, p, &y0, &t_out, sink)
        }
    }?;
    Ok(summary)
}
