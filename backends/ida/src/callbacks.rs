//! The C callbacks IDA calls (residual, Jacobian, error weights) and the data they
//! share with the stepper. Every callback catches panics and stores the first problem
//! error for the stepper to return; none unwinds into C.
use std::ffi::{c_int, c_long, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

use sundials_sys as sun;
use wingdyn_solver::{panic_message, DenseMatrix, Problem, ProblemError};

use crate::ffi;
#[cfg(doc)]
use crate::IdaStepper;

/// Time spent in the residual and Jacobian callbacks, for measuring the wrapper's
/// overhead (see [`IdaStepper::enable_timing`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CallbackTiming {
    /// Residual callbacks made by IDA.
    pub residual_calls: usize,
    /// Wall time inside the residual callbacks (problem function plus wrapper).
    pub residual_total: Duration,
    /// Wall time inside [`Problem::residual`] itself.
    pub residual_problem: Duration,
    /// Jacobian callbacks made by IDA.
    pub jacobian_calls: usize,
    /// Wall time inside the Jacobian callbacks (problem function plus copy into
    /// IDA's matrix).
    pub jacobian_total: Duration,
    /// Wall time inside [`Problem::residual_jacobian`] itself.
    pub jacobian_problem: Duration,
}

/// What the callbacks share with the stepper: the problem, a Jacobian buffer, and the
/// first failure seen inside a callback.
pub(crate) struct UserData<P> {
    pub(crate) problem: P,
    pub(crate) n: usize,
    pub(crate) jac: DenseMatrix,
    /// First error (or panic) raised by the problem inside a callback.
    pub(crate) error: Option<ProblemError>,
    /// First non-finite residual component seen (a recoverable failure for IDA).
    pub(crate) nonfinite: Option<usize>,
    pub(crate) timing: Option<CallbackTiming>,
    /// The IDA memory, for the step size inside the error-weight callback.
    pub(crate) mem: *mut c_void,
    pub(crate) rtol: f64,
    pub(crate) atol: f64,
    /// Power of the step size that scales each component's error weight (0 for
    /// index-1 components; see `index_powers`).
    pub(crate) h_power: Vec<u8>,
    /// The step the first IDA step after `init` or a re-initialisation will try
    /// (index-2/3 forms; 0 until the stepper chose it). IDA evaluates the
    /// error weights of that step before it has set its step size and does not
    /// evaluate them again until a step has succeeded, so they must be scaled by
    /// this step, not by the (zero or stale) current step.
    pub(crate) h_first: f64,
}

/// IDA's residual callback: `rr = F(t, yy, yp)`.
///
/// Returns 0 on success, 1 (recoverable: IDA retries with a smaller step) for a
/// non-finite residual, -1 (unrecoverable) for a problem error or a panic, which is
/// stored for the stepper to return.
pub(crate) unsafe extern "C" fn residual_cb<P: Problem>(
    t: f64,
    yy: sun::N_Vector,
    yp: sun::N_Vector,
    rr: sun::N_Vector,
    user_data: *mut c_void,
) -> c_int {
    if user_data.is_null() {
        return -1;
    }
    // SAFETY: user_data is the boxed UserData<P> of the stepper, alive as long as the
    // IDA memory; IDA does not call back concurrently.
    let ud = unsafe { &mut *(user_data as *mut UserData<P>) };
    let n = ud.n;
    let cb_start = ud.timing.as_ref().map(|_| Instant::now());
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: IDA passes serial vectors of length n; rr is distinct from yy, yp.
        let (y, ypv, r) = unsafe { (ffi::slice(yy, n), ffi::slice(yp, n), ffi::slice_mut(rr, n)) };
        let start = ud.timing.as_ref().map(|_| Instant::now());
        let res = ud.problem.residual(t, y, ypv, r);
        let problem_time = start.map(|s| s.elapsed());
        (res, r.iter().position(|v| !v.is_finite()), problem_time)
    }));
    let rc = match outcome {
        Ok((Ok(()), None, pt)) => {
            if let (Some(tm), Some(pt)) = (ud.timing.as_mut(), pt) {
                tm.residual_calls += 1;
                tm.residual_problem += pt;
            }
            0
        }
        Ok((Ok(()), Some(i), _)) => {
            ud.nonfinite.get_or_insert(i);
            1
        }
        Ok((Err(e), _, _)) => {
            ud.error.get_or_insert(e);
            -1
        }
        Err(p) => {
            let msg = panic_message(p.as_ref());
            ud.error
                .get_or_insert(ProblemError::msg(format!("panic in residual: {msg}")));
            -1
        }
    };
    if let (Some(tm), Some(s)) = (ud.timing.as_mut(), cb_start) {
        tm.residual_total += s.elapsed();
    }
    rc
}

/// IDA's Jacobian callback: `J = dF/dy + cj dF/dy'` from
/// [`Problem::residual_jacobian`], copied into IDA's dense (column-major) matrix.
/// Non-finite entries are a recoverable failure (1): IDA retries with a smaller
/// step; a problem error or panic is unrecoverable (-1) and stored.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe extern "C" fn jacobian_cb<P: Problem>(
    t: f64,
    cj: f64,
    yy: sun::N_Vector,
    yp: sun::N_Vector,
    _rr: sun::N_Vector,
    jac: sun::SUNMatrix,
    user_data: *mut c_void,
    _tmp1: sun::N_Vector,
    _tmp2: sun::N_Vector,
    _tmp3: sun::N_Vector,
) -> c_int {
    if user_data.is_null() {
        return -1;
    }
    // SAFETY: as in residual_cb.
    let ud = unsafe { &mut *(user_data as *mut UserData<P>) };
    let n = ud.n;
    let cb_start = ud.timing.as_ref().map(|_| Instant::now());
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: IDA passes serial vectors of length n and an n x n dense matrix.
        let (y, ypv) = unsafe { (ffi::slice(yy, n), ffi::slice(yp, n)) };
        for j in 0..n {
            for i in 0..n {
                ud.jac[(i, j)] = 0.0;
            }
        }
        let p_start = ud.timing.as_ref().map(|_| Instant::now());
        let res = ud.problem.residual_jacobian(t, y, ypv, cj, &mut ud.jac);
        let pt = p_start.map(|s| s.elapsed());
        if res.is_ok() {
            // SAFETY: dense n x n matrix data, column-major, n*n entries.
            let data = unsafe { sun::SUNDenseMatrix_Data(jac) };
            if data.is_null() {
                return (Err(ProblemError::msg("IDA gave a matrix without data")), pt);
            }
            let data = unsafe { std::slice::from_raw_parts_mut(data, n * n) };
            for j in 0..n {
                for i in 0..n {
                    data[j * n + i] = ud.jac[(i, j)];
                }
            }
            if let Some(k) = data.iter().position(|v| !v.is_finite()) {
                return (Ok(Some(k / n)), pt);
            }
        }
        (res.map(|()| None), pt)
    }));
    let rc = match outcome {
        Ok((Ok(None), pt)) => {
            if let (Some(tm), Some(pt)) = (ud.timing.as_mut(), pt) {
                tm.jacobian_calls += 1;
                tm.jacobian_problem += pt;
            }
            0
        }
        Ok((Ok(Some(column)), _)) => {
            // Non-finite entries: recoverable, IDA retries with a smaller step.
            ud.nonfinite.get_or_insert(column);
            1
        }
        Ok((Err(e), _)) => {
            ud.error.get_or_insert(e);
            -1
        }
        Err(p) => {
            let msg = panic_message(p.as_ref());
            ud.error
                .get_or_insert(ProblemError::msg(format!("panic in Jacobian: {msg}")));
            -1
        }
    };
    if let (Some(tm), Some(s)) = (ud.timing.as_mut(), cb_start) {
        tm.jacobian_total += s.elapsed();
    }
    rc
}

/// IDA's error-weight callback for index-2/3 forms: `ewt_i = h^p_i / (rtol |y_i| +
/// atol)` with `h = min(|h_next|, 1)` and the powers of `index_powers`, the scaling of
/// the higher-index components that Hairer & Wanner use in RADAU5 (Solving ODEs II,
/// VII.8): without it the Newton test and the error test on multipliers and
/// velocities, whose round-off grows like h^-2 and h^-1, fail as h shrinks.
pub(crate) unsafe extern "C" fn error_weights_cb<P: Problem>(
    y: sun::N_Vector,
    ewt: sun::N_Vector,
    user_data: *mut c_void,
) -> c_int {
    if user_data.is_null() {
        return -1;
    }
    // SAFETY: as in residual_cb.
    let ud = unsafe { &mut *(user_data as *mut UserData<P>) };
    let n = ud.n;
    let mut h = 0.0;
    if !ud.mem.is_null() {
        let mut steps: c_long = 0;
        // SAFETY: the IDA memory is alive while IDA calls back.
        unsafe { sun::IDAGetNumSteps(ud.mem, &mut steps) };
        if steps == 0 {
            // Before the first step IDA's current step is zero (or, after a
            // re-initialisation, the last step of the previous run), and these
            // weights serve the first step and all its retries.
            h = ud.h_first;
        } else {
            // SAFETY: as above.
            unsafe { sun::IDAGetCurrentStep(ud.mem, &mut h) };
        }
    }
    let h = if h.is_finite() && h != 0.0 {
        h.abs().min(1.0)
    } else {
        1.0
    };
    // SAFETY: serial vectors of length n, distinct.
    let (y, w) = unsafe { (ffi::slice(y, n), ffi::slice_mut(ewt, n)) };
    // The powers are the index less one at most: a table instead of powi per unknown.
    let h_to = [1.0, h, h * h, h * h * h];
    for i in 0..n {
        let tol = ud.rtol * y[i].abs() + ud.atol;
        if !(tol.is_finite() && tol > 0.0) {
            return -1;
        }
        let p = ud.h_power[i];
        let scale = h_to
            .get(usize::from(p))
            .copied()
            .unwrap_or_else(|| h.powi(i32::from(p)));
        w[i] = scale / tol;
    }
    0
}
