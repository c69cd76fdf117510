//! Generalized-alpha for first-order systems `y' = f(t, y)` (Jansen,
//! Whiting & Hulbert, "A generalized-alpha method for integrating the filtered
//! Navier-Stokes equations with a stabilized finite element method", Comput.
//! Methods Appl. Mech. Engrg. 190, 2000): implicit, second order, unconditionally
//! stable on linear problems, with a fixed or adaptive step ([`super::control`]) and a
//! controllable damping of the frequencies the step cannot resolve. For a structure whose highest modes are far
//! above the frequencies of interest (a wing chain's torsion modes at kilohertz), it
//! takes the step the physics asks for, where an explicit method takes the step the
//! highest mode asks for.
//!
//! With the method's rate `v_n` (`v_0 = f(t_0, y_0)`), a step of size `h` solves
//! for `dv = v_n+1 - v_n`
//!
//! ```text
//! v_n + a_m dv = f(t_n + a_f h, y_n + a_f (h v_n + gamma h dv))
//! y_n+1 = y_n + h v_n + gamma h dv
//! a_m = (3 - rho) / (2 (1 + rho)),  a_f = 1 / (1 + rho),  gamma = 1/2 + a_m - a_f
//! ```
//!
//! `rho` (rho_infinity, in [0, 1]) is the spectral radius at infinite `omega h`: 1
//! keeps every frequency (the trapezoidal rule), 0 annihilates the unresolved ones in
//! one step. The equations are solved by Newton's method with the Jacobian of `f`
//! (the problem's, finite differences by default) kept over steps while the
//! iterations converge fast, and refreshed when they do not.
use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::Mat;
use wingdyn_solver::{
    check_finite, check_in_step, check_initial, check_stop, check_time, replace_state, Problem,
    SolverError, Stats, Stepper,
};

use super::control::StepControl;
use super::{
    matrix_serves, take_step, GeneralizedAlpha, StepParts, NEWTON_ATOL, NEWTON_MAX, NEWTON_RTOL,
    SLOW_RATE,
};
use crate::hermite;

/// The method's coefficients.
#[derive(Debug, Clone, Copy)]
struct Coefficients {
    alpha_m: f64,
    alpha_f: f64,
    gamma: f64,
}

impl Coefficients {
    fn new(rho: f64) -> Self {
        let alpha_m = 0.5 * (3.0 - rho) / (1.0 + rho);
        let alpha_f = 1.0 / (1.0 + rho);
        Self {
            alpha_m,
            alpha_f,
            gamma: 0.5 + alpha_m - alpha_f,
        }
    }

    /// The constant `C` of the local error `C h^3 q'''` of the coordinates of a
    /// second-order system: the method's rate lags the true one by `delta h`,
    /// `delta = a_f - a_m`, and by a term in `h^2` that enters `q_n+1` with `h`; the
    /// expansion of the step on `y' = lambda y` to `h^4` gives `C = 1/12 + delta
    /// (1/2 - a_f)`, from 1/12 at rho_inf = 1 (the trapezoidal rule) to 1/3 at
    /// rho_inf = 0 ([`super::control`]).
    fn error_constant(&self) -> f64 {
        1.0 / 12.0 + (self.alpha_f - self.alpha_m) * (0.5 - self.alpha_f)
    }
}

/// A running first-order generalized-alpha integration.
pub struct FirstOrderStepper<P> {
    problem: P,
    control: StepControl,
    /// The coordinates `q` of `y = [q, v, ...]` whose error an adaptive step tests.
    coordinates: usize,
    c: Coefficients,
    max_steps: usize,
    t: f64,
    y: Vec<f64>,
    /// The method's rate `v_n`.
    v: Vec<f64>,
    t_prev: f64,
    y_prev: Vec<f64>,
    v_prev: Vec<f64>,
    /// Jacobian of `f` and the factorized iteration matrix with the step it was built for.
    jac: Mat<f64>,
    lu: Option<(f64, PartialPivLu<f64>)>,
    /// Whether `jac` must be evaluated again before the next step.
    stale: bool,
    stage: Vec<f64>,
    f: Vec<f64>,
    /// `(t, y, v)` where the inputs last changed: a [`Stepper::rewind`] there takes
    /// the method's rate back as well.
    mark: Option<(f64, Vec<f64>, Vec<f64>)>,
    stats: Stats,
}

impl<P: Problem> FirstOrderStepper<P> {
    /// Start at `(t0, y0)` with the method's rate `f(t0, y0)`; `dt` and `rho_inf` are
    /// checked by the caller.
    pub(super) fn new(
        mut problem: P,
        method: &GeneralizedAlpha,
        t0: f64,
        y0: &[f64],
    ) -> Result<Self, SolverError> {
        let n = problem.dim();
        check_initial(t0, y0, n)?;
        let mut v = vec![0.0; n];
        problem
            .rhs(t0, y0, &mut v)
            .map_err(|source| SolverError::Problem { t: t0, source })?;
        check_finite(t0, &v)?;
        let c = Coefficients::new(method.rho_inf);
        let mut control = StepControl::new(method.step, c.error_constant());
        let coordinates = match problem.second_order_coordinates() {
            Some(nq) if 2 * nq <= n => nq,
            _ if control.is_adaptive() => {
                return Err(SolverError::UnsupportedForm {
                    method: "generalized-alpha",
                    form: "an ODE that does not declare second-order coordinates".into(),
                    hint: "the adaptive step estimates the error of the coordinates q of \
                           y = [q, q', ...] (Problem::second_order_coordinates); give this \
                           problem a fixed step"
                        .into(),
                })
            }
            _ => 0,
        };
        control.guess_first(
            &y0[..coordinates],
            &y0[coordinates..2 * coordinates],
            &v[coordinates..2 * coordinates],
        );
        Ok(Self {
            problem,
            control,
            coordinates,
            c,
            max_steps: method.max_steps,
            t: t0,
            y: y0.to_vec(),
            v,
            t_prev: t0,
            y_prev: y0.to_vec(),
            v_prev: vec![0.0; n],
            jac: Mat::zeros(n, n),
            lu: None,
            stale: true,
            stage: vec![0.0; n],
            f: vec![0.0; n],
            mark: None,
            stats: Stats {
                rhs_evals: 1,
                ..Stats::default()
            },
        })
    }

    /// Evaluate the Jacobian of `f` at the current state.
    fn refresh_jacobian(&mut self) -> Result<(), SolverError> {
        let t = self.t;
        self.problem
            .rhs_jacobian(t, &self.y, &mut self.jac)
            .map_err(|source| SolverError::Problem { t, source })?;
        self.stats.jacobian_evals += 1;
        self.stale = false;
        self.lu = None;
        Ok(())
    }

    /// The factorized iteration matrix `a_m I - a_f gamma h J` for the step `h`.
    fn iteration_matrix(&mut self, h: f64) -> Result<(), SolverError> {
        if self
            .lu
            .as_ref()
            .is_some_and(|(hl, _)| matrix_serves(*hl, h))
        {
            return Ok(());
        }
        let n = self.y.len();
        let (am, s) = (self.c.alpha_m, self.c.alpha_f * self.c.gamma * h);
        let m = Mat::from_fn(n, n, |i, j| {
            f64::from(u8::from(i == j)) * am - s * self.jac[(i, j)]
        });
        self.lu = Some((h, m.partial_piv_lu()));
        Ok(())
    }

    /// Solve the step of size `h` for `dv`; `Ok(None)` when Newton does not converge
    /// with the current Jacobian.
    fn solve_step(&mut self, h: f64) -> Result<Option<Vec<f64>>, SolverError> {
        self.iteration_matrix(h)?;
        let n = self.y.len();
        let Coefficients {
            alpha_m,
            alpha_f,
            gamma,
        } = self.c;
        let (rtol, atol) = self.control.newton_weights((NEWTON_RTOL, NEWTON_ATOL));
        let mut dv = vec![0.0; n];
        let mut last_norm = f64::INFINITY;
        for it in 0..NEWTON_MAX {
            for (i, d) in dv.iter().enumerate() {
                self.stage[i] = self.y[i] + alpha_f * h * (self.v[i] + gamma * d);
            }
            let ts = self.t + alpha_f * h;
            self.stats.rhs_evals += 1;
            self.problem
                .rhs(ts, &self.stage, &mut self.f)
                .map_err(|source| SolverError::Problem { t: self.t, source })?;
            let mut r = Mat::from_fn(n, 1, |i, _| self.f[i] - self.v[i] - alpha_m * dv[i]);
            let Some((_, lu)) = self.lu.as_ref() else {
                return Ok(None);
            };
            lu.solve_in_place(r.as_mut());
            self.stats.linear_solves += 1;
            self.stats.nonlinear_iterations += 1;
            let mut sum = 0.0;
            for i in 0..n {
                dv[i] += r[(i, 0)];
                let w = atol + rtol * self.y[i].abs();
                sum += (gamma * h * r[(i, 0)] / w).powi(2);
            }
            let norm = (sum / n.max(1) as f64).sqrt();
            if !norm.is_finite() {
                return Ok(None);
            }
            if it > 0 && norm > SLOW_RATE * last_norm {
                self.stale = true;
            }
            if norm <= 1.0 {
                return Ok(Some(dv));
            }
            last_norm = norm;
        }
        Ok(None)
    }
}

impl<P: Problem> StepParts for FirstOrderStepper<P> {
    const WHAT: &'static str = "generalized-alpha";
    fn time(&self) -> f64 {
        self.t
    }
    fn stats_mut(&mut self) -> &mut Stats {
        &mut self.stats
    }
    fn control_mut(&mut self) -> &mut StepControl {
        &mut self.control
    }
    fn max_steps(&self) -> usize {
        self.max_steps
    }
    fn jacobian_stale(&self) -> bool {
        self.stale
    }
    fn refresh_jacobian(&mut self) -> Result<(), SolverError> {
        FirstOrderStepper::refresh_jacobian(self)
    }
    fn solve_step(&mut self, h: f64) -> Result<Option<Vec<f64>>, SolverError> {
        FirstOrderStepper::solve_step(self, h)
    }
    /// The coordinates' estimate from the change of the rates of their rates.
    fn error_norm(&mut self, h: f64, dv: &[f64]) -> f64 {
        if !self.control.is_adaptive() {
            return 0.0;
        }
        let nq = self.coordinates;
        let gamma = self.c.gamma;
        let q1: Vec<f64> = (0..nq)
            .map(|i| self.y[i] + h * (self.v[i] + gamma * dv[i]))
            .collect();
        let a0 = &self.v[nq..2 * nq];
        let a1: Vec<f64> = a0.iter().zip(&dv[nq..2 * nq]).map(|(a, d)| a + d).collect();
        self.control.error(h, &self.y[..nq], &q1, a0, &a1)
    }
    fn accept(&mut self, h: f64, t_new: f64, dv: &[f64]) -> Result<(), SolverError> {
        let gamma = self.c.gamma;
        std::mem::swap(&mut self.y_prev, &mut self.y);
        std::mem::swap(&mut self.v_prev, &mut self.v);
        for (i, d) in dv.iter().enumerate() {
            self.y[i] = self.y_prev[i] + h * (self.v_prev[i] + gamma * d);
            self.v[i] = self.v_prev[i] + d;
        }
        check_finite(t_new, &self.y)?;
        self.t_prev = self.t;
        self.t = t_new;
        Ok(())
    }
}

impl<P: Problem> Stepper<P> for FirstOrderStepper<P> {
    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64] {
        &self.y
    }
    fn yp(&self) -> &[f64] {
        &self.v
    }

    /// An adaptive step is not cut for an output: its cubic Hermite interpolant is of
    /// the steps' order. A fixed step lands on outputs that are multiples of it.
    fn interpolates_outputs(&self) -> bool {
        self.control.is_adaptive()
    }

    fn step(&mut self, t_limit: f64) -> Result<f64, SolverError> {
        take_step(self, t_limit)
    }

    fn advance_to(&mut self, t_stop: f64) -> Result<(), SolverError> {
        check_stop(self.t, t_stop)?;
        while self.t < t_stop {
            let before = self.t;
            self.step(t_stop)?;
            if self.t == before {
                // Within round-off of the stop: land on it exactly.
                self.t = t_stop;
            }
        }
        Ok(())
    }

    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), SolverError> {
        check_in_step(self.t_prev, self.t, t)?;
        hermite(
            self.t_prev,
            self.t,
            &self.y_prev,
            &self.v_prev,
            &self.y,
            &self.v,
            t,
            y,
        );
        Ok(())
    }

    /// The rate restarts from `f(t, y)`; the Jacobian is kept (it is refreshed when
    /// Newton slows down).
    fn restart(&mut self) -> Result<(), SolverError> {
        self.stats.rhs_evals += 1;
        self.stats.restarts += 1;
        self.control.restart();
        let t = self.t;
        self.problem
            .rhs(t, &self.y, &mut self.v)
            .map_err(|source| SolverError::Problem { t, source })?;
        check_finite(t, &self.v)?;
        self.t_prev = t;
        Ok(())
    }

    fn set_state(&mut self, y: &[f64]) -> Result<(), SolverError> {
        replace_state(self.t, &mut self.y, y)?;
        self.restart()
    }

    /// A new run from `(t, y)`: the rate and the controller's step start again.
    fn reset(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        check_time("t", t)?;
        self.t = t;
        self.t_prev = t;
        self.set_state(y)?;
        let nq = self.coordinates;
        self.control.forget();
        self.control
            .guess_first(&self.y[..nq], &self.y[nq..2 * nq], &self.v[nq..2 * nq]);
        Ok(())
    }

    /// The method's rate `v` carries on: the next step evaluates `f` with the new
    /// inputs at its stage, and a rate reset to `f(t, y)` at every aero step would
    /// change the method. The state is marked for [`Stepper::rewind`].
    fn inputs_changed(&mut self) -> Result<(), SolverError> {
        self.mark = Some((self.t, self.y.clone(), self.v.clone()));
        Ok(())
    }

    /// Back to the marked state with its rate; elsewhere a [`Stepper::reset`].
    fn rewind(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        match &self.mark {
            Some((tm, ym, vm)) if *tm == t && ym.as_slice() == y => {
                self.t = t;
                self.t_prev = t;
                self.y.copy_from_slice(ym);
                self.v.copy_from_slice(vm);
                self.control.restart();
                Ok(())
            }
            _ => self.reset(t, y),
        }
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
