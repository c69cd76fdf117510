//! The initial state of a run, from the case's initial condition: joint
//! coordinates and rates where the model is an open tree, moved onto the drives at
//! t = 0, and the natural coordinates and velocities they give.
use faer::linalg::solvers::Solve;

use super::schema::{Case, Initial};
use crate::formulation::kinematics::Kinematics;
use crate::formulation::modes::modes;
use crate::formulation::statics::static_equilibrium;
use crate::formulation::{FormulationKind, Index1, JointCoordinates};
use crate::model::{Model, ModelError};

/// The state a run starts from (t = 0).
#[derive(Clone)]
pub struct Start {
    /// Joint coordinates (empty for a model joint coordinates cannot describe).
    pub theta: Vec<f64>,
    /// Joint rates (rad/s, m/s).
    pub rates: Vec<f64>,
    /// Natural coordinates.
    pub q: Vec<f64>,
    /// Natural velocities.
    pub qd: Vec<f64>,
    /// The joint-coordinate formulation of the model at the start, for runs in
    /// joint coordinates (`None` for closed loops, free bodies and drives).
    pub joint: Option<JointCoordinates>,
}

impl Start {
    /// The start of `model` for `case`; `formulation` joint coordinates needs a model
    /// they can describe.
    pub fn new(
        case: &Case,
        model: &Model,
        formulation: FormulationKind,
    ) -> Result<Self, ModelError> {
        // Driven points: the tree without the drives positions the system, which is
        // then moved onto the drives at t = 0 (`drive_start`).
        let tree = model.without_drives();
        let (jc, theta, rates, mut k) = match JointCoordinates::new(tree.clone()) {
            Ok(mut jc) => {
                let mut theta0 = initial_theta(case, &tree)?;
                let rates = initial_rates(case, &mut jc, &theta0)?;
                drive_theta(model, &mut jc, &mut theta0, &rates)?;
                let k = jc.kinematics(&theta0, &rates, 0.0).clone();
                (Some(jc), theta0, rates, k)
            }
            // A closed loop or a free body: the natural-coordinate formulations start
            // at rest in the reference configuration (which satisfies Phi = 0).
            Err(e) => match closed_loop_start(case, &tree) {
                Some(k) => (None, vec![], vec![], k),
                None => return Err(e),
            },
        };
        let drives = !model.drives.is_empty();
        if drives {
            drive_start(model, &mut k.q, &mut k.qd)?;
        }
        let joint = if drives { None } else { jc };
        if formulation == FormulationKind::JointCoordinates && joint.is_none() {
            return Err(JointCoordinates::new(model.clone())
                .err()
                .unwrap_or_else(|| {
                    ModelError::invalid("solver.formulation", "joint-coordinates", "an open tree")
                }));
        }
        Ok(Self {
            theta,
            rates,
            q: k.q,
            qd: k.qd,
            joint,
        })
    }
}

/// Initial joint coordinates (at rest) for the case's initial condition.
pub fn initial_theta(case: &Case, model: &Model) -> Result<Vec<f64>, ModelError> {
    match &case.initial {
        Initial::Rest => Ok(match &case.system {
            Some(s) => s.initial_joint_state().0,
            None => vec![0.0; model.ndof()],
        }),
        Initial::Static | Initial::ModalVelocity { .. } => {
            static_equilibrium(&mut JointCoordinates::new(model.clone())?)
        }
        Initial::ReleasedTipLoad { force } => {
            let mut loaded = model.clone();
            loaded.point_loads.push(case.tip_load(model, *force));
            static_equilibrium(&mut JointCoordinates::new(loaded)?)
        }
    }
}

/// Initial joint rates: zero for `[wing]`, from the joints and bodies of `[system]`;
/// plus the initial modal velocity.
pub fn initial_rates(
    case: &Case,
    jc: &mut JointCoordinates,
    theta0: &[f64],
) -> Result<Vec<f64>, ModelError> {
    let mut rates = match &case.system {
        Some(s) => s.initial_rates(jc, theta0, &s.initial_joint_state().1)?,
        None => vec![0.0; theta0.len()],
    };
    if let Initial::ModalVelocity { mode, rate } = case.initial {
        let d = theta0.len();
        if mode == 0 || mode > d {
            return Err(ModelError::invalid(
                "initial.mode",
                mode,
                format!("1 ..= {d} (the structure's degrees of freedom)"),
            ));
        }
        let shapes = modes(jc, mode)?.shapes;
        let phi = &shapes[mode - 1];
        let peak = phi.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for (r, p) in rates.iter_mut().zip(phi) {
            *r += rate * p / peak;
        }
    }
    Ok(rates)
}

/// The start of a model the joint coordinates cannot describe: at rest in the
/// reference configuration, if the case asks for nothing else.
fn closed_loop_start(case: &Case, model: &Model) -> Option<Kinematics> {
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
    let mut k = Kinematics::new(model);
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
) -> Result<(), ModelError> {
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
            ));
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
fn drive_start(model: &Model, q: &mut [f64], qd: &mut [f64]) -> Result<(), ModelError> {
    let n = model.nq();
    let mut y: Vec<f64> = q.iter().chain(qd.iter()).copied().collect();
    let mut phi_q = faer::Mat::zeros(model.nc(), n);
    let (mut phi, mut phit) = (vec![0.0; model.nc()], vec![0.0; model.nc()]);
    crate::formulation::project_onto(
        model,
        0.0,
        &mut y,
        crate::formulation::ProjectionThresholds::always(),
        (&mut phi_q, &mut phi, &mut phit),
    );
    model.phi(&y[..n], 0.0, &mut phi);
    let worst = phi.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    if !phi.iter().all(|v| v.abs() < DRIVE_START_TOL) {
        let d = &model.drives[0];
        return Err(ModelError::invalid(
            format!("drives.{}", d.name),
            format!("a start the constraints miss by {worst:.3e} after correction"),
            "drives whose positions at t = 0 the mechanism can reach from its initial configuration",
        ));
    }
    q.copy_from_slice(&y[..n]);
    let mut i1 = Index1::new(model.clone(), 0.0, 0.0, false);
    // From the tree's own velocities: `project_onto` also made the velocities
    // consistent, but by the Euclidean norm, which is not what an impulse does.
    let v = i1.impulsive_velocities(0.0, q, qd)?;
    qd.copy_from_slice(&v);
    Ok(())
}
