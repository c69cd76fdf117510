//! The step size of generalized-alpha: fixed, or chosen from a local error estimate.
//!
//! Both forms of the method advance the coordinates `q` of a second-order system with
//!
//! ```text
//! q_n+1 = q_n + h v_n + h^2 ((1/2 - beta) a_n + beta a_n+1)
//! ```
//!
//! where the method's acceleration `a_n` approximates the true acceleration at a time
//! shifted by `delta h` (`delta` depends on `rho_inf`). Expanding both sides in `h`,
//! the local error in `q` is `C h^3 q'''` with a constant `C` of the coefficients,
//! and `q''' ~ (a_n+1 - a_n) / h`: the estimate `C h^2 (a_n+1 - a_n)` (the
//! second-order estimate of Geradin & Cardona, Flexible Multibody Dynamics, 2001,
//! ch. 10, here for the method's own shifted accelerations). It needs no extra
//! evaluation, and it is measured against the true local error in
//! tests/galpha_adaptive.rs.
//!
//! A step whose estimate, in the weighted RMS norm of `rtol` and `atol` on `q`, is
//! above 1 is taken again with a smaller step. An accepted step changes the next one
//! when the estimate asks for 0.95 x or less or allows 1.5 x or more (at most 2 x): a
//! step size kept over steps keeps the factorized Newton matrix, which depends on `h`.
use wingdyn_solver::{weighted_rms_norm, SolverError, Tolerances};

use crate::next_fixed_step;

/// Safety factor on the step the estimate allows.
const SAFETY: f64 = 0.9;
/// Bounds of the factor between consecutive steps.
const SHRINK_MIN: f64 = 0.2;
const GROW_MAX: f64 = 2.0;
/// An accepted step keeps its size for the next when the estimate allows a factor
/// in `[SHRINK_KEEP, GROW_MIN)` (module docs).
const SHRINK_KEEP: f64 = 0.95;
const GROW_MIN: f64 = 1.5;
/// After Newton fails with a fresh Jacobian, the step is cut by this factor.
const NEWTON_CUT: f64 = 0.25;
/// In adaptive mode Newton converges to this fraction of the error test's weights
/// (IDA takes 0.33; the index-3 multipliers feed back into the positions, so
/// tighter).
const NEWTON_FRACTION: f64 = 0.1;
/// The first step, when not given, is this fraction of the time scale of the initial
/// motion (Hairer, Norsett & Wanner, Solving ODEs I, II.4: the first guess of their
/// starting step).
const FIRST_STEP_FRACTION: f64 = 0.01;

/// How the step size is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepSize {
    /// A fixed step (s), cut only to land on a stop time.
    Fixed(f64),
    /// A step chosen from the local error estimate of the coordinates, with the first
    /// step given (s) or, when `None`, chosen from the initial rates.
    Adaptive {
        /// The tolerances of the error test.
        tolerances: Tolerances,
        /// The first step (s).
        first: Option<f64>,
    },
}

/// The verdict on a step that Newton solved.
pub(super) enum Verdict {
    Accept,
    Reject,
}

/// The step size as a run goes: the next step, and what each step's error makes of
/// it.
#[derive(Debug, Clone)]
pub(super) struct StepControl {
    tolerances: Option<Tolerances>,
    /// The error constant `C` of the estimate `C h^2 (a_n+1 - a_n)`.
    constant: f64,
    /// The step the controller wants (a step may be cut shorter to land on a stop).
    h: f64,
    /// The first step the method was given, for a run started again.
    first: Option<f64>,
    /// `(h, a_n+1 - a_n)` of the last accepted step, and of the step being judged.
    last_change: Option<(f64, Vec<f64>)>,
    pending_change: Option<(f64, Vec<f64>)>,
}

impl StepControl {
    /// Control for `size`, with the method's error constant; a first adaptive step
    /// not given is chosen by [`StepControl::guess_first`].
    pub(super) fn new(size: StepSize, constant: f64) -> Self {
        match size {
            StepSize::Fixed(dt) => Self {
                tolerances: None,
                constant,
                h: dt,
                first: Some(dt),
                last_change: None,
                pending_change: None,
            },
            StepSize::Adaptive { tolerances, first } => Self {
                tolerances: Some(tolerances),
                constant,
                h: first.unwrap_or(f64::NAN),
                first,
                last_change: None,
                pending_change: None,
            },
        }
    }

    /// Back to the first step, for a run started again from its beginning (the first
    /// adaptive step is then chosen again by [`StepControl::guess_first`]).
    pub(super) fn forget(&mut self) {
        self.h = self.first.unwrap_or(f64::NAN);
        self.restart();
    }

    /// The method's history starts again (its accelerations from the equations):
    /// the estimate does not average over the restart.
    pub(super) fn restart(&mut self) {
        self.last_change = None;
    }

    /// Whether the step is chosen by the error estimate.
    pub(super) fn is_adaptive(&self) -> bool {
        self.tolerances.is_some()
    }

    /// Choose the first step from the coordinates `q`, their rates `v` and
    /// accelerations `a` at the start, where the method was not given one: a small
    /// fraction of the time scales `|q| / |v|` and `sqrt(|q| / |a|)` in the error
    /// test's weights; 1 microsecond for a system at rest with no forces (the
    /// controller doubles it per step).
    pub(super) fn guess_first(&mut self, q: &[f64], v: &[f64], a: &[f64]) {
        let Some(tol) = self.tolerances else { return };
        if self.h.is_finite() {
            return;
        }
        let norm = |x: &[f64]| weighted_rms_norm(&tol, x, q, q);
        let (d0, d1, d2) = (norm(q).max(1.0), norm(v), norm(a));
        let by_rate = if d1 > 1e-12 { d0 / d1 } else { f64::INFINITY };
        let by_acc = if d2 > 1e-12 {
            (d0 / d2).sqrt()
        } else {
            f64::INFINITY
        };
        let scale = by_rate.min(by_acc);
        self.h = if scale.is_finite() {
            FIRST_STEP_FRACTION * scale
        } else {
            1e-6
        };
    }

    /// The next step from `t` towards `t_limit` (`None` when `t` is there within
    /// round-off): a fixed step cut to land on the limit; an adaptive step the
    /// remainder divided evenly in steps no longer than the controller's. Even steps
    /// keep one Newton matrix over a stretch between stops, and over stops as far
    /// apart as the last (an adaptive run landing on its outputs with a full step and a
    /// cut one refactored the matrix at every output).
    pub(super) fn next(&self, t: f64, t_limit: f64) -> Option<(f64, bool)> {
        let (h, last) = next_fixed_step(t, t_limit, self.h)?;
        if !self.is_adaptive() || last {
            return Some((h, last));
        }
        let remaining = t_limit - t;
        let steps = (remaining / self.h).ceil().max(2.0);
        Some((remaining / steps, false))
    }

    /// Newton's weights `(rtol, atol)`: the fixed-step defaults, or in adaptive mode
    /// a fraction of the error test's.
    pub(super) fn newton_weights(&self, fixed: (f64, f64)) -> (f64, f64) {
        match self.tolerances {
            None => fixed,
            Some(t) => (NEWTON_FRACTION * t.rtol, NEWTON_FRACTION * t.atol),
        }
    }

    /// The weighted RMS norm of the error estimate of a step `h` that took `q0` with
    /// accelerations `a0` to `q1` with `a1` (0 for a fixed step).
    ///
    /// The change `a1 - a0` is averaged with the last step's (scaled to this step:
    /// the change goes as `h q'''`). An error in `a` left by a start or a change of
    /// step decays by about `-rho_inf` per step (the method's spurious root), and
    /// alone it makes the estimate alternate by step; the average cancels that
    /// alternation to a factor `(1 - rho_inf) / 2` and keeps the smooth `h q'''` (on
    /// the Cartesian pendulum at rtol 1e-4, 27 of 100 steps were rejected without it).
    pub(super) fn error(&mut self, h: f64, q0: &[f64], q1: &[f64], a0: &[f64], a1: &[f64]) -> f64 {
        let Some(tol) = self.tolerances else {
            return 0.0;
        };
        let change: Vec<f64> = a1.iter().zip(a0).map(|(x, y)| x - y).collect();
        let scale = self.constant * h * h;
        let e: Vec<f64> = match &self.last_change {
            Some((h_last, last)) => {
                let r = h / h_last;
                change
                    .iter()
                    .zip(last)
                    .map(|(c, l)| scale * 0.5 * (c + r * l))
                    .collect()
            }
            None => change.iter().map(|c| scale * c).collect(),
        };
        self.pending_change = Some((h, change));
        weighted_rms_norm(&tol, &e, q0, q1)
    }

    /// The verdict on a step `h` from `t` with error norm `err`, and the step the
    /// controller wants next.
    pub(super) fn judge(&mut self, t: f64, h: f64, err: f64) -> Result<Verdict, SolverError> {
        if !self.is_adaptive() {
            return Ok(Verdict::Accept);
        }
        let factor = if err > 0.0 {
            (SAFETY * err.powf(-1.0 / 3.0)).clamp(SHRINK_MIN, GROW_MAX)
        } else {
            GROW_MAX
        };
        if !err.is_finite() || err > 1.0 {
            self.shrink(t, h * factor.min(SAFETY))?;
            return Ok(Verdict::Reject);
        }
        if factor < SHRINK_KEEP {
            // The error is near its bound at this step: smaller next time.
            self.shrink(t, h * factor)?;
        } else if h * factor >= GROW_MIN * self.h {
            // Clearly larger allowed (a step cut short, to land on a stop, allows
            // little more than itself and leaves the controller's step as it is).
            self.h = h * factor;
        }
        self.last_change = self.pending_change.take();
        Ok(Verdict::Accept)
    }

    /// Newton did not converge on a step `h` from `t` with a fresh Jacobian: an
    /// adaptive run cuts the step; `Err` for a fixed step (`detail` says why) or a step
    /// below round-off.
    pub(super) fn newton_failed(
        &mut self,
        t: f64,
        h: f64,
        detail: impl FnOnce() -> String,
    ) -> Result<(), SolverError> {
        if !self.is_adaptive() {
            return Err(SolverError::NonlinearConvergence {
                t,
                detail: detail(),
            });
        }
        self.shrink(t, NEWTON_CUT * h)
    }

    fn shrink(&mut self, t: f64, h: f64) -> Result<(), SolverError> {
        if h.is_nan() || h <= 16.0 * f64::EPSILON * t.abs().max(1.0) {
            return Err(SolverError::StepSizeUnderflow { t, h });
        }
        self.h = h;
        Ok(())
    }
}
