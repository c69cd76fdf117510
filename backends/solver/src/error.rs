//! Typed errors: [`ProblemError`] from a problem's own functions, [`SolverError`]
//! from an integration.
use thiserror::Error;

/// An error raised by a problem's own functions (right-hand side, residual,
/// Jacobian), for example a load model that left its domain of validity.
///
/// It wraps any error type so that callers can downcast to their own error.
#[derive(Debug, Error)]
#[error(transparent)]
pub struct ProblemError(pub Box<dyn std::error::Error + Send + Sync + 'static>);

impl ProblemError {
    /// Wrap any error.
    pub fn new<E: std::error::Error + Send + Sync + 'static>(e: E) -> Self {
        Self(Box::new(e))
    }
    /// A problem error from a message.
    pub fn msg(message: impl Into<String>) -> Self {
        Self(message.into().into())
    }
    /// Downcast to the problem's own error type.
    pub fn downcast_ref<E: std::error::Error + 'static>(&self) -> Option<&E> {
        self.0.downcast_ref::<E>()
    }
}

/// Why an integration stopped before reaching its target. Every run-time variant
/// carries `t`, the time the solution had reached (the last accepted state).
#[derive(Debug, Error)]
pub enum SolverError {
    /// The step size fell below what floating point can resolve at this time.
    #[error("step size underflow at t = {t}: h = {h:e} is below the minimum step")]
    StepSizeUnderflow {
        /// Time reached.
        t: f64,
        /// Step size that was rejected.
        h: f64,
    },
    /// The step budget was exhausted.
    #[error("too many steps: {max_steps} steps taken, stopped at t = {t} (raise max_steps)")]
    TooManySteps {
        /// Time reached.
        t: f64,
        /// The limit that was hit.
        max_steps: usize,
    },
    /// At the method's recent steps the end of the run lies far beyond the step
    /// budget: the run was stopped early instead of spending the budget in vain.
    #[error(
        "stopped at t = {t}: at its recent steps (mean h = {mean_h:e} s) the end of the \
         run is {ahead:.1e} steps away, far beyond the step budget (max_steps = \
         {max_steps}); the motion is much faster than the run's length suggests (check \
         loads, stiffnesses and units) or the tolerances are tighter than needed"
    )]
    EndOutOfReach {
        /// Time reached.
        t: f64,
        /// Mean accepted step over the last window of steps.
        mean_h: f64,
        /// Steps to the end at that step.
        ahead: f64,
        /// The step budget.
        max_steps: usize,
    },
    /// An explicit method finds the problem stiff (its step held at its stability
    /// bound, h |lambda| about 3.3 for Dormand-Prince, instead of its accuracy bound),
    /// and at that step the run would not end within the step budget: raised when
    /// the budget is spent, or as soon as the end is known to be out of its reach.
    #[error(
        "stopped at t = {t}: the problem is stiff for {method} (its step, h = {h:e} s, \
         is held at the method's stability bound), and at that step the run does not end \
         within its step budget (max_steps = {max_steps}, at most 1e6 steps ahead once \
         stiff); an implicit method takes steps set by the accuracy instead"
    )]
    Stiff {
        /// Time reached.
        t: f64,
        /// The last step.
        h: f64,
        /// The limit that was hit.
        max_steps: usize,
        /// The explicit method.
        method: &'static str,
    },
    /// The state or its derivative became NaN or infinite.
    #[error("non-finite state at t = {t} (component {component})")]
    NonFinite {
        /// Time reached.
        t: f64,
        /// First offending component.
        component: usize,
    },
    /// The nonlinear (Newton) iteration failed repeatedly.
    #[error("nonlinear solver failed to converge at t = {t}: {detail}")]
    NonlinearConvergence {
        /// Time reached.
        t: f64,
        /// Backend detail.
        detail: String,
    },
    /// The linear solve failed (singular iteration matrix).
    #[error("linear solver failed at t = {t}: {detail}")]
    LinearSolve {
        /// Time reached.
        t: f64,
        /// Backend detail.
        detail: String,
    },
    /// The problem's own function returned an error.
    #[error("the problem failed at t = {t}: {source}")]
    Problem {
        /// Time reached.
        t: f64,
        /// The problem's error.
        #[source]
        source: ProblemError,
    },
    /// A backend-specific failure (for example an IDA return code).
    #[error("{backend} failed at t = {t}: {code}: {detail}")]
    Backend {
        /// Backend name.
        backend: &'static str,
        /// Time reached.
        t: f64,
        /// Symbolic return code.
        code: String,
        /// Message.
        detail: String,
    },
    /// The method cannot integrate problems of this form.
    #[error("{method} cannot integrate {form}: {hint}")]
    UnsupportedForm {
        /// Method name.
        method: &'static str,
        /// Description of the problem form.
        form: String,
        /// What to use instead.
        hint: String,
    },
    /// An option or input is outside its allowed range.
    #[error("invalid {field} = {value}: {allowed}")]
    InvalidInput {
        /// The field.
        field: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
}

impl SolverError {
    /// The time reached when the error happened, where there is one.
    pub fn time(&self) -> Option<f64> {
        match self {
            Self::StepSizeUnderflow { t, .. }
            | Self::TooManySteps { t, .. }
            | Self::EndOutOfReach { t, .. }
            | Self::Stiff { t, .. }
            | Self::NonFinite { t, .. }
            | Self::NonlinearConvergence { t, .. }
            | Self::LinearSolve { t, .. }
            | Self::Problem { t, .. }
            | Self::Backend { t, .. } => Some(*t),
            Self::UnsupportedForm { .. } | Self::InvalidInput { .. } => None,
        }
    }

    /// Shorthand for an [`SolverError::InvalidInput`].
    pub fn invalid(field: &'static str, value: impl ToString, allowed: impl Into<String>) -> Self {
        Self::InvalidInput {
            field,
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
