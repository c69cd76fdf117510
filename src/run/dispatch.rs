//! From a plan's formulation and backend to a typed problem and method: the one
//! place the run crosses from configuration into generic code.
use wingdyn_solver::{Method, SolverError};

use super::{Ended, RunError};
use crate::case::{MethodJob, StructurePlan};
use crate::formulation::{FormulationKind, Ggl, Index1, Index3, Structural};

/// A run of a structural problem with a method.
pub(crate) trait ProblemJob {
    /// Run `problem` from `y0` at t = 0 with `method`.
    fn with<P: Structural, M: Method>(self, method: &M, problem: P, y0: Vec<f64>) -> Ended;
}

/// A run that could not start: its method or problem could not be built.
impl From<SolverError> for Ended {
    fn from(e: SolverError) -> Self {
        Ended::failed_at_start(RunError::Solver(e))
    }
}

struct OnBackend<J, P> {
    job: J,
    problem: P,
    y0: Vec<f64>,
}

impl<J: ProblemJob, P: Structural> MethodJob for OnBackend<J, P> {
    type Output = Ended;
    fn with<M: Method>(self, method: &M) -> Ended {
        self.job.with(method, self.problem, self.y0)
    }
    fn without(self, error: SolverError) -> Ended {
        error.into()
    }
}

fn on_backend<J: ProblemJob, P: Structural>(plan: &StructurePlan, job: J, mut problem: P) -> Ended {
    let s = &plan.start;
    let y0 = problem.state_from(0.0, &s.theta, &s.rates, &s.q, &s.qd);
    plan.case
        .solver
        .backend
        .with_method(OnBackend { job, problem, y0 })
}

/// Run `job` with the plan's formulation and backend.
pub(crate) fn dispatch<J: ProblemJob>(plan: &StructurePlan, job: J) -> Ended {
    let model = plan.model.clone();
    match plan.case.solver.formulation {
        FormulationKind::JointCoordinates => match plan.start.joint.clone() {
            Some(jc) => on_backend(plan, job, jc),
            // The plan refuses joint coordinates for a model without them.
            None => SolverError::invalid(
                "solver.formulation",
                "joint-coordinates",
                "an open tree without drives",
            )
            .into(),
        },
        FormulationKind::Index1 {
            alpha,
            beta,
            projection,
        } => on_backend(
            plan,
            job,
            Index1::new(model, alpha, beta, projection)
                .with_projection_tolerances(plan.case.solver.backend.tolerances()),
        ),
        FormulationKind::Ggl => on_backend(plan, job, Ggl::new(model)),
        FormulationKind::Index3 => on_backend(plan, job, Index3::new(model)),
    }
}
