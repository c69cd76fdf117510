//! The generalized-alpha method: implicit, second order, with the damping of the
//! frequencies the step cannot resolve set by the spectral radius at infinite
//! frequency `rho_inf` (1: none; 0: annihilated in one step); a fixed step, or one
//! chosen from a local error estimate of the coordinates ([`control`]). Two forms of
//! one method, chosen by the problem's form:
//!
//! * explicit ODEs `y' = f(t, y)` (joint coordinates, index-1): the first-order
//!   method of Jansen, Whiting & Hulbert ([`first_order`]);
//! * index-3 DAEs in the second-order form `y = [q, v, lambda]`, `q' = v`,
//!   `M v' = f(q, v, lambda, t)`, `0 = Phi(q, t)` (the natural-coordinate index-3
//!   formulation): Chung & Hulbert's method on the accelerations with the
//!   constraints at the step's end (Arnold & Bruls, [`index3`]).
mod control;
mod first_order;
mod index3;

use wingdyn_solver::{check_stop, Form, Method, Problem, SolverError, Stats, Stepper, Tolerances};

pub use control::StepSize;
pub use first_order::FirstOrderStepper;
pub(crate) use index3::Blocks;
pub use index3::{Index3Stepper, INDEX3_RHO_MAX};

/// Newton's iterations converge when the weighted RMS of the last update of the
/// state, with weights `NEWTON_ATOL + NEWTON_RTOL |y|`, is below 1: far below the
/// method's own truncation error at the steps it is used with.
pub(crate) const NEWTON_RTOL: f64 = 1e-9;
pub(crate) const NEWTON_ATOL: f64 = 1e-10;
/// Newton iterations per attempt before the Jacobian is refreshed and the step tried
/// again.
const NEWTON_MAX: usize = 8;
/// A contraction of the Newton updates slower than this refreshes the Jacobian at the
/// next step.
const SLOW_RATE: f64 = 0.2;

/// A factorized Newton matrix built for step `built` serves a step `h` within this
/// relative difference: the steps cut to land on stop times differ from `dt` by
/// round-off (or little more), and the matrix only sets Newton's rate of
/// convergence, not its answer; refactoring for each of them cost 80 % of a
/// natural-coordinate run on the paper wing.
const STEP_SLACK: f64 = 0.05;

/// What a step of either form is made of, for the step loop they share
/// ([`take_step`]).
trait StepParts {
    /// The method and form, for messages.
    const WHAT: &'static str;
    /// The time reached.
    fn time(&self) -> f64;
    fn stats_mut(&mut self) -> &mut Stats;
    fn control_mut(&mut self) -> &mut control::StepControl;
    fn max_steps(&self) -> usize;
    /// Whether the Jacobian must be evaluated again before the next step.
    fn jacobian_stale(&self) -> bool;
    fn refresh_jacobian(&mut self) -> Result<(), SolverError>;
    /// Newton's solution of a step `h` with the current Jacobian; `None` when it
    /// does not converge.
    fn solve_step(&mut self, h: f64) -> Result<Option<Vec<f64>>, SolverError>;
    /// The error norm of a step `h` with Newton's solution `x` (0 for a fixed step).
    fn error_norm(&mut self, h: f64, x: &[f64]) -> f64;
    /// Take the step `h` to `t_new` with Newton's solution `x`.
    fn accept(&mut self, h: f64, t_new: f64, x: &[f64]) -> Result<(), SolverError>;
}

/// One step towards `t_limit` (never past it), retried shorter while Newton fails
/// with a fresh Jacobian or the error test fails; the time reached.
fn take_step<S: StepParts>(s: &mut S, t_limit: f64) -> Result<f64, SolverError> {
    let t = s.time();
    check_stop(t, t_limit)?;
    loop {
        if s.stats_mut().steps >= s.max_steps() {
            return Err(SolverError::TooManySteps {
                t,
                max_steps: s.max_steps(),
            });
        }
        let Some((h, last)) = s.control_mut().next(t, t_limit) else {
            return Ok(t);
        };
        let Some(x) = solve_refreshing(s, t, h)? else {
            continue;
        };
        let err = s.error_norm(h, &x);
        if let control::Verdict::Reject = s.control_mut().judge(t, h, err)? {
            s.stats_mut().rejected_steps += 1;
            continue;
        }
        let t_new = if last { t_limit } else { t + h };
        s.accept(h, t_new, &x)?;
        s.stats_mut().steps += 1;
        return Ok(t_new);
    }
}

/// Newton's solution of a step `h` from `t`, with a fresh Jacobian if the kept one
/// fails; `None` when that fails too and the controller cut the step (a fixed step
/// fails with [`SolverError::NonlinearConvergence`]).
fn solve_refreshing<S: StepParts>(
    s: &mut S,
    t: f64,
    h: f64,
) -> Result<Option<Vec<f64>>, SolverError> {
    if s.jacobian_stale() {
        s.refresh_jacobian()?;
    }
    if let Some(x) = s.solve_step(h)? {
        return Ok(Some(x));
    }
    let stats = s.stats_mut();
    stats.rejected_steps += 1;
    stats.nonlinear_failures += 1;
    s.refresh_jacobian()?;
    if let Some(x) = s.solve_step(h)? {
        return Ok(Some(x));
    }
    s.control_mut().newton_failed(t, h, || {
        format!(
            "{}: Newton did not converge in {NEWTON_MAX} iterations with a fresh \
             Jacobian (step {h:e} s)",
            S::WHAT
        )
    })?;
    Ok(None)
}

/// Whether the Newton matrix of step `built` serves the step `h`.
fn matrix_serves(built: f64, h: f64) -> bool {
    (built - h).abs() <= STEP_SLACK * h
}

/// The generalized-alpha method with high-frequency spectral radius `rho_inf` and a
/// fixed or adaptive step; a fixed step is shortened only to land exactly on a stop
/// time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeneralizedAlpha {
    /// How the step is chosen.
    pub step: StepSize,
    /// Spectral radius at infinite frequency, in [0, 1].
    pub rho_inf: f64,
    /// Largest number of steps before [`SolverError::TooManySteps`].
    pub max_steps: usize,
    /// On an index-3 DAE, project the velocities onto the velocity constraints at
    /// the end of every step ([`GeneralizedAlpha::with_velocity_projection`]).
    pub project_velocities: bool,
}

impl GeneralizedAlpha {
    /// The method with a fixed step `dt` and `rho_inf`, a budget of ten million steps.
    pub fn new(dt: f64, rho_inf: f64) -> Self {
        Self {
            step: StepSize::Fixed(dt),
            rho_inf,
            max_steps: 10_000_000,
            project_velocities: false,
        }
    }

    /// This method projecting, on an index-3 DAE, the velocities at the end of every
    /// step onto the velocity constraints `Phi_q v + Phi_t = 0`, which the method
    /// alone meets only to O(h^2) (module [`index3`]). An explicit ODE has no
    /// constraints to project onto: `init` refuses the option there.
    pub fn with_velocity_projection(mut self, project: bool) -> Self {
        self.project_velocities = project;
        self
    }

    /// The method with its step chosen from the local error estimate of the
    /// coordinates at tolerances `rtol` and `atol` (checked at `init`), the first
    /// step from the initial rates.
    pub fn adaptive(rtol: f64, atol: f64, rho_inf: f64) -> Self {
        Self {
            step: StepSize::Adaptive {
                tolerances: Tolerances { rtol, atol },
                first: None,
            },
            ..Self::new(f64::NAN, rho_inf)
        }
    }

    /// This method with its first adaptive step `h` (s); a fixed step stays as it is.
    pub fn with_first_step(mut self, h: f64) -> Self {
        if let StepSize::Adaptive { first, .. } = &mut self.step {
            *first = Some(h);
        }
        self
    }

    fn check_options(&self) -> Result<(), SolverError> {
        match self.step {
            StepSize::Fixed(dt)
            | StepSize::Adaptive {
                first: Some(dt), ..
            } if !(dt.is_finite() && dt > 0.0) => {
                return Err(SolverError::invalid("dt", dt, "a finite step > 0 s"));
            }
            StepSize::Adaptive { tolerances, .. } => {
                Tolerances::new(tolerances.rtol, tolerances.atol)?;
            }
            StepSize::Fixed(_) => {}
        }
        if !(0.0..=1.0).contains(&self.rho_inf) {
            return Err(SolverError::invalid(
                "rho_inf",
                self.rho_inf,
                "0 <= rho_inf <= 1",
            ));
        }
        Ok(())
    }
}

/// A running [`GeneralizedAlpha`] integration, in the form the problem asked for.
pub enum GeneralizedAlphaStepper<P> {
    /// On an explicit ODE.
    FirstOrder(Box<FirstOrderStepper<P>>),
    /// On an index-3 DAE in second-order form.
    Index3(Box<Index3Stepper<P>>),
}

impl Method for GeneralizedAlpha {
    type Stepper<P: Problem> = GeneralizedAlphaStepper<P>;

    fn name(&self) -> &'static str {
        "generalized-alpha"
    }

    fn check_form(&self, form: Form) -> Result<(), SolverError> {
        match form {
            Form::Explicit | Form::Mass { index: 3 } => Ok(()),
            other => Err(SolverError::UnsupportedForm {
                method: "generalized-alpha",
                form: other.describe(),
                hint: "generalized-alpha integrates y' = f(t, y) (the joint-coordinate or \
                       index-1 formulation) and the index-3 DAE of natural coordinates; \
                       use one of those, or ida for the GGL form"
                    .into(),
            }),
        }
    }

    fn init<P: Problem>(
        &self,
        problem: P,
        t0: f64,
        y0: &[f64],
    ) -> Result<GeneralizedAlphaStepper<P>, SolverError> {
        self.check_form(problem.form())?;
        self.check_options()?;
        Ok(match problem.form() {
            Form::Mass { index: 3 } => GeneralizedAlphaStepper::Index3(Box::new(
                Index3Stepper::new(problem, self, t0, y0)?,
            )),
            _ if self.project_velocities => {
                return Err(SolverError::invalid(
                    "project_velocities",
                    true,
                    "false on an explicit ODE (joint coordinates, index-1): it has no \
                     constraints to project onto; the projection is for the index-3 DAE",
                ))
            }
            _ => GeneralizedAlphaStepper::FirstOrder(Box::new(FirstOrderStepper::new(
                problem, self, t0, y0,
            )?)),
        })
    }
}

/// Each [`Stepper`] call goes to the form's own stepper.
macro_rules! delegate {
    ($self:ident, $s:ident => $e:expr) => {
        match $self {
            GeneralizedAlphaStepper::FirstOrder($s) => $e,
            GeneralizedAlphaStepper::Index3($s) => $e,
        }
    };
}

impl<P: Problem> Stepper<P> for GeneralizedAlphaStepper<P> {
    fn t(&self) -> f64 {
        delegate!(self, s => s.t())
    }
    fn y(&self) -> &[f64] {
        delegate!(self, s => s.y())
    }
    fn yp(&self) -> &[f64] {
        delegate!(self, s => s.yp())
    }
    fn advance_to(&mut self, t_stop: f64) -> Result<(), SolverError> {
        delegate!(self, s => s.advance_to(t_stop))
    }
    fn step(&mut self, t_limit: f64) -> Result<f64, SolverError> {
        delegate!(self, s => s.step(t_limit))
    }
    fn interpolates_outputs(&self) -> bool {
        delegate!(self, s => s.interpolates_outputs())
    }
    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), SolverError> {
        delegate!(self, s => s.interpolate(t, y))
    }
    fn restart(&mut self) -> Result<(), SolverError> {
        delegate!(self, s => s.restart())
    }
    fn set_state(&mut self, y: &[f64]) -> Result<(), SolverError> {
        delegate!(self, s => s.set_state(y))
    }
    fn reset(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        delegate!(self, s => s.reset(t, y))
    }
    fn inputs_changed(&mut self) -> Result<(), SolverError> {
        delegate!(self, s => s.inputs_changed())
    }
    fn rewind(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        delegate!(self, s => s.rewind(t, y))
    }
    fn stats(&self) -> Stats {
        delegate!(self, s => s.stats())
    }
    fn problem(&self) -> &P {
        delegate!(self, s => s.problem())
    }
    fn problem_mut(&mut self) -> &mut P {
        delegate!(self, s => s.problem_mut())
    }
}
