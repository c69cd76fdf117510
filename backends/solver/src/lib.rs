//! The integrator interface of wingdyn.
//!
//! Every backend (explicit Runge-Kutta, SUNDIALS IDA, diffsol) implements the same
//! small set of traits, in the spirit of SciML's `solve = solve!(init(prob, alg))`:
//!
//! * a [`Problem`] states only the mathematics, in one of three [`Form`]s:
//!   an explicit ODE `y' = f(t, y)`, a linearly implicit system `M y' = f(t, y)` with a
//!   constant, possibly singular mass matrix, or a fully implicit residual
//!   `F(t, y, y') = 0` with a differential/algebraic mask;
//! * a [`Method`] is a small options struct (tolerances, step limits) whose
//!   [`Method::init`] gives a [`Stepper`];
//! * a [`Stepper`] advances to a target time and stops exactly there, keeps its state
//!   between calls, can be told that its inputs changed, and reports [`Stats`];
//! * [`solve`] is `init` plus a loop over output times, returning a [`Solution`].
//!
//! Backends know nothing of wings; errors are typed ([`SolverError`]) and carry the
//! time reached.
//!
//! # Example
//! ```
//! use wingdyn_solver::{Form, Problem, ProblemError};
//! /// y' = -y
//! struct Decay;
//! impl Problem for Decay {
//!     fn dim(&self) -> usize { 1 }
//!     fn form(&self) -> Form { Form::Explicit }
//!     fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
//!         f[0] = -y[0];
//!         Ok(())
//!     }
//! }
//! let mut p = Decay;
//! let mut f = [0.0];
//! p.rhs(0.0, &[2.0], &mut f).unwrap();
//! assert_eq!(f[0], -2.0);
//! ```
#![warn(missing_docs)]

mod checks;
#[cfg(feature = "conformance")]
pub mod conformance;
mod error;
mod fd;
mod newton_lu;
mod problem;
mod solve;
mod sparse_ldlt;
mod sparse_lu;
mod stats;
mod stepper;
mod tolerance;

pub use checks::{
    check_finite, check_in_step, check_initial, check_state_len, check_stop, check_time,
    panic_message, replace_state, IN_STEP_SLACK,
};
pub use error::{ProblemError, SolverError};
pub use fd::{fd_jacobian, fd_residual_jacobian};
pub use newton_lu::NewtonLu;
pub use problem::{Form, Problem};
pub use solve::{solve, Solution};
pub use sparse_ldlt::SparseLdlt;
pub use sparse_lu::SparseLu;
pub use stats::Stats;
pub use stepper::{Method, Stepper};
pub use tolerance::{weighted_rms_norm, Tolerances};

/// Dense matrix type used for Jacobians and mass matrices (column-major, from faer).
pub type DenseMatrix = faer::Mat<f64>;
