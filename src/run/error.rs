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
    /// The integration created more energy than a sound one could (half the energy
    /// in play, `ENERGY_GROWTH_FAILURE` in src/run/energy.rs): the run stops rather
    /// than end with a wrong answer.
    #[error(
        "the integration created energy: the balance grew by {growth} J by t = {t} s, \
         {percent:.0} % of the {in_play} J in play (/structure/energy/total); {remedy}"
    )]
    EnergyCreated {
        /// Time of the record where the growth passed the limit.
        t: f64,
        /// The growth (J), to four digits.
        growth: String,
        /// The energy in play (J), to four digits.
        in_play: String,
        /// The growth in percent of the energy in play.
        percent: f64,
        /// What to do about it.
        remedy: &'static str,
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
