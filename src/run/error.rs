//! How a run fails: typed errors with the time reached.
use thiserror::Error;
use wingdyn_aero::AeroError;
use wingdyn_solver::SolverError;

/// A coupled run failed in the aerodynamics.
#[derive(Debug, thiserror::Error)]
#[error("aerodynamics failed at t = {t}: {source}")]
pub struct AeroFailure {
    /// Time reached.
    pub t: f64,
    /// Cause.
    #[source]
    pub source: AeroError,
}

/// A failed run: what went wrong and when. Records up to the failure were delivered.
#[derive(Debug, Error)]
pub enum RunError {
    /// The integrator failed.
    #[error("integration failed: {0}")]
    Solver(#[from] SolverError),
    /// The aerodynamics failed (coupled runs).
    #[error(transparent)]
    Aero(#[from] AeroFailure),
    /// The strongly coupled iteration of a step did not converge.
    #[error(
        "coupling did not converge at t = {t}: load residual {residual:.3e} after \
         {iterations} iterations (coupling.tolerance = {tolerance:e}); reduce the aero \
         step, raise coupling.max_iterations or lower coupling.relaxation"
    )]
    Coupling {
        /// Start of the step that failed (last converged time).
        t: f64,
        /// Iterations made.
        iterations: usize,
        /// Relative residual of the last iterate.
        residual: f64,
        /// Tolerance asked.
        tolerance: f64,
    },
    /// The run asks for something its formulation cannot do (the plan refuses
    /// such cases; this guards the library path).
    #[error("not supported: {what}")]
    Unsupported {
        /// What.
        what: &'static str,
    },
    /// The output sink failed.
    #[error("output failed at t = {t}: {message}")]
    Output {
        /// Time of the record.
        t: f64,
        /// Message.
        message: String,
    },
}
