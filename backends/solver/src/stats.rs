//! [`Stats`], the work counters every stepper reports.
use std::ops::AddAssign;

/// Work counters of an integration. Every backend fills the fields it can; a field a
/// method has no use for (Jacobians for explicit Runge-Kutta) stays zero.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps (error test failures plus nonlinear-convergence failures).
    pub rejected_steps: usize,
    /// Evaluations of the right-hand side or residual.
    pub rhs_evals: usize,
    /// Jacobian evaluations.
    pub jacobian_evals: usize,
    /// Linear solves.
    pub linear_solves: usize,
    /// Nonlinear (Newton) iterations.
    pub nonlinear_iterations: usize,
    /// Nonlinear convergence failures.
    pub nonlinear_failures: usize,
    /// Restarts after an input discontinuity.
    pub restarts: usize,
}

impl AddAssign for Stats {
    fn add_assign(&mut self, o: Self) {
        self.steps += o.steps;
        self.rejected_steps += o.rejected_steps;
        self.rhs_evals += o.rhs_evals;
        self.jacobian_evals += o.jacobian_evals;
        self.linear_solves += o.linear_solves;
        self.nonlinear_iterations += o.nonlinear_iterations;
        self.nonlinear_failures += o.nonlinear_failures;
        self.restarts += o.restarts;
    }
}
