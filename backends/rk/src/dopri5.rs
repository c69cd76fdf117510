//! Dormand-Prince 5(4) (Dormand & Prince 1980), with the PI step-size controller and
//! the continuous extension of Hairer, Norsett & Wanner (Solving ODEs I, II.4-II.6).
use wingdyn_solver::{
    check_finite, check_in_step, check_initial, check_stop, check_time, replace_state,
    weighted_rms_norm, Form, Method, Problem, SolverError, Stats, Stepper, Tolerances,
};

use crate::{check_explicit, STOP_SLACK};

// Butcher tableau.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
// Fifth-order weights (the seventh stage's row: FSAL).
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Error weights: fifth minus fourth order.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Continuous extension (Hairer's dense output of order 4).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// PI controller exponents (Hairer's dopri5: beta = 0.04, alpha = 1/5 - 0.75 beta).
const BETA: f64 = 0.04;
const ALPHA: f64 = 0.2 - 0.75 * BETA;
const FAC_MIN: f64 = 0.2;
const FAC_MAX: f64 = 10.0;
/// Consecutive steps with a non-finite trial state before giving up.
const MAX_NONFINITE_RETRIES: usize = 20;
/// Stiffness test (Hairer, Norsett & Wanner, Solving ODEs I, sec. II.10, as in their
/// DOPRI5): h |lambda| estimated from the last two stages, which both sit at t + h,
/// against the bound of the method's stability region on the negative real axis.
const STIFF_H_LAMBDA: f64 = 3.25;
/// The test runs every this many accepted steps, and at every step once it fired.
const STIFF_TEST_EVERY: usize = 1000;
/// Consecutive firings that make the problem stiff; consecutive quiet tests that
/// reset the count.
const STIFF_FIRINGS: usize = 15;
const STIFF_QUIET: usize = 6;
/// The run stops early when, at the mean step of the last [`STIFF_TEST_EVERY`]
/// accepted steps, its end lies more than this many times the steps left of the
/// budget ahead. The margin is wide because a window in a transient (a restart, a
/// load step) has steps far shorter than the run's typical one.
const OUT_OF_REACH_MARGIN: f64 = 100.0;
/// ... or beyond the steps left (without the margin) in this many consecutive
/// windows: no transient of a structural run lasts ten thousand steps.
const OUT_OF_REACH_WINDOWS: usize = 10;
/// On a stiff problem, the most steps the run's end may lie ahead at the current
/// (stability-bound) step: beyond it the run stops with [`SolverError::Stiff`] at
/// once rather than spend minutes to hours on work an implicit method does in a
/// fraction of the steps. 1e6 Dopri5 steps of a 16-body wing take about a minute.
const STIFF_STEPS_AHEAD: f64 = 1e6;

/// Dormand-Prince 5(4) with adaptive steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dopri5 {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// First step; `None` chooses it (Hairer's starting-step algorithm).
    pub h0: Option<f64>,
    /// Largest step.
    pub h_max: f64,
    /// Largest number of accepted steps before [`SolverError::TooManySteps`].
    pub max_steps: usize,
    /// Safety factor of the step controller.
    pub safety: f64,
    /// Fixed step without error control (for order studies); `None` for adaptive.
    pub fixed_step: Option<f64>,
}

impl Dopri5 {
    /// Adaptive Dopri5 with the given tolerances and default controller settings.
    pub fn new(rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol,
            h0: None,
            h_max: f64::INFINITY,
            max_steps: 10_000_000,
            safety: 0.9,
            fixed_step: None,
        }
    }

    /// Dopri5 with the fixed step `h` (no error control).
    pub fn fixed(h: f64) -> Self {
        Self {
            fixed_step: Some(h),
            ..Self::new(1e-6, 1e-6)
        }
    }
}

/// A running [`Dopri5`] integration.
pub struct Dopri5Stepper<P> {
    problem: P,
    opts: Dopri5,
    tol: Tolerances,
    t: f64,
    y: Vec<f64>,
    /// f(t, y) (first stage, from the previous step's last stage).
    k1: Vec<f64>,
    k: [Vec<f64>; 6],
    y_new: Vec<f64>,
    err: Vec<f64>,
    h: f64,
    err_old: f64,
    t_prev: f64,
    h_last: f64,
    /// Coefficients of the continuous extension over the last step.
    cont: [Vec<f64>; 5],
    /// The sixth stage's state (at t + h, beside the solution there), for the
    /// stiffness test.
    y_stage6: Vec<f64>,
    stiffness: StiffnessTest,
    /// Where the run ends ([`Stepper::set_horizon`]); infinite when not told.
    horizon: f64,
    pace: Pace,
    stats: Stats,
}

/// The running count of the stiffness test.
#[derive(Debug, Default, Clone, Copy)]
struct StiffnessTest {
    firings: usize,
    quiet: usize,
    /// Whether the count ever reached [`STIFF_FIRINGS`].
    stiff: bool,
}

/// The mean accepted step over windows of [`STIFF_TEST_EVERY`] steps.
#[derive(Debug, Default, Clone, Copy)]
struct Pace {
    sum_h: f64,
    count: usize,
    /// The mean of the last full window; `None` before the first.
    mean_h: Option<f64>,
    /// Consecutive windows whose mean step puts the horizon beyond the budget.
    beyond: usize,
}

impl Pace {
    /// Count an accepted step; `true` when it closes a window.
    fn accepted(&mut self, h: f64) -> bool {
        self.sum_h += h;
        self.count += 1;
        if self.count < STIFF_TEST_EVERY {
            return false;
        }
        self.mean_h = Some(self.sum_h / self.count as f64);
        (self.sum_h, self.count) = (0.0, 0);
        true
    }
}

impl StiffnessTest {
    fn due(&self, steps: usize) -> bool {
        self.firings > 0 || steps.is_multiple_of(STIFF_TEST_EVERY)
    }

    fn update(&mut self, h_lambda: f64) {
        if h_lambda > STIFF_H_LAMBDA {
            self.quiet = 0;
            self.firings += 1;
            self.stiff |= self.firings >= STIFF_FIRINGS;
        } else {
            self.quiet += 1;
            if self.quiet >= STIFF_QUIET {
                self.firings = 0;
            }
        }
    }
}

impl Method for Dopri5 {
    type Stepper<P: Problem> = Dopri5Stepper<P>;

    fn name(&self) -> &'static str {
        "dopri5"
    }

    fn check_form(&self, form: Form) -> Result<(), SolverError> {
        check_explicit("dopri5", form)
    }

    fn init<P: Problem>(
        &self,
        mut problem: P,
        t0: f64,
        y0: &[f64],
    ) -> Result<Dopri5Stepper<P>, SolverError> {
        self.check_form(problem.form())?;
        let tol = Tolerances::new(self.rtol, self.atol)?;
        if !(self.safety > 0.0 && self.safety < 1.0) {
            return Err(SolverError::invalid(
                "safety",
                self.safety,
                "0 < safety < 1",
            ));
        }
        if self.h_max.is_nan() || self.h_max <= 0.0 {
            return Err(SolverError::invalid("h_max", self.h_max, "> 0"));
        }
        if let Some(h) = self.fixed_step {
            if !(h.is_finite() && h > 0.0) {
                return Err(SolverError::invalid("fixed_step", h, "a finite step > 0 s"));
            }
        }
        if let Some(h) = self.h0 {
            if !(h.is_finite() && h > 0.0) {
                return Err(SolverError::invalid("h0", h, "a finite step > 0 s"));
            }
        }
        let n = problem.dim();
        check_initial(t0, y0, n)?;
        let mut k1 = vec![0.0; n];
        problem
            .rhs(t0, y0, &mut k1)
            .map_err(|source| SolverError::Problem { t: t0, source })?;
        check_finite(t0, &k1)?;
        let z = || vec![0.0; n];
        let mut s = Dopri5Stepper {
            problem,
            opts: *self,
            tol,
            t: t0,
            y: y0.to_vec(),
            k1,
            k: [z(), z(), z(), z(), z(), z()],
            y_new: z(),
            err: z(),
            h: 0.0,
            err_old: 1e-4,
            t_prev: t0,
            h_last: 0.0,
            cont: [z(), z(), z(), z(), z()],
            y_stage6: z(),
            stiffness: StiffnessTest::default(),
            horizon: f64::INFINITY,
            pace: Pace::default(),
            stats: Stats {
                rhs_evals: 1,
                ..Stats::default()
            },
        };
        s.h = s.initial_step()?;
        Ok(s)
    }
}

impl<P: Problem> Dopri5Stepper<P> {
    /// h |lambda| of the attempted step: |f(y) - f(y6)| / |y - y6| with y the
    /// solution and y6 the sixth stage's state, both at t + h.
    fn h_lambda(&self, h: f64) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..self.y_new.len() {
            num += (self.k[5][i] - self.k[4][i]).powi(2);
            den += (self.y_new[i] - self.y_stage6[i]).powi(2);
        }
        if den > 0.0 {
            h * (num / den).sqrt()
        } else {
            0.0
        }
    }

    /// The run cannot reach its horizon: the stiffness test fires and, at the current
    /// step, the horizon lies beyond what is left of the budget or more than
    /// [`STIFF_STEPS_AHEAD`] steps ahead; or, at the recent mean step, it lies far
    /// beyond the budget ([`OUT_OF_REACH_MARGIN`]).
    fn out_of_reach(&self) -> Option<SolverError> {
        if !self.horizon.is_finite() {
            return None;
        }
        let left = self.steps_left();
        if self.stiffness.firings >= STIFF_FIRINGS
            && self.steps_to_go(self.h) > left.min(STIFF_STEPS_AHEAD)
        {
            return Some(self.stiff_error());
        }
        let mean_h = self.pace.mean_h?;
        let ahead = self.steps_to_go(mean_h);
        let far = ahead > OUT_OF_REACH_MARGIN * left;
        (far || self.pace.beyond >= OUT_OF_REACH_WINDOWS).then_some(SolverError::EndOutOfReach {
            t: self.t,
            mean_h,
            ahead,
            max_steps: self.opts.max_steps,
        })
    }

    /// Steps of the budget not yet taken.
    fn steps_left(&self) -> f64 {
        self.opts.max_steps.saturating_sub(self.stats.steps) as f64
    }

    /// Steps from here to the horizon at the step `h`.
    fn steps_to_go(&self, h: f64) -> f64 {
        (self.horizon - self.t) / h
    }

    fn stiff_error(&self) -> SolverError {
        SolverError::Stiff {
            t: self.t,
            h: self.h_last,
            max_steps: self.opts.max_steps,
            method: "dopri5",
        }
    }

    /// The step budget is spent: say whether stiffness is why.
    fn out_of_steps(&self) -> SolverError {
        let max_steps = self.opts.max_steps;
        if self.stiffness.stiff {
            self.stiff_error()
        } else {
            SolverError::TooManySteps {
                t: self.t,
                max_steps,
            }
        }
    }

    /// Evaluate f at `t` and the trial state in `self.y_new` into stage `which`.
    fn eval(&mut self, t: f64, which: usize) -> Result<(), SolverError> {
        self.stats.rhs_evals += 1;
        let t_reached = self.t;
        self.problem
            .rhs(t, &self.y_new, &mut self.k[which])
            .map_err(|source| SolverError::Problem {
                t: t_reached,
                source,
            })
    }

    /// Hairer's starting step (Solving ODEs I, II.4): an explicit Euler probe for the
    /// second derivative, with the step chosen so the local error is about 0.01.
    fn initial_step(&mut self) -> Result<f64, SolverError> {
        if let Some(h) = self.opts.fixed_step {
            return Ok(h);
        }
        if let Some(h) = self.opts.h0 {
            return Ok(h.min(self.opts.h_max));
        }
        let n = self.y.len();
        let tol = self.tol;
        let sc = move |i: usize, y: &[f64]| tol.atol + tol.rtol * y[i].abs();
        let rms = |v: &dyn Fn(usize) -> f64| {
            if n == 0 {
                0.0
            } else {
                ((0..n).map(|i| v(i).powi(2)).sum::<f64>() / n as f64).sqrt()
            }
        };
        let d0 = rms(&|i| self.y[i] / sc(i, &self.y));
        let d1 = rms(&|i| self.k1[i] / sc(i, &self.y));
        let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        h0 = h0.min(self.opts.h_max);
        for i in 0..n {
            self.y_new[i] = self.y[i] + h0 * self.k1[i];
        }
        self.eval(self.t + h0, 0)?;
        let d2 = rms(&|i| (self.k[0][i] - self.k1[i]) / sc(i, &self.y)) / h0;
        let dm = d1.max(d2);
        let h1 = if dm <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / dm).powf(0.2)
        };
        Ok((100.0 * h0).min(h1).min(self.opts.h_max))
    }

    /// Stages 2 to 7 for step `h`, the fifth-order solution in `y_new`, stage 7 (=
    /// f(t + h, y_new)) in `k[5]`, and the error estimate in `err`.
    fn attempt(&mut self, h: f64) -> Result<(), SolverError> {
        let t = self.t;
        let n = self.y.len();
        let y = &self.y;
        let k1 = &self.k1;
        for i in 0..n {
            self.y_new[i] = y[i] + h * A21 * k1[i];
        }
        self.eval(t + C2 * h, 0)?;
        let (y, k1, k) = (&self.y, &self.k1, &self.k);
        for i in 0..n {
            self.y_new[i] = y[i] + h * (A31 * k1[i] + A32 * k[0][i]);
        }
        self.eval(t + C3 * h, 1)?;
        let (y, k1, k) = (&self.y, &self.k1, &self.k);
        for i in 0..n {
            self.y_new[i] = y[i] + h * (A41 * k1[i] + A42 * k[0][i] + A43 * k[1][i]);
        }
        self.eval(t + C4 * h, 2)?;
        let (y, k1, k) = (&self.y, &self.k1, &self.k);
        for i in 0..n {
            self.y_new[i] =
                y[i] + h * (A51 * k1[i] + A52 * k[0][i] + A53 * k[1][i] + A54 * k[2][i]);
        }
        self.eval(t + C5 * h, 3)?;
        let (y, k1, k) = (&self.y, &self.k1, &self.k);
        for i in 0..n {
            self.y_new[i] = y[i]
                + h * (A61 * k1[i] + A62 * k[0][i] + A63 * k[1][i] + A64 * k[2][i] + A65 * k[3][i]);
        }
        self.eval(t + h, 4)?;
        self.y_stage6.copy_from_slice(&self.y_new);
        let (y, k1, k) = (&self.y, &self.k1, &self.k);
        for i in 0..n {
            self.y_new[i] =
                y[i] + h * (B1 * k1[i] + B3 * k[1][i] + B4 * k[2][i] + B5 * k[3][i] + B6 * k[4][i]);
        }
        self.eval(t + h, 5)?;
        let (k1, k) = (&self.k1, &self.k);
        for i in 0..n {
            self.err[i] = h
                * (E1 * k1[i]
                    + E3 * k[1][i]
                    + E4 * k[2][i]
                    + E5 * k[3][i]
                    + E6 * k[4][i]
                    + E7 * k[5][i]);
        }
        Ok(())
    }

    /// Accept the attempted step of size `h`, landing on `t_new`.
    fn accept(&mut self, h: f64, t_new: f64) {
        let n = self.y.len();
        let (k1, k) = (&self.k1, &self.k);
        for i in 0..n {
            let dy = self.y_new[i] - self.y[i];
            let bspl = h * k1[i] - dy;
            self.cont[0][i] = self.y[i];
            self.cont[1][i] = dy;
            self.cont[2][i] = bspl;
            self.cont[3][i] = dy - h * k[5][i] - bspl;
            self.cont[4][i] = h
                * (D1 * k1[i]
                    + D3 * k[1][i]
                    + D4 * k[2][i]
                    + D5 * k[3][i]
                    + D6 * k[4][i]
                    + D7 * k[5][i]);
        }
        std::mem::swap(&mut self.y, &mut self.y_new);
        std::mem::swap(&mut self.k1, &mut self.k[5]);
        self.t_prev = self.t;
        self.h_last = t_new - self.t;
        self.t = t_new;
        self.stats.steps += 1;
        if self.pace.accepted(self.h_last) {
            let beyond = self
                .pace
                .mean_h
                .is_some_and(|h| self.steps_to_go(h) > self.steps_left());
            self.pace.beyond = if beyond { self.pace.beyond + 1 } else { 0 };
        }
    }
}

impl<P: Problem> Stepper<P> for Dopri5Stepper<P> {
    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64] {
        &self.y
    }
    fn yp(&self) -> &[f64] {
        &self.k1
    }

    fn step(&mut self, t_limit: f64) -> Result<f64, SolverError> {
        check_stop(self.t, t_limit)?;
        let remaining = t_limit - self.t;
        if remaining <= STOP_SLACK * self.t.abs().max(1.0) {
            return Ok(self.t);
        }
        let mut rejected_last = false;
        let mut nonfinite = 0;
        loop {
            if self.stats.steps >= self.opts.max_steps {
                return Err(self.out_of_steps());
            }
            if let Some(e) = self.out_of_reach() {
                return Err(e);
            }
            let mut h = self.h.min(self.opts.h_max);
            let last = h >= remaining * (1.0 - STOP_SLACK);
            if last {
                h = remaining;
            }
            if h <= 10.0 * f64::EPSILON * self.t.abs().max(1.0) {
                return Err(SolverError::StepSizeUnderflow { t: self.t, h });
            }
            self.attempt(h)?;
            let t_new = if last { t_limit } else { self.t + h };
            if self.y_new.iter().chain(&self.k[5]).any(|v| !v.is_finite()) {
                nonfinite += 1;
                if self.opts.fixed_step.is_some() || nonfinite > MAX_NONFINITE_RETRIES {
                    let component = self.y_new.iter().position(|v| !v.is_finite()).unwrap_or(0);
                    return Err(SolverError::NonFinite {
                        t: self.t,
                        component,
                    });
                }
                self.stats.rejected_steps += 1;
                self.h = 0.25 * h;
                rejected_last = true;
                continue;
            }
            if self.opts.fixed_step.is_some() {
                self.accept(h, t_new);
                return Ok(self.t);
            }
            let err = weighted_rms_norm(&self.tol, &self.err, &self.y, &self.y_new);
            if err <= 1.0 {
                let mut fac =
                    self.opts.safety * err.max(1e-300).powf(-ALPHA) * self.err_old.powf(BETA);
                fac = fac.clamp(FAC_MIN, FAC_MAX);
                if rejected_last {
                    fac = fac.min(1.0);
                }
                self.err_old = err.max(1e-4);
                if self.stiffness.due(self.stats.steps) {
                    self.stiffness.update(self.h_lambda(h));
                }
                // Keep the controller's proposal even when the step was cut for a stop.
                self.h = if last { self.h.max(h * fac) } else { h * fac };
                self.accept(h, t_new);
                return Ok(self.t);
            }
            self.stats.rejected_steps += 1;
            rejected_last = true;
            self.h = h * (self.opts.safety * err.powf(-ALPHA)).max(FAC_MIN);
        }
    }

    fn advance_to(&mut self, t_stop: f64) -> Result<(), SolverError> {
        check_stop(self.t, t_stop)?;
        while self.t < t_stop {
            let before = self.t;
            self.step(t_stop)?;
            if self.t == before {
                self.t = t_stop;
            }
        }
        Ok(())
    }

    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), SolverError> {
        check_in_step(self.t_prev, self.t, t)?;
        let s = (t - self.t_prev) / self.h_last;
        let s1 = 1.0 - s;
        let c = &self.cont;
        for i in 0..y.len() {
            y[i] = c[0][i] + s * (c[1][i] + s1 * (c[2][i] + s * (c[3][i] + s1 * c[4][i])));
        }
        Ok(())
    }

    fn restart(&mut self) -> Result<(), SolverError> {
        let t = self.t;
        self.stats.rhs_evals += 1;
        self.stats.restarts += 1;
        self.problem
            .rhs(t, &self.y, &mut self.k1)
            .map_err(|source| SolverError::Problem { t, source })?;
        check_finite(t, &self.k1)?;
        self.t_prev = t;
        self.err_old = 1e-4;
        self.h = self.initial_step()?;
        Ok(())
    }

    fn set_state(&mut self, y: &[f64]) -> Result<(), SolverError> {
        replace_state(self.t, &mut self.y, y)?;
        self.restart()
    }

    fn set_horizon(&mut self, t_end: f64) {
        self.horizon = t_end;
    }

    /// The first stage of the next step (FSAL) from the new inputs; the step size
    /// and the controller's memory stay.
    fn inputs_changed(&mut self) -> Result<(), SolverError> {
        let t = self.t;
        self.stats.rhs_evals += 1;
        self.problem
            .rhs(t, &self.y, &mut self.k1)
            .map_err(|source| SolverError::Problem { t, source })?;
        check_finite(t, &self.k1)?;
        self.t_prev = t;
        Ok(())
    }

    fn rewind(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        check_time("t", t)?;
        replace_state(t, &mut self.y, y)?;
        self.t = t;
        self.inputs_changed()
    }

    fn reset(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        check_time("t", t)?;
        self.t = t;
        self.t_prev = t;
        self.set_state(y)
    }

    fn stats(&self) -> Stats {
        self.stats
    }
    fn problem(&self) -> &P {
        &self.problem
    }
    fn problem_mut(&mut self) -> &mut P {
        &mut self.problem
    }
}
