//! diffsol's implicit methods behind wingdyn's [solver interface](wingdyn_solver).
//!
//! * [`DiffsolBdf`]: diffsol's variable-order (1 to 5) BDF method in the
//!   fixed-leading-coefficient form of Shampine & Reichelt's ode15s / Byrne &
//!   Hindmarsh, with a Newton iteration on a dense faer LU (partial pivoting);
//! * [`DiffsolSdirk`]: diffsol's singly diagonally implicit Runge-Kutta methods
//!   with an embedded error estimate, the third-order ESDIRK3(4) of Jorgensen,
//!   Kristensen & Thomsen (2018) or TR-BDF2 (Bank et al. 1985; Hosea & Shampine
//!   1996), see [`SdirkTableau`].
//!
//! Both integrate explicit ODEs ([`Form::Explicit`]) and linearly implicit systems
//! `M y' = f(t, y)` with a constant mass matrix ([`Form::Mass`]) of index 0 or 1,
//! where zero rows of `M` are algebraic equations. They refuse index-2/3 mass forms
//! and implicit residual forms with [`SolverError::UnsupportedForm`] naming `ida`.
//!
//! # Consistent initial values
//!
//! diffsol solves the algebraic equations for the algebraic components (those with a
//! zero diagonal entry of `M`) by Newton's method at `t0`, keeping the differential
//! components of `y0`, and takes `y'` of the differential components from the
//! right-hand side. The same happens after [`Stepper::restart`] and
//! [`Stepper::set_state`], where the solver is rebuilt from the current `(t, y)`.
//! For an index-1 mass form the mass matrix must have its algebraic rows *and*
//! columns zero and a diagonal differential block (diffsol partitions the unknowns by
//! the zero diagonal of `M`); this is checked at `init`.
//!
//! # Problem errors
//!
//! diffsol's closures cannot return errors: the first [`wingdyn_solver::ProblemError`]
//! (or panic) raised by the problem inside a closure is stored, the closure's output
//! is filled with NaN so that diffsol fails, and the stepper returns
//! [`SolverError::Problem`] with the time reached.
//!
//! # Statistics
//!
//! `steps`, `rejected_steps` (error-test plus Newton failures), `nonlinear_iterations`
//! and `nonlinear_failures` are diffsol's counters; `rhs_evals` and `jacobian_evals`
//! count the calls of [`Problem::rhs`] and [`Problem::rhs_jacobian`] made through the
//! wrapper; every Newton iteration is one LU back substitution, so `linear_solves`
//! equals `nonlinear_iterations`. Counters are summed across restarts.
//!
//! # Example
//! ```
//! use wingdyn_diffsol::DiffsolBdf;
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
//! let sol = solve(&DiffsolBdf::new(1e-10, 1e-12), Decay, 0.0, &[1.0], &[1.0], false).unwrap();
//! assert!((sol.y[0][0] - (-1.0f64).exp()).abs() < 1e-8);
//! ```
#![warn(missing_docs)]

mod lu;
mod shared;
mod stepper;

pub use stepper::DiffsolStepper;

#[cfg(doc)]
use wingdyn_solver::Stepper;
use wingdyn_solver::{Form, Method, Problem, SolverError};

/// diffsol's variable-order BDF method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiffsolBdf {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance (every component).
    pub atol: f64,
    /// Largest number of accepted steps over the whole run (default 1e7).
    pub max_steps: usize,
}

impl DiffsolBdf {
    /// BDF with the given tolerances.
    pub fn new(rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol,
            max_steps: 10_000_000,
        }
    }
}

/// The Butcher tableau of [`DiffsolSdirk`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SdirkTableau {
    /// ESDIRK3(4): four stages, third order, with an embedded error estimate
    /// (Jorgensen, Kristensen & Thomsen 2018; diffsol's `esdirk34`).
    #[default]
    Esdirk34,
    /// TR-BDF2: trapezoidal rule then BDF2, second order, L-stable (diffsol's
    /// `tr_bdf2`).
    TrBdf2,
}

/// diffsol's SDIRK methods.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiffsolSdirk {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance (every component).
    pub atol: f64,
    /// Largest number of accepted steps over the whole run (default 1e7).
    pub max_steps: usize,
    /// The tableau (default ESDIRK3(4)).
    pub tableau: SdirkTableau,
}

impl DiffsolSdirk {
    /// ESDIRK3(4) with the given tolerances.
    pub fn new(rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol,
            max_steps: 10_000_000,
            tableau: SdirkTableau::Esdirk34,
        }
    }

    /// TR-BDF2 with the given tolerances.
    pub fn tr_bdf2(rtol: f64, atol: f64) -> Self {
        Self {
            tableau: SdirkTableau::TrBdf2,
            ..Self::new(rtol, atol)
        }
    }
}

/// Which diffsol solver a stepper runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Kind {
    Bdf,
    Sdirk(SdirkTableau),
}

/// Options shared by both methods.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Options {
    pub(crate) name: &'static str,
    pub(crate) kind: Kind,
    pub(crate) rtol: f64,
    pub(crate) atol: f64,
    pub(crate) max_steps: usize,
}

fn check_form(method: &'static str, form: Form) -> Result<(), SolverError> {
    match form {
        Form::Explicit | Form::Mass { index: 0 | 1 } => Ok(()),
        Form::Mass { .. } => Err(SolverError::UnsupportedForm {
            method,
            form: form.describe(),
            hint: "diffsol integrates mass-matrix DAEs of index 1 only; use ida, or the \
                   index-1 / joint-coordinate formulation"
                .into(),
        }),
        Form::Implicit { .. } => Err(SolverError::UnsupportedForm {
            method,
            form: form.describe(),
            hint: "diffsol needs M y' = f(t, y); use ida for implicit residuals \
                   F(t, y, y') = 0"
                .into(),
        }),
    }
}

impl Method for DiffsolBdf {
    type Stepper<P: Problem> = DiffsolStepper<P>;

    fn name(&self) -> &'static str {
        "diffsol-bdf"
    }

    fn check_form(&self, form: Form) -> Result<(), SolverError> {
        check_form(self.name(), form)
    }

    fn init<P: Problem>(
        &self,
        problem: P,
        t0: f64,
        y0: &[f64],
    ) -> Result<DiffsolStepper<P>, SolverError> {
        self.check_form(problem.form())?;
        let opts = Options {
            name: self.name(),
            kind: Kind::Bdf,
            rtol: self.rtol,
            atol: self.atol,
            max_steps: self.max_steps,
        };
        DiffsolStepper::new(opts, problem, t0, y0)
    }
}

impl Method for DiffsolSdirk {
    type Stepper<P: Problem> = DiffsolStepper<P>;

    fn name(&self) -> &'static str {
        match self.tableau {
            SdirkTableau::Esdirk34 => "diffsol-esdirk34",
            SdirkTableau::TrBdf2 => "diffsol-tr-bdf2",
        }
    }

    fn check_form(&self, form: Form) -> Result<(), SolverError> {
        check_form(self.name(), form)
    }

    fn init<P: Problem>(
        &self,
        problem: P,
        t0: f64,
        y0: &[f64],
    ) -> Result<DiffsolStepper<P>, SolverError> {
        self.check_form(problem.form())?;
        let opts = Options {
            name: self.name(),
            kind: Kind::Sdirk(self.tableau),
            rtol: self.rtol,
            atol: self.atol,
            max_steps: self.max_steps,
        };
        DiffsolStepper::new(opts, problem, t0, y0)
    }
}
