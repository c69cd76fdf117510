//! Consistent initial values and the first step: `IDACalcIC` for index 0 and 1, the
//! Newton iteration for `y'` and the error-weight powers of index-2/3 forms, the
//! re-initialisation after a restart, and the first step of an index-2/3 run.
use faer::linalg::solvers::Solve;
use sundials_sys as sun;
use wingdyn_solver::{check_finite, DenseMatrix, Problem, SolverError, Stepper};

use super::IdaStepper;

/// Newton iterations of the index-2/3 initialisation of `y'`.
const MAX_IC_NEWTON: usize = 10;

impl<P: Problem> IdaStepper<P> {
    /// `IDACalcIC(IDA_YA_YDP_INIT)`: algebraic `y` and differential `y'` from the
    /// differential `y` (index 0 and 1).
    pub(super) fn calc_ic(&mut self) -> Result<(), SolverError> {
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
    pub(super) fn high_index_yp(&mut self, differential: &[bool]) -> Result<(), SolverError> {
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
            let a =
                DenseMatrix::from_fn(k, k, |r, c| j1[(rows[r], cols[c])] - j0[(rows[r], cols[c])]);
            let rhs: Vec<f64> = rows.iter().map(|&i| -res[i]).collect();
            let Some(b) = solve_dense(&a, &rhs) else {
                return Err(SolverError::LinearSolve {
                    t,
                    detail: "dF/dy' on the differential components is singular, so y' \
                             of the index-2/3 start cannot be computed"
                        .into(),
                });
            };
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

    /// Powers of h for the error weights of an index-2/3 form: the problem's own
    /// ([`Problem::error_weight_powers`]) where it states them; otherwise the
    /// algebraic components are of the form's index k and get h^(k-1), and for
    /// index 3 the differential components whose equations involve an algebraic
    /// component (the velocities of a mechanical system) are index-2 variables and
    /// get h.
    pub(super) fn index_powers(&mut self, differential: &[bool]) -> Result<Vec<u8>, SolverError> {
        let n = self.n;
        if let Some(p) = self.user.problem.error_weight_powers() {
            if p.len() != n {
                return Err(SolverError::invalid(
                    "error_weight_powers",
                    format!("length {}", p.len()),
                    format!("length {n}, one power per unknown"),
                ));
            }
            return Ok(p);
        }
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
    pub(super) fn reinit(&mut self) -> Result<(), SolverError> {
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
            // IDA keeps its initial-step option across re-initialisations: set it
            // for this start (0: IDA's own estimate).
            let h0 = self.h_resume.take().or(self.opts.h0).unwrap_or(0.0);
            // SAFETY: valid memory.
            self.check(unsafe { sun::IDASetInitStep(m, h0) })?;
        }
        Ok(())
    }

    /// Fix the first step of an index-2/3 run towards `t_stop` and tell IDA: the
    /// step IDA itself would choose (`0.001 |t_stop - t|`, or less so that the
    /// weighted norm of `h y'` over the differential components is 0.5; IDA guide,
    /// section on the initial step), or `h0` when given, clipped to `h_max`. The
    /// norm is taken with the weights of that step, `h^p / (rtol |y| + atol)`:
    /// with the unscaled weights the accelerations of a loaded start (the index-3
    /// velocities' `y'`, 10 m/s^2 on the slider, atol 1e-11) give h = 4.5e-12 s,
    /// where the iteration matrix (condition ~ h^-3, 4e31) has exact zero pivots,
    /// the LU fails at every retry (SUNLS_LUFACT_FAIL) and IDA stops at t = 0. The
    /// error-weight callback scales the weights of the first step with it: IDA
    /// evaluates them before it has chosen the step and keeps them through every
    /// retry of the first step, so with the current step (zero at that point) the
    /// multipliers and (index 3) the velocities would be weighted as for h = 1,
    /// their round-off of order `eps / h` would fail every Newton test, and IDA
    /// would stop at t = 0 with h at its minimum (issue #4).
    pub(super) fn first_step(&mut self, t_stop: f64) -> Result<(), SolverError> {
        let tdist = (t_stop - self.t).abs();
        let h = match self.h_resume.take().or(self.opts.h0) {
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
}

/// Solve `a x = b` (`k x k`) by faer's LU with partial pivoting; `None` if a pivot is
/// at most `1e-13 max |a_ij|` (singular to working precision) or the solution is not
/// finite.
fn solve_dense(a: &DenseMatrix, b: &[f64]) -> Option<Vec<f64>> {
    let k = b.len();
    if k == 0 {
        return Some(Vec::new());
    }
    let mut scale = 0.0f64;
    for j in 0..k {
        for i in 0..k {
            scale = scale.max(a[(i, j)].abs());
        }
    }
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    let lu = a.partial_piv_lu();
    let u = lu.U();
    if (0..k).any(|i| u[(i, i)].abs() <= 1e-13 * scale) {
        return None;
    }
    let mut x = DenseMatrix::from_fn(k, 1, |i, _| b[i]);
    lu.solve_in_place(x.as_mut());
    let x: Vec<f64> = (0..k).map(|i| x[(i, 0)]).collect();
    x.iter().all(|v| v.is_finite()).then_some(x)
}
