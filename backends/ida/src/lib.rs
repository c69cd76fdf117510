//! SUNDIALS IDA behind wingdyn's [solver interface](wingdyn_solver).
//!
//! IDA (Hindmarsh et al., "SUNDIALS: Suite of nonlinear and differential/algebraic
//! equation solvers", ACM TOMS 31, 2005) integrates fully implicit DAEs
//! `F(t, y, y') = 0` with variable-order (1 to 5), variable-step BDF formulas and a
//! Newton iteration on the iteration matrix `dF/dy + c dF/dy'`. The vendored
//! SUNDIALS 7.1.1 of `sundials-sys` is built from source and linked statically.
//!
//! IDA fills the iteration matrix densely through the Jacobian callback; its linear
//! solver is faer's LU ([`wingdyn_solver::NewtonLu`] as a SUNDIALS direct solver):
//! sparse on the matrix's own nonzeros for orders from 24 with under 30 % nonzeros
//! (the natural-coordinate DAEs), the symbolic analysis kept from one Jacobian to
//! the next, and dense otherwise.
//!
//! [`Ida`] accepts every [`Form`]: explicit ODEs are integrated as `F = y' - f`,
//! mass-matrix forms as `F = M y' - f`, implicit forms through
//! [`wingdyn_solver::Problem::residual`]. The Jacobian passed to IDA comes from
//! [`wingdyn_solver::Problem::residual_jacobian`] (analytic where the problem
//! overrides it, finite differences otherwise).
//!
//! # Consistent initial values
//!
//! * Index 0 and 1: `IDACalcIC` with `IDA_YA_YDP_INIT` computes the algebraic
//!   components of `y` and the differential components of `y'` from the given
//!   differential components of `y` (the mask is [`Problem::differential`]).
//! * Index 2 and 3: `IDACalcIC` is ill-posed there (the constraint rows depend on
//!   neither the multipliers nor `y'`), so it is not called. The problem must give a
//!   consistent `y0` (positions on the constraint, velocities tangent to it); `y'` of
//!   the differential components is obtained by Newton's method on the rows of
//!   `F(t0, y0, y') = 0` that involve `y'` (for a mass form these are the nonzero rows
//!   of `M`, so `y'_d = M_dd^-1 f_d(y0)`), and `y'` of the algebraic components is set
//!   to zero. The multipliers given in `y0` are only a starting guess: the first BDF
//!   step solves for them. With `suppress_algebraic_error` (default for index >= 2)
//!   the algebraic components are left out of the local error test, as the IDA guide
//!   recommends for higher-index problems.
//!
//! # Index-2/3 error weights
//!
//! For index >= 2 the error weights are set by a callback (`IDAWFtolerances`):
//! `w_i = h^p_i / (rtol |y_i| + atol)` with `h = min(|h|, 1)`, `p = k - 1` for the
//! algebraic components of an index-`k` form and, for index 3, `p = 1` for the
//! differential components whose equations involve an algebraic component (the
//! velocities of a mechanical system, found from the sparsity of `dF/dy` at the
//! start). This is the scaling of RADAU5 (Hairer & Wanner, Solving ODEs II, VII.8);
//! without it IDA's Newton test on the multipliers, whose round-off grows like
//! `h^-2`, fails as soon as the step is small (the index-3 pendulum stops at
//! t = 7e-8). With `suppress_algebraic_error` the velocities of an index-3 form
//! (`p = 1`) also leave the local error test, as the multipliers do (the usual
//! treatment of index-3 systems in BDF codes; Brenan, Campbell & Petzold, Numerical
//! Solution of Initial-Value Problems in DAEs, 1996): after a step
//! change their error estimate is of order (position correction) / h, and IDA keeps
//! the weights of a rejected step through its retries, so that with the velocities
//! in the test the retries of a rejected step on the conical pendulum run down to
//! the minimum step (t = 0.04-0.44 s, whatever rtol) with the BDF order stuck at 1.
//! The
//! price: the velocities of an index-3 problem are not controlled, only the
//! positions; prefer the GGL (index-2) or an index-1 form where accuracy of the
//! velocities matters.
//!
//! IDA evaluates the error weights of its first step (after `init` and after every
//! re-initialisation) before it has chosen that step, and keeps them through all
//! retries of the first step. The wrapper therefore chooses the first step itself
//! (IDA's rule: `0.001 |t_out - t0|`, reduced so that the weighted norm of `h y'` over
//! the differential components, with the weights `h^p / (rtol |y| + atol)` of that
//! step, is 0.5; or [`Ida::h0`]; clipped to [`Ida::h_max`]), passes it to
//! `IDASetInitStep`, and scales the first weights with it. With unscaled weights a
//! start with nonzero accelerations (the index-3 velocities' `y'`) gives steps of
//! 1e-12 s and less, where the iteration matrix, conditioned like h^-3, has exact
//! zero pivots, the LU fails at every retry and IDA stops at t = 0. With weights
//! scaled by IDA's current step, zero at that point, the multipliers and index-3
//! velocities are weighted as for h = 1; their round-off, of order `eps / h`, then
//! fails every Newton test and IDA stops at t = 0 with the step at its minimum on
//! every chain of two or more bodies (issue #4).
//!
//! The same procedure runs again after [`Stepper::restart`] and
//! [`Stepper::set_state`], followed by `IDAReInit`.
//!
//! # Statistics
//!
//! `steps`, `rejected_steps` (error-test plus convergence failures), `rhs_evals`
//! (residual evaluations by IDA, plus those of the index-2/3 initialisation),
//! `jacobian_evals`, `nonlinear_iterations`, `nonlinear_failures` come from IDA's
//! counters, summed across re-initialisations. With the direct solver every
//! Newton iteration is one back substitution, so `linear_solves` equals
//! `nonlinear_iterations` (the number of LU factorisations is
//! [`IdaStepper::linear_setups`]).
//!
//! # Limits
//!
//! `max_steps` is IDA's `mxstep`: the largest number of internal steps in one call of
//! [`Stepper::advance_to`] (one `IDASolve`), not over the whole run.
//!
//! # Example
//! ```
//! use wingdyn_ida::Ida;
//! use wingdyn_solver::{solve, Form, Problem, ProblemError};
//! struct Decay;
//! impl Problem for Decay {
//!     fn dim(&self) -> usize { 1 }
//!     fn form(&self) -> Form { Form::Explicit }
//!     fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
//!         f[0] = -y[0];
//!         Ok(())
//!     }
//! }
//! let sol = solve(&Ida::new(1e-10, 1e-12), Decay, 0.0, &[1.0], &[1.0], false).unwrap();
//! assert!((sol.y[0][0] - (-1.0f64).exp()).abs() < 1e-8);
//! ```
#![warn(missing_docs)]

mod callbacks;
mod ffi;
mod linear_solver;
mod stepper;

pub use callbacks::CallbackTiming;
pub use stepper::IdaStepper;

#[cfg(doc)]
use wingdyn_solver::Stepper;
use wingdyn_solver::{Form, Method, Problem, SolverError};

/// SUNDIALS IDA: variable-order BDF for implicit DAEs of index 0 to 3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ida {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance (the same for every component).
    pub atol: f64,
    /// Largest BDF order, 1 to 5 (default 5).
    pub max_order: u8,
    /// Largest number of internal steps per call of `advance_to` or `step`
    /// (IDA's `mxstep`; default 1e6).
    pub max_steps: usize,
    /// Largest step; `None` for no limit.
    pub h_max: Option<f64>,
    /// First step; `None` lets IDA choose.
    pub h0: Option<f64>,
    /// Leave the algebraic components (and for index 3 the velocities, the
    /// components whose error weights are scaled by h) out of the error test;
    /// `None` chooses `true` for index >= 2 forms and `false` otherwise.
    pub suppress_algebraic_error: Option<bool>,
}

impl Ida {
    /// IDA with the given tolerances and default settings.
    pub fn new(rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol,
            max_order: 5,
            max_steps: 1_000_000,
            h_max: None,
            h0: None,
            suppress_algebraic_error: None,
        }
    }
}

impl Default for Ida {
    /// `rtol = 1e-6`, `atol = 1e-8`.
    fn default() -> Self {
        Self::new(1e-6, 1e-8)
    }
}

impl Method for Ida {
    type Stepper<P: Problem> = IdaStepper<P>;

    fn name(&self) -> &'static str {
        "ida"
    }

    fn check_form(&self, form: Form) -> Result<(), SolverError> {
        if form.index() <= 3 {
            Ok(())
        } else {
            Err(SolverError::UnsupportedForm {
                method: "ida",
                form: form.describe(),
                hint: "IDA integrates DAEs up to index 3; reduce the index \
                       (differentiate constraints, GGL stabilisation)"
                    .into(),
            })
        }
    }

    fn init<P: Problem>(
        &self,
        problem: P,
        t0: f64,
        y0: &[f64],
    ) -> Result<IdaStepper<P>, SolverError> {
        self.check_form(problem.form())?;
        IdaStepper::new(*self, problem, t0, y0)
    }
}
