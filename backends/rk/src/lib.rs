//! Explicit Runge-Kutta methods for wingdyn's [solver interface](wingdyn_solver):
//!
//! * [`Rk4`]: the classic fourth-order method with a fixed step, cut to land exactly
//!   on every stop time;
//! * [`Dopri5`]: Dormand-Prince 5(4) with an adaptive step (error norm weighted by
//!   `rtol`/`atol`, PI step control, first-same-as-last), exact stops and a
//!   fourth-order continuous extension for dense output (Hairer, Norsett & Wanner,
//!   Solving Ordinary Differential Equations I, sections II.4-II.6);
//! * [`GeneralizedAlpha`]: the implicit generalized-alpha method with a fixed step
//!   (for stiff structures on the aero step) or one chosen from the local error of
//!   the coordinates, and controlled high-frequency damping, on explicit ODEs and on
//!   the index-3 DAE of natural coordinates;
//! * [`Ali3p`]: the index-3 augmented Lagrangian with projections (trapezoidal rule,
//!   fixed step) on the index-3 DAE, holding the position, velocity and acceleration
//!   constraints at every step.
//!
//! The Runge-Kutta methods accept only explicit ODEs
//! ([`wingdyn_solver::Form::Explicit`]); a DAE is refused with an error that names
//! the implicit backends.
//!
//! # Example
//! ```
//! use wingdyn_rk::Dopri5;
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
//! let sol = solve(&Dopri5::new(1e-10, 1e-12), Decay, 0.0, &[1.0], &[1.0], false).unwrap();
//! assert!((sol.y[0][0] - (-1.0f64).exp()).abs() < 1e-9);
//! ```
#![warn(missing_docs)]

mod ali3p;
mod dopri5;
mod galpha;
mod rk4;

pub use ali3p::{Ali3p, Ali3pStepper, DEFAULT_PENALTY, PENALTY_RANGE};
pub use dopri5::{Dopri5, Dopri5Stepper};
pub use galpha::{GeneralizedAlpha, GeneralizedAlphaStepper, INDEX3_RHO_MAX};
pub use rk4::{Rk4, Rk4Stepper};

use wingdyn_solver::{check_in_step, Form, SolverError};

/// Explicit methods integrate explicit ODEs only.
fn check_explicit(method: &'static str, form: Form) -> Result<(), SolverError> {
    match form {
        Form::Explicit => Ok(()),
        other => Err(SolverError::UnsupportedForm {
            method,
            form: other.describe(),
            hint: "explicit Runge-Kutta needs y' = f(t, y); use the joint-coordinate or \
                   index-1 formulation, or an implicit backend (ida, diffsol-bdf, diffsol-sdirk)"
                .into(),
        }),
    }
}

/// Relative slack under which a remaining interval counts as reached, so that round-off
/// in `t + h` never leaves a sliver of a step before a stop time.
const STOP_SLACK: f64 = 1e-12;

/// The next step of a fixed-step method of step `dt` from `t` towards `t_limit`:
/// `(h, last)`, `last` when it lands on the limit (a step is cut to land there, and
/// stretched by a sliver the full step would leave before it: round-off in the sum
/// of many steps), `None` when `t` is within round-off of the limit already.
fn next_fixed_step(t: f64, t_limit: f64, dt: f64) -> Option<(f64, bool)> {
    let remaining = t_limit - t;
    let slack = STOP_SLACK * t.abs().max(1.0);
    if remaining <= slack {
        return None;
    }
    let last = dt >= remaining * (1.0 - STOP_SLACK) || remaining - dt <= slack;
    Some((if last { remaining } else { dt }, last))
}

#[allow(clippy::too_many_arguments)]
/// Cubic Hermite interpolation between `(t0, y0, f0)` and `(t1, y1, f1)`.
fn hermite(
    t0: f64,
    t1: f64,
    y0: &[f64],
    f0: &[f64],
    y1: &[f64],
    f1: &[f64],
    t: f64,
    y: &mut [f64],
) {
    let h = t1 - t0;
    let s = (t - t0) / h;
    let h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s);
    let h10 = s * (1.0 - s) * (1.0 - s);
    let h01 = s * s * (3.0 - 2.0 * s);
    let h11 = s * s * (s - 1.0);
    for i in 0..y.len() {
        y[i] = h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i];
    }
}

/// One end of a step of a second-order index-3 state: `(t, y, y')` with
/// `y = [q, v, lambda]`.
type StepEnd<'a> = (f64, &'a [f64], &'a [f64]);

/// The interpolant of a second-order index-3 state between two step ends at `t`:
/// cubic Hermite in the `2 n` coordinates and velocities (with their rates), linear
/// in the multipliers; `t` must lie in the step.
fn interpolate_index3(
    (t0, y0, yp0): StepEnd<'_>,
    (t1, y1, yp1): StepEnd<'_>,
    n: usize,
    t: f64,
    y: &mut [f64],
) -> Result<(), SolverError> {
    check_in_step(t0, t1, t)?;
    let n2 = 2 * n;
    hermite(
        t0,
        t1,
        &y0[..n2],
        &yp0[..n2],
        &y1[..n2],
        &yp1[..n2],
        t,
        &mut y[..n2],
    );
    let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
    for ((out, a), b) in y[n2..].iter_mut().zip(&y0[n2..]).zip(&y1[n2..]) {
        *out = a + s * (b - a);
    }
    Ok(())
}
