//! The two traits of an integration: [`Method`] (options that build a stepper) and
//! [`Stepper`] (a running integration).
use crate::{Problem, SolverError, Stats};

/// An integration method: a small options struct that builds a [`Stepper`].
pub trait Method {
    /// The stepper this method builds for problem type `P`.
    type Stepper<P: Problem>: Stepper<P>;

    /// Short name of the method, for tables and errors (for example `"dopri5"`).
    fn name(&self) -> &'static str;

    /// Whether this method can integrate problems of `form`; the error says why not
    /// and what to use instead.
    fn check_form(&self, form: crate::Form) -> Result<(), SolverError>;

    /// Start an integration of `problem` at `t0` from `y0`. Implicit methods compute
    /// consistent `y'(t0)` (and algebraic components) themselves.
    fn init<P: Problem>(
        &self,
        problem: P,
        t0: f64,
        y0: &[f64],
    ) -> Result<Self::Stepper<P>, SolverError>;
}

/// A running integration. It owns its problem (reach it with
/// [`Stepper::problem_mut`] to change inputs between steps) and its state.
pub trait Stepper<P> {
    /// Current time.
    fn t(&self) -> f64;
    /// Current state.
    fn y(&self) -> &[f64];
    /// Current derivative `y'`.
    fn yp(&self) -> &[f64];

    /// Advance to `t_stop` and stop exactly there (`t() == t_stop` on success).
    /// The step size is cut so that no step passes `t_stop`. Asking for a time
    /// before [`Stepper::t`] is an error.
    fn advance_to(&mut self, t_stop: f64) -> Result<(), SolverError>;

    /// Take one internal step towards `t_limit` (never past it) and return the new
    /// time. Together with [`Stepper::interpolate`] this gives dense output.
    fn step(&mut self, t_limit: f64) -> Result<f64, SolverError>;

    /// The solution at `t` inside the last step `[t_prev, t()]`, from the method's
    /// continuous extension. Outside that interval it is an error.
    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), SolverError>;

    /// `y'` at `t` inside the last step, from the method's continuous extension,
    /// where the method gives it (`Ok(false)` by default: a caller that needs `y'`
    /// then has it only at the step ends, [`Stepper::yp`]).
    fn interpolate_rate(&self, t: f64, yp: &mut [f64]) -> Result<bool, SolverError> {
        let _ = (t, yp);
        Ok(false)
    }

    /// The inputs of the problem changed discontinuously at the current time: drop
    /// the step history and restart (the state is kept).
    fn restart(&mut self) -> Result<(), SolverError>;

    /// Replace the state at the current time (for example after projecting it onto
    /// the constraints) and restart.
    fn set_state(&mut self, y: &[f64]) -> Result<(), SolverError>;

    /// Go back (or forward) to time `t` with state `y` and restart there, as if the
    /// integration had started at `(t, y)`: for the sub-iterations of a strongly
    /// coupled step, which repeat a step from its start. Counters keep running.
    fn reset(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError>;

    /// True when a caller that only samples the solution should step past a sample
    /// time and interpolate it rather than shorten a step to land on it: implicit
    /// adaptive methods, for which a shortened step also costs a Jacobian and the
    /// order history, and whose interpolant is of the steps' own order. By default
    /// false: fixed-step methods land on output times that are multiples of their
    /// step, and an explicit Runge-Kutta method's dense output is an order below its
    /// steps while landing costs it one shortened step.
    fn interpolates_outputs(&self) -> bool {
        false
    }

    /// The time the run ends. A method may use it to stop early, with a typed
    /// error, a run it cannot finish within its step budget. By default unused.
    fn set_horizon(&mut self, _t_end: f64) {}

    /// The inputs changed at the current time by an amount the step-size control can
    /// absorb (the next aero step's load): continue from the current state, keeping
    /// the step size and whatever history stays valid. By default a full
    /// [`Stepper::restart`].
    fn inputs_changed(&mut self) -> Result<(), SolverError> {
        self.restart()
    }

    /// [`Stepper::reset`] to `(t, y)` keeping the step size (a repeated coupled step
    /// starts as its first attempt did). By default a full reset.
    fn rewind(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        self.reset(t, y)
    }

    /// Work counters since `init`.
    fn stats(&self) -> Stats;

    /// The problem being integrated.
    fn problem(&self) -> &P;
    /// The problem being integrated, mutably.
    fn problem_mut(&mut self) -> &mut P;
}
