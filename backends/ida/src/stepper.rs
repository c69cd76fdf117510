//! [`IdaStepper`]: the running IDA integration, its set-up and the [`Stepper`]
//! interface over `IDASolve`. Consistent initial values and the first step are in
//! `start`, the mapping of IDA's return codes to typed errors in `errors`.
use std::ffi::{c_int, c_long, c_void};

use sundials_sys as sun;
use wingdyn_solver::{
    check_initial, check_state_len, check_stop, check_time, replace_state, DenseMatrix, Problem,
    SolverError, Stats, Stepper, Tolerances,
};

use crate::callbacks::{error_weights_cb, jacobian_cb, residual_cb, CallbackTiming, UserData};
use crate::ffi::{self, Context, IdaMem, Vector};
use crate::linear_solver::LinearSolver;
use crate::Ida;

mod errors;
mod start;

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
    /// The first step after a [`Stepper::rewind`]: the last step taken before it.
    h_resume: Option<f64>,
}

impl<P: Problem> IdaStepper<P> {
    /// The `k`-th derivative of IDA's interpolating polynomial at `t`, inside the
    /// last step, into `y`.
    fn derivative_at(&self, t: f64, k: c_int, y: &mut [f64]) -> Result<(), SolverError> {
        check_state_len(y, self.n)?;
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
        let flag = unsafe { sun::IDAGetDky(self.mem.raw(), tq, k, self.dky.raw()) };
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

    pub(crate) fn new(opts: Ida, problem: P, t0: f64, y0: &[f64]) -> Result<Self, SolverError> {
        check_options(&opts, t0)?;
        let n = problem.dim();
        check_initial(t0, y0, n)?;
        if n == 0 {
            return Err(SolverError::invalid("dim", 0, ">= 1 unknown"));
        }
        let index = problem.form().index();
        let differential = problem.differential();
        if differential.len() != n {
            return Err(SolverError::invalid(
                "differential",
                format!("length {}", differential.len()),
                format!("length {n}"),
            ));
        }
        let suppress = opts.suppress_algebraic_error.unwrap_or(index >= 2);
        let mut s = Self::allocate(opts, problem, t0, y0, &differential)?;
        if index >= 2 {
            s.high_index_yp(&differential)?;
            s.user.h_power = s.index_powers(&differential)?;
            if suppress && index >= 3 {
                // The index-2 components of an index-3 form (the velocities) leave
                // the local error test with the algebraic ones (IDA's id vector only
                // masks that test, not the Newton test): their error estimate after
                // a step change is of order (position correction) / h, IDA keeps the
                // weights of a rejected step through its retries, and on the conical
                // pendulum those retries run down to the minimum step.
                let id = s.id.as_mut_slice();
                for (v, &p) in id.iter_mut().zip(&s.user.h_power) {
                    if p > 0 {
                        *v = 0.0;
                    }
                }
            }
        }
        s.configure(suppress)?;
        if index <= 1 {
            s.calc_ic()?;
        }
        Ok(s)
    }

    /// The SUNDIALS context, vectors, matrix, linear solver and IDA memory for a run
    /// from `(t0, y0)`, with `differential` as IDA's id vector; nothing is set up yet.
    fn allocate(
        opts: Ida,
        problem: P,
        t0: f64,
        y0: &[f64],
        differential: &[bool],
    ) -> Result<Self, SolverError> {
        let n = y0.len();
        let index = problem.form().index();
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
        let ls = LinearSolver::faer_lu(n, &ctx).ok_or_else(|| alloc("linear solver"))?;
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
        Ok(Self {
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
            h_resume: None,
        })
    }

    /// `IDAInit` from the current `(t, y, y')` and every option: tolerances (or the
    /// error-weight callback for index >= 2), user data, the dense linear solver and
    /// Jacobian, order and step limits, the id vector and `suppress`.
    fn configure(&mut self, suppress: bool) -> Result<(), SolverError> {
        let m = self.mem.raw();
        self.user.mem = m;
        let opts = self.opts;
        // SAFETY: all objects are valid and owned by `self`; user data outlives mem.
        unsafe {
            self.check(sun::IDAInit(
                m,
                Some(residual_cb::<P>),
                self.t,
                self.y.raw(),
                self.yp.raw(),
            ))?;
            if self.index >= 2 {
                self.check(sun::IDAWFtolerances(m, Some(error_weights_cb::<P>)))?;
            } else {
                self.check(sun::IDASStolerances(m, opts.rtol, opts.atol))?;
            }
            let ud: *mut UserData<P> = &mut *self.user;
            self.check(sun::IDASetUserData(m, ud as *mut c_void))?;
            self.check(sun::IDASetLinearSolver(m, self._ls.raw(), self._mat.raw()))?;
            self.check(sun::IDASetJacFn(m, Some(jacobian_cb::<P>)))?;
            self.check(sun::IDASetMaxOrd(m, opts.max_order as c_int))?;
            self.check(sun::IDASetMaxNumSteps(m, opts.max_steps as c_long))?;
            if let Some(h) = opts.h_max {
                self.check(sun::IDASetMaxStep(m, h))?;
            }
            if let Some(h) = opts.h0 {
                self.check(sun::IDASetInitStep(m, h))?;
            }
            self.check(sun::IDASetId(m, self.id.raw()))?;
            self.check(sun::IDASetSuppressAlg(m, suppress as c_int))?;
        }
        Ok(())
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

/// The options' ranges and a finite start time.
fn check_options(opts: &Ida, t0: f64) -> Result<(), SolverError> {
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
    check_time("t0", t0)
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
        check_stop(self.t, t_stop)?;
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

    fn interpolates_outputs(&self) -> bool {
        true
    }

    fn step(&mut self, t_limit: f64) -> Result<f64, SolverError> {
        check_stop(self.t, t_limit)?;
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
        self.derivative_at(t, 0, y)
    }

    /// `y'` at `t` from IDA's interpolating polynomial (its first derivative).
    fn interpolate_rate(&self, t: f64, yp: &mut [f64]) -> Result<bool, SolverError> {
        self.derivative_at(t, 1, yp)?;
        Ok(true)
    }

    fn restart(&mut self) -> Result<(), SolverError> {
        self.restarts += 1;
        self.reinit()
    }

    fn set_state(&mut self, y: &[f64]) -> Result<(), SolverError> {
        replace_state(self.t, self.y.as_mut_slice(), y)?;
        self.restart()
    }

    fn reset(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        check_time("t", t)?;
        self.t = t;
        self.set_state(y)
    }

    /// A reset whose first step is the last step taken: the order history is lost
    /// with IDA's re-initialisation, but not the step size, so a small change of the
    /// state (a projection onto the constraints) costs a few steps at order 1, not
    /// the climb from IDA's first-step guess (on Andrews' squeezer at rtol 1e-8 with
    /// index-1, about 90 steps per projection).
    fn rewind(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        let mut h_last = 0.0;
        // SAFETY: valid memory and out pointer.
        unsafe { sun::IDAGetLastStep(self.mem.raw(), &mut h_last) };
        self.h_resume = (h_last.is_finite() && h_last != 0.0).then_some(h_last.abs());
        self.reset(t, y)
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
