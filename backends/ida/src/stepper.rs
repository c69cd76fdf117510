//! The running IDA integration: callbacks, consistent initial values, error mapping.
use std::any::Any;
use std::ffi::{c_int, c_long, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

use sundials_sys as sun;
use wingdyn_solver::{
    check_finite, DenseMatrix, Problem, ProblemError, SolverError, Stats, Stepper, Tolerances,
};

use crate::ffi::{self, Context, IdaMem, LinearSolver, Vector};
use crate::Ida;

/// Newton iterations of the index-2/3 initialisation of `y'`.
const MAX_IC_NEWTON: usize = 10;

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
struct UserData<P> {
    problem: P,
    n: usize,
    jac: DenseMatrix,
    /// First error (or panic) raised by the problem inside a callback.
    error: Option<ProblemError>,
    /// First non-finite residual component seen (a recoverable failure for IDA).
    nonfinite: Option<usize>,
    timing: Option<CallbackTiming>,
    /// The IDA memory, for the step size inside the error-weight callback.
    mem: *mut c_void,
    rtol: f64,
    atol: f64,
    /// Power of the step size that scales each component's error weight (0 for
    /// index-1 components; see `index_powers`).
    h_power: Vec<u8>,
    /// The step the first IDA step after `init` or a re-initialisation will try
    /// (index-2/3 forms; 0 until [`IdaStepper::solve`] chose it). IDA evaluates the
    /// error weights of that step before it has set its step size and does not
    /// evaluate them again until a step has succeeded, so they must be scaled by
    /// this step, not by the (zero or stale) current step.
    h_first: f64,
}

fn panic_message(p: &(dyn Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic payload".to_string()
    }
}

/// IDA's residual callback: `rr = F(t, yy, yp)`.
///
/// Returns 0 on success, 1 (recoverable: IDA retries with a smaller step) for a
/// non-finite residual, -1 (unrecoverable) for a problem error or a panic, which is
/// stored for the stepper to return.
unsafe extern "C" fn residual_cb<P: Problem>(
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
unsafe extern "C" fn jacobian_cb<P: Problem>(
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
unsafe extern "C" fn error_weights_cb<P: Problem>(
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
    for i in 0..n {
        let tol = ud.rtol * y[i].abs() + ud.atol;
        if !(tol.is_finite() && tol > 0.0) {
            return -1;
        }
        w[i] = h.powi(ud.h_power[i] as i32) / tol;
    }
    0
}

/// A running [`Ida`] integration.
///
/// It owns the IDA memory, the dense linear solver, matrix and vectors and the
/// SUNDIALS context, all freed on drop. It holds raw pointers and is therefore
/// neither `Send` nor `Sync`: build it in the thread that uses it.
pub struct IdaStepper<P: Problem> {
    // Field order is drop order: IDA memory first, context last.
    mem: IdaMem,
    _ls: LinearSolver,
    _mat: ffi::DenseMatrix,
    y: Vector,
    yp: Vector,
    /// Scratch vector for IDAGetDky (written through the C side from `&self`).
    dky: Vector,
    id: Vector,
    user: Box<UserData<P>>,
    ctx: Context,
    opts: Ida,
    n: usize,
    t: f64,
    index: u8,
    /// Statistics of IDA runs before the last re-initialisation.
    base: Stats,
    /// Residual evaluations of our own (index-2/3 initialisation).
    own_res_evals: usize,
    /// LU factorisations before the last re-initialisation.
    base_setups: usize,
    restarts: usize,
    /// Whether the next IDASolve takes the first step after `init` or a
    /// re-initialisation of an index-2/3 form (see `first_step`).
    first_step_pending: bool,
}

impl<P: Problem> IdaStepper<P> {
    pub(crate) fn new(opts: Ida, problem: P, t0: f64, y0: &[f64]) -> Result<Self, SolverError> {
        Tolerances::new(opts.rtol, opts.atol)?;
        if !(1..=5).contains(&opts.max_order) {
            return Err(SolverError::invalid("max_order", opts.max_order, "1 to 5"));
        }
        if opts.max_steps == 0 || opts.max_steps > c_long::MAX as usize {
            return Err(SolverError::invalid("max_steps", opts.max_steps, ">= 1"));
        }
        if let Some(h) = opts.h_max {
            if h.is_nan() || h <= 0.0 {
                return Err(SolverError::invalid("h_max", h, "> 0 (or None)"));
            }
        }
        if let Some(h) = opts.h0 {
            if !(h.is_finite() && h > 0.0) {
                return Err(SolverError::invalid("h0", h, "a finite step > 0 (or None)"));
            }
        }
        if !t0.is_finite() {
            return Err(SolverError::invalid("t0", t0, "a finite time"));
        }
        let n = problem.dim();
        if y0.len() != n {
            return Err(SolverError::invalid(
                "y0",
                format!("length {}", y0.len()),
                format!("length {n} (the problem's dimension)"),
            ));
        }
        if n == 0 {
            return Err(SolverError::invalid("dim", 0, ">= 1 unknown"));
        }
        check_finite(t0, y0)?;
        let form = problem.form();
        let index = form.index();
        let differential = problem.differential();
        if differential.len() != n {
            return Err(SolverError::invalid(
                "differential",
                format!("length {}", differential.len()),
                format!("length {n}"),
            ));
        }
        let suppress = opts.suppress_algebraic_error.unwrap_or(index >= 2);

        let alloc = |what: &str| SolverError::Backend {
            backend: "ida",
            t: t0,
            code: "allocation".into(),
            detail: format!("could not create the {what}"),
        };
        let ctx = Context::new().ok_or_else(|| alloc("SUNDIALS context"))?;
        let y = Vector::from_slice(y0, &ctx).ok_or_else(|| alloc("state vector"))?;
        let yp = Vector::new(n, &ctx).ok_or_else(|| alloc("derivative vector"))?;
        let dky = Vector::new(n, &ctx).ok_or_else(|| alloc("scratch vector"))?;
        let id_values: Vec<f64> = differential
            .iter()
            .map(|&d| if d { 1.0 } else { 0.0 })
            .collect();
        let id = Vector::from_slice(&id_values, &ctx).ok_or_else(|| alloc("id vector"))?;
        let mat = ffi::DenseMatrix::new(n, &ctx).ok_or_else(|| alloc("dense matrix"))?;
        let ls = LinearSolver::dense(&y, &mat, &ctx).ok_or_else(|| alloc("linear solver"))?;
        let mem = IdaMem::new(&ctx).ok_or_else(|| alloc("IDA memory"))?;
        let user = Box::new(UserData {
            problem,
            n,
            jac: DenseMatrix::zeros(n, n),
            error: None,
            nonfinite: None,
            timing: None,
            mem: std::ptr::null_mut(),
            rtol: opts.rtol,
            atol: opts.atol,
            h_power: vec![0; n],
            h_first: 0.0,
        });
        let mut s = Self {
            mem,
            _ls: ls,
            _mat: mat,
            y,
            yp,
            dky,
            id,
            user,
            ctx,
            opts,
            n,
            t: t0,
            index,
            base: Stats::default(),
            own_res_evals: 0,
            base_setups: 0,
            restarts: 0,
            first_step_pending: index >= 2,
        };
        if index >= 2 {
            s.high_index_yp(&differential)?;
            s.user.h_power = s.index_powers(&differential)?;
            if suppress && index >= 3 {
                // The index-2 components of an index-3 form (the velocities) leave
                // the local error test with the algebraic ones (IDA's id vector only
                // masks that test, not the Newton test): their error estimate after
                // a step change is of order (position correction) / h, IDA keeps the
                // weights of a rejected step through its retries, and on the conical
                // pendulum the retries ran down to the minimum step.
                let id = s.id.as_mut_slice();
                for (v, &p) in id.iter_mut().zip(&s.user.h_power) {
                    if p > 0 {
                        *v = 0.0;
                    }
                }
            }
        }
        let m = s.mem.raw();
        s.user.mem = m;
        // SAFETY: all objects are valid and owned by `s`; user data outlives mem.
        unsafe {
            s.check(sun::IDAInit(
                m,
                Some(residual_cb::<P>),
                t0,
                s.y.raw(),
                s.yp.raw(),
            ))?;
            if index >= 2 {
                s.check(sun::IDAWFtolerances(m, Some(error_weights_cb::<P>)))?;
            } else {
                s.check(sun::IDASStolerances(m, opts.rtol, opts.atol))?;
            }
            let ud: *mut UserData<P> = &mut *s.user;
            s.check(sun::IDASetUserData(m, ud as *mut c_void))?;
            s.check(sun::IDASetLinearSolver(m, s._ls.raw(), s._mat.raw()))?;
            s.check(sun::IDASetJacFn(m, Some(jacobian_cb::<P>)))?;
            s.check(sun::IDASetMaxOrd(m, opts.max_order as c_int))?;
            s.check(sun::IDASetMaxNumSteps(m, opts.max_steps as c_long))?;
            if let Some(h) = opts.h_max {
                s.check(sun::IDASetMaxStep(m, h))?;
            }
            if let Some(h) = opts.h0 {
                s.check(sun::IDASetInitStep(m, h))?;
            }
            s.check(sun::IDASetId(m, s.id.raw()))?;
            s.check(sun::IDASetSuppressAlg(m, suppress as c_int))?;
        }
        if index <= 1 {
            s.calc_ic()?;
        }
        Ok(s)
    }

    /// Turn on (or off) the measurement of the time spent in the callbacks, and
    /// reset it. Off by default: the clock reads cost about as much as a small
    /// residual.
    pub fn enable_timing(&mut self, on: bool) {
        self.user.timing = on.then(CallbackTiming::default);
    }

    /// The callback timing measured since [`IdaStepper::enable_timing`].
    pub fn timing(&self) -> Option<CallbackTiming> {
        self.user.timing
    }

    /// Number of LU factorisations of the iteration matrix (IDA's linear solver
    /// setups) since `init`.
    pub fn linear_setups(&self) -> usize {
        let mut v: c_long = 0;
        // SAFETY: valid memory and out pointer.
        unsafe { sun::IDAGetNumLinSolvSetups(self.mem.raw(), &mut v) };
        self.base_setups + v.max(0) as usize
    }

    /// The order IDA used on its last step.
    pub fn last_order(&self) -> usize {
        let mut k: c_int = 0;
        // SAFETY: valid memory and out pointer.
        unsafe { sun::IDAGetLastOrder(self.mem.raw(), &mut k) };
        k.max(0) as usize
    }

    /// Map a return code of a set-up call to an error.
    fn check(&mut self, flag: c_int) -> Result<(), SolverError> {
        if flag >= 0 {
            Ok(())
        } else {
            Err(self.error_for(flag, self.t))
        }
    }

    /// The time IDA's solution has reached (its internal `tn`).
    fn ida_time(&self) -> f64 {
        let mut t = self.t;
        // SAFETY: valid memory and out pointer.
        unsafe { sun::IDAGetCurrentTime(self.mem.raw(), &mut t) };
        t
    }

    /// The typed error for an IDA failure `flag` with the solution at `t`.
    fn error_for(&mut self, flag: c_int, t: f64) -> SolverError {
        let detail = self.ctx.log().take();
        if let Some(source) = self.user.error.take() {
            self.user.nonfinite = None;
            return SolverError::Problem { t, source };
        }
        let code = ffi::flag_name(flag);
        let detail = if detail.is_empty() {
            code.clone()
        } else {
            detail
        };
        match flag {
            sun::IDA_TOO_MUCH_WORK => SolverError::TooManySteps {
                t,
                max_steps: self.opts.max_steps,
            },
            sun::IDA_CONV_FAIL => SolverError::NonlinearConvergence { t, detail },
            sun::IDA_ERR_FAIL => {
                let mut h = 0.0;
                // SAFETY: valid memory and out pointer.
                unsafe { sun::IDAGetCurrentStep(self.mem.raw(), &mut h) };
                SolverError::StepSizeUnderflow { t, h }
            }
            sun::IDA_LSETUP_FAIL | sun::IDA_LSOLVE_FAIL => match self.user.nonfinite.take() {
                Some(component) => SolverError::NonFinite { t, component },
                None => SolverError::LinearSolve { t, detail },
            },
            sun::IDA_REP_RES_ERR | sun::IDA_RES_FAIL | sun::IDA_FIRST_RES_FAIL => {
                match self.user.nonfinite.take() {
                    Some(component) => SolverError::NonFinite { t, component },
                    None => SolverError::Backend {
                        backend: "ida",
                        t,
                        code,
                        detail,
                    },
                }
            }
            _ => SolverError::Backend {
                backend: "ida",
                t,
                code,
                detail,
            },
        }
    }

    /// `IDACalcIC(IDA_YA_YDP_INIT)`: algebraic `y` and differential `y'` from the
    /// differential `y` (index 0 and 1).
    fn calc_ic(&mut self) -> Result<(), SolverError> {
        let t = self.t;
        let scale = t.abs().max(1.0);
        let tout1 = t + self.opts.h0.map_or(1e-2 * scale, |h| 10.0 * h);
        let m = self.mem.raw();
        // SAFETY: valid memory; y, yp owned by self.
        let flag = unsafe { sun::IDACalcIC(m, sun::IDA_YA_YDP_INIT, tout1) };
        if flag < 0 {
            return Err(self.error_for(flag, t));
        }
        // SAFETY: as above.
        let flag = unsafe { sun::IDAGetConsistentIC(m, self.y.raw(), self.yp.raw()) };
        self.check(flag)?;
        check_finite(t, self.y.as_slice())?;
        check_finite(t, self.yp.as_slice())
    }

    /// `y'` of the differential components for index-2/3 forms, by Newton's method on
    /// the rows of `F(t, y, y') = 0` that involve `y'`; `y` is kept as given and the
    /// algebraic `y'` is set to zero.
    fn high_index_yp(&mut self, differential: &[bool]) -> Result<(), SolverError> {
        let n = self.n;
        let t = self.t;
        let y = self.y.as_slice().to_vec();
        let mut yp = vec![0.0; n];
        let cols: Vec<usize> = (0..n).filter(|&j| differential[j]).collect();
        let ud = &mut *self.user;
        let prob = |source| SolverError::Problem { t, source };
        // dF/dy' = J(c = 1) - J(c = 0).
        let mut j0 = DenseMatrix::zeros(n, n);
        let mut j1 = DenseMatrix::zeros(n, n);
        let mut res = vec![0.0; n];
        let mut evals = 0;
        for _ in 0..MAX_IC_NEWTON {
            ud.problem
                .residual_jacobian(t, &y, &yp, 0.0, &mut j0)
                .map_err(prob)?;
            ud.problem
                .residual_jacobian(t, &y, &yp, 1.0, &mut j1)
                .map_err(prob)?;
            let rows: Vec<usize> = (0..n)
                .filter(|&i| cols.iter().any(|&j| j1[(i, j)] - j0[(i, j)] != 0.0))
                .collect();
            if rows.len() != cols.len() {
                return Err(SolverError::invalid(
                    "form",
                    format!(
                        "{} equations involve y' but {} components are differential",
                        rows.len(),
                        cols.len()
                    ),
                    "for index >= 2, the rows of dF/dy' restricted to the differential \
                     components must form a regular square matrix",
                ));
            }
            ud.problem.residual(t, &y, &yp, &mut res).map_err(prob)?;
            evals += 1;
            check_finite(t, &res)?;
            let k = cols.len();
            let mut a = vec![0.0; k * k];
            let mut b = vec![0.0; k];
            for (r, &i) in rows.iter().enumerate() {
                for (c, &j) in cols.iter().enumerate() {
                    a[r * k + c] = j1[(i, j)] - j0[(i, j)];
                }
                b[r] = -res[i];
            }
            if !solve_dense(&mut a, &mut b, k) {
                return Err(SolverError::LinearSolve {
                    t,
                    detail: "dF/dy' on the differential components is singular, so y' \
                             of the index-2/3 start cannot be computed"
                        .into(),
                });
            }
            let mut step = 0.0f64;
            for (c, &j) in cols.iter().enumerate() {
                yp[j] += b[c];
                step = step.max(b[c].abs() / (self.opts.atol + self.opts.rtol * yp[j].abs()));
            }
            if step < 1e-3 {
                break;
            }
        }
        self.own_res_evals += evals;
        check_finite(t, &yp)?;
        self.yp.as_mut_slice().copy_from_slice(&yp);
        Ok(())
    }

    /// Powers of h for the error weights of an index-2/3 form: the algebraic
    /// components are of the form's index k and get h^(k-1); for index 3, the
    /// differential components whose equations involve an algebraic component (the
    /// velocities of a mechanical system) are index-2 variables and get h.
    fn index_powers(&mut self, differential: &[bool]) -> Result<Vec<u8>, SolverError> {
        let n = self.n;
        let t = self.t;
        let k = self.index;
        let y = self.y.as_slice().to_vec();
        let yp = self.yp.as_slice().to_vec();
        let mut j0 = DenseMatrix::zeros(n, n);
        let mut j1 = DenseMatrix::zeros(n, n);
        let ud = &mut *self.user;
        let prob = |source| SolverError::Problem { t, source };
        ud.problem
            .residual_jacobian(t, &y, &yp, 0.0, &mut j0)
            .map_err(prob)?;
        ud.problem
            .residual_jacobian(t, &y, &yp, 1.0, &mut j1)
            .map_err(prob)?;
        let mut p = vec![0u8; n];
        for j in 0..n {
            if !differential[j] {
                p[j] = k - 1;
            } else if k >= 3 {
                // Rows where y'_j appears; do they involve an algebraic unknown?
                let involves_alg = (0..n).any(|i| {
                    j1[(i, j)] - j0[(i, j)] != 0.0
                        && (0..n).any(|a| !differential[a] && j0[(i, a)] != 0.0)
                });
                if involves_alg {
                    p[j] = 1;
                }
            }
        }
        Ok(p)
    }

    /// Recompute consistent `y'` for the current `(t, y)` and re-initialise IDA.
    fn reinit(&mut self) -> Result<(), SolverError> {
        let stats = self.stats();
        self.base = stats;
        self.base.restarts = 0;
        self.base_setups = self.linear_setups();
        self.own_res_evals = 0;
        let differential = self.user.problem.differential();
        if self.index >= 2 {
            self.high_index_yp(&differential)?;
        }
        let m = self.mem.raw();
        // SAFETY: valid memory and vectors.
        let flag = unsafe { sun::IDAReInit(m, self.t, self.y.raw(), self.yp.raw()) };
        self.check(flag)?;
        self.first_step_pending = self.index >= 2;
        if self.index <= 1 {
            self.calc_ic()?;
        }
        Ok(())
    }

    /// After an IDASolve: take the time it returned; on failure, the error.
    fn finish_solve(&mut self, flag: c_int, tret: f64) -> Result<(), SolverError> {
        if flag < 0 {
            // IDA leaves y, yp at its last successful step, tn.
            let t = self.ida_time();
            if t.is_finite() && t >= self.t {
                self.t = t;
            }
            return Err(self.error_for(flag, self.t));
        }
        self.t = tret;
        self.ctx.log().take();
        Ok(())
    }

    fn check_stop(&self, t_stop: f64) -> Result<(), SolverError> {
        if !t_stop.is_finite() || t_stop < self.t {
            return Err(SolverError::invalid(
                "t_stop",
                t_stop,
                format!(
                    "a finite time >= the current time {} (integration runs forward)",
                    self.t
                ),
            ));
        }
        Ok(())
    }

    /// Fix the first step of an index-2/3 run towards `t_stop` and tell IDA: the
    /// step IDA itself would choose (`0.001 |t_stop - t|`, or less so that the
    /// weighted norm of `h y'` over the differential components is 0.5; IDA guide,
    /// section on the initial step), or `h0` when given, clipped to `h_max`. The
    /// norm is taken with the weights of that step, `h^p / (rtol |y| + atol)`:
    /// with the unscaled weights the accelerations of a loaded start (the index-3
    /// velocities' `y'`, 10 m/s^2 on the slider, atol 1e-11) gave h = 4.5e-12 s,
    /// where the iteration matrix (condition ~ h^-3, 4e31) has exact zero pivots,
    /// the LU failed at every retry (SUNLS_LUFACT_FAIL) and IDA stopped at t = 0. The
    /// error-weight callback scales the weights of the first step with it: IDA
    /// evaluates them before it has chosen the step and keeps them through every
    /// retry of the first step, so with the current step (zero at that point) the
    /// multipliers and (index 3) the velocities were weighted as for h = 1, their
    /// round-off of order `eps / h` failed every Newton test, and IDA stopped at
    /// t = 0 with h at its minimum (issue #4).
    fn first_step(&mut self, t_stop: f64) -> Result<(), SolverError> {
        let tdist = (t_stop - self.t).abs();
        let h = match self.opts.h0 {
            Some(h) => h,
            None => {
                let y = self.y.as_slice();
                let yp = self.yp.as_slice();
                let differential = self.user.problem.differential();
                let powers = &self.user.h_power;
                let (rtol, atol, n) = (self.opts.rtol, self.opts.atol, self.n);
                // The weighted norm of h y' with the weights this step will use,
                // h^p / (rtol |y| + atol) (increasing in h).
                let norm = |h: f64| {
                    let hw = h.min(1.0);
                    let mut sum = 0.0;
                    for i in (0..n).filter(|&i| differential[i]) {
                        let w = hw.powi(i32::from(powers[i])) / (rtol * y[i].abs() + atol);
                        sum += (h * yp[i] * w).powi(2);
                    }
                    (sum / n as f64).sqrt()
                };
                let mut h = 1e-3 * tdist;
                if norm(h) > 0.5 {
                    // Bisection on log h for norm(h) = 0.5.
                    let (mut lo, mut hi) = (h * 1e-30, h);
                    while hi > lo * (1.0 + 1e-6) {
                        let mid = (lo * hi).sqrt();
                        if norm(mid) > 0.5 {
                            hi = mid;
                        } else {
                            lo = mid;
                        }
                    }
                    h = lo;
                }
                h
            }
        };
        let h = self.opts.h_max.map_or(h, |hm| h.min(hm)).min(tdist);
        if !(h.is_finite() && h > 0.0) {
            return Err(SolverError::invalid(
                "h0",
                h,
                "a finite first step > 0 (from the initial derivative)",
            ));
        }
        self.user.h_first = h;
        // SAFETY: valid memory.
        let flag = unsafe { sun::IDASetInitStep(self.mem.raw(), h) };
        self.check(flag)
    }

    /// One IDASolve call towards `t_stop` in `mode`, with the stop time set.
    fn solve(&mut self, t_stop: f64, mode: c_int) -> Result<c_int, SolverError> {
        let m = self.mem.raw();
        self.user.error = None;
        self.user.nonfinite = None;
        if self.first_step_pending {
            self.first_step(t_stop)?;
            self.first_step_pending = false;
        }
        // SAFETY: valid memory.
        let flag = unsafe { sun::IDASetStopTime(m, t_stop) };
        self.check(flag)?;
        let mut tret = self.t;
        // SAFETY: valid memory and vectors; callbacks catch every panic.
        let flag =
            unsafe { sun::IDASolve(m, t_stop, &mut tret, self.y.raw(), self.yp.raw(), mode) };
        self.finish_solve(flag, tret)?;
        Ok(flag)
    }
}

/// Solve `a x = b` in place (row-major `k x k`), Gaussian elimination with partial
/// pivoting; `false` if `a` is singular to working precision.
fn solve_dense(a: &mut [f64], b: &mut [f64], k: usize) -> bool {
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(scale.is_finite() && scale > 0.0) {
        return k == 0;
    }
    for col in 0..k {
        let (piv, pmax) = (col..k)
            .map(|r| (r, a[r * k + col].abs()))
            .fold((col, -1.0), |acc, x| if x.1 > acc.1 { x } else { acc });
        if pmax <= 1e-13 * scale {
            return false;
        }
        if piv != col {
            for c in 0..k {
                a.swap(piv * k + c, col * k + c);
            }
            b.swap(piv, col);
        }
        let d = a[col * k + col];
        for r in col + 1..k {
            let f = a[r * k + col] / d;
            if f != 0.0 {
                for c in col..k {
                    a[r * k + c] -= f * a[col * k + c];
                }
                b[r] -= f * b[col];
            }
        }
    }
    for r in (0..k).rev() {
        let mut s = b[r];
        for c in r + 1..k {
            s -= a[r * k + c] * b[c];
        }
        b[r] = s / a[r * k + r];
    }
    b.iter().all(|v| v.is_finite())
}

impl<P: Problem> Stepper<P> for IdaStepper<P> {
    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64] {
        self.y.as_slice()
    }
    fn yp(&self) -> &[f64] {
        self.yp.as_slice()
    }

    fn advance_to(&mut self, t_stop: f64) -> Result<(), SolverError> {
        self.check_stop(t_stop)?;
        if t_stop == self.t {
            return Ok(());
        }
        let flag = self.solve(t_stop, sun::IDA_NORMAL)?;
        if flag == sun::IDA_TSTOP_RETURN || flag == sun::IDA_SUCCESS {
            // IDA returns the interpolated solution at tstop; make the time exact.
            self.t = t_stop;
        }
        Ok(())
    }

    fn step(&mut self, t_limit: f64) -> Result<f64, SolverError> {
        self.check_stop(t_limit)?;
        if t_limit == self.t {
            return Ok(self.t);
        }
        let flag = self.solve(t_limit, sun::IDA_ONE_STEP)?;
        if flag == sun::IDA_TSTOP_RETURN || self.t > t_limit {
            self.t = t_limit;
        }
        Ok(self.t)
    }

    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), SolverError> {
        if y.len() != self.n {
            return Err(SolverError::invalid(
                "y",
                format!("length {}", y.len()),
                format!("length {}", self.n),
            ));
        }
        let (mut tcur, mut hlast) = (0.0, 0.0);
        // SAFETY: valid memory and out pointers.
        unsafe {
            sun::IDAGetCurrentTime(self.mem.raw(), &mut tcur);
            sun::IDAGetLastStep(self.mem.raw(), &mut hlast);
        }
        let t_prev = tcur - hlast;
        let slack = 1e-12 * tcur.abs().max(1.0);
        if hlast == 0.0 || !(t >= t_prev - slack && t <= self.t.max(tcur) + slack) {
            return Err(SolverError::invalid(
                "t",
                t,
                format!("a time inside the last step [{t_prev}, {tcur}]"),
            ));
        }
        let tq = t.clamp(t_prev, tcur);
        // SAFETY: valid memory; dky is a scratch vector of length n that no Rust
        // reference points into while IDA writes it.
        let flag = unsafe { sun::IDAGetDky(self.mem.raw(), tq, 0, self.dky.raw()) };
        if flag < 0 {
            return Err(SolverError::invalid(
                "t",
                t,
                format!(
                    "a time inside the last step [{t_prev}, {tcur}] ({})",
                    ffi::flag_name(flag)
                ),
            ));
        }
        y.copy_from_slice(self.dky.as_slice());
        Ok(())
    }

    fn restart(&mut self) -> Result<(), SolverError> {
        self.restarts += 1;
        self.reinit()
    }

    fn set_state(&mut self, y: &[f64]) -> Result<(), SolverError> {
        if y.len() != self.n {
            return Err(SolverError::invalid(
                "y",
                format!("length {}", y.len()),
                format!("length {}", self.n),
            ));
        }
        check_finite(self.t, y)?;
        self.y.as_mut_slice().copy_from_slice(y);
        self.restart()
    }

    fn reset(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        if !t.is_finite() {
            return Err(SolverError::invalid("t", t, "a finite time"));
        }
        self.t = t;
        self.set_state(y)
    }

    fn stats(&self) -> Stats {
        let m = self.mem.raw();
        let (mut nst, mut nre, mut nje, mut nni, mut ncfn, mut netf) = (0, 0, 0, 0, 0, 0);
        // SAFETY: valid memory and out pointers.
        unsafe {
            sun::IDAGetNumSteps(m, &mut nst);
            sun::IDAGetNumResEvals(m, &mut nre);
            sun::IDAGetNumJacEvals(m, &mut nje);
            sun::IDAGetNumNonlinSolvIters(m, &mut nni);
            sun::IDAGetNumNonlinSolvConvFails(m, &mut ncfn);
            sun::IDAGetNumErrTestFails(m, &mut netf);
        }
        let u = |v: c_long| v.max(0) as usize;
        let mut s = self.base;
        s.steps += u(nst);
        s.rejected_steps += u(netf) + u(ncfn);
        s.rhs_evals += u(nre) + self.own_res_evals;
        s.jacobian_evals += u(nje);
        s.nonlinear_iterations += u(nni);
        s.linear_solves += u(nni);
        s.nonlinear_failures += u(ncfn);
        s.restarts = self.restarts;
        s
    }

    fn problem(&self) -> &P {
        &self.user.problem
    }
    fn problem_mut(&mut self) -> &mut P {
        &mut self.user.problem
    }
}
