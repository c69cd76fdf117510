//! Classic fourth-order Runge-Kutta with a fixed step, cut to land on stop times, and
//! cubic Hermite dense output.
use wingdyn_solver::{
    check_finite, check_in_step, check_initial, check_stop, check_time, replace_state, Form,
    Method, Problem, SolverError, Stats, Stepper,
};

use crate::{check_explicit, hermite, next_fixed_step};

/// Classic fourth-order Runge-Kutta with a fixed step `dt`; a step is shortened only
/// to land exactly on a stop time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rk4 {
    /// Step size (s, > 0).
    pub dt: f64,
    /// Largest number of steps before [`SolverError::TooManySteps`].
    pub max_steps: usize,
}

impl Rk4 {
    /// RK4 with step `dt` and a budget of ten million steps.
    pub fn new(dt: f64) -> Self {
        Self {
            dt,
            max_steps: 10_000_000,
        }
    }
}

/// A running [`Rk4`] integration.
pub struct Rk4Stepper<P> {
    problem: P,
    dt: f64,
    max_steps: usize,
    t: f64,
    y: Vec<f64>,
    /// f(t, y): the first stage of the next step.
    f: Vec<f64>,
    t_prev: f64,
    y_prev: Vec<f64>,
    f_prev: Vec<f64>,
    k: [Vec<f64>; 3],
    tmp: Vec<f64>,
    stats: Stats,
}

impl Method for Rk4 {
    type Stepper<P: Problem> = Rk4Stepper<P>;

    fn name(&self) -> &'static str {
        "rk4"
    }

    fn check_form(&self, form: Form) -> Result<(), SolverError> {
        check_explicit("rk4", form)
    }

    fn init<P: Problem>(
        &self,
        mut problem: P,
        t0: f64,
        y0: &[f64],
    ) -> Result<Rk4Stepper<P>, SolverError> {
        self.check_form(problem.form())?;
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(SolverError::invalid("dt", self.dt, "a finite step > 0 s"));
        }
        let n = problem.dim();
        check_initial(t0, y0, n)?;
        let mut f = vec![0.0; n];
        problem
            .rhs(t0, y0, &mut f)
            .map_err(|source| SolverError::Problem { t: t0, source })?;
        check_finite(t0, &f)?;
        Ok(Rk4Stepper {
            problem,
            dt: self.dt,
            max_steps: self.max_steps,
            t: t0,
            y: y0.to_vec(),
            f,
            t_prev: t0,
            y_prev: y0.to_vec(),
            f_prev: vec![0.0; n],
            k: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            tmp: vec![0.0; n],
            stats: Stats {
                rhs_evals: 1,
                ..Stats::default()
            },
        })
    }
}

impl<P: Problem> Rk4Stepper<P> {
    fn eval(&mut self, t: f64, which: usize) -> Result<(), SolverError> {
        self.stats.rhs_evals += 1;
        let t_reached = self.t;
        self.problem
            .rhs(t, &self.tmp, &mut self.k[which])
            .map_err(|source| SolverError::Problem {
                t: t_reached,
                source,
            })
    }
}

impl<P: Problem> Stepper<P> for Rk4Stepper<P> {
    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64] {
        &self.y
    }
    fn yp(&self) -> &[f64] {
        &self.f
    }

    fn step(&mut self, t_limit: f64) -> Result<f64, SolverError> {
        check_stop(self.t, t_limit)?;
        if self.stats.steps >= self.max_steps {
            return Err(SolverError::TooManySteps {
                t: self.t,
                max_steps: self.max_steps,
            });
        }
        let Some((h, last)) = next_fixed_step(self.t, t_limit, self.dt) else {
            return Ok(self.t);
        };
        let t = self.t;
        let n = self.y.len();
        // k1 = self.f
        for i in 0..n {
            self.tmp[i] = self.y[i] + 0.5 * h * self.f[i];
        }
        self.eval(t + 0.5 * h, 0)?;
        for i in 0..n {
            self.tmp[i] = self.y[i] + 0.5 * h * self.k[0][i];
        }
        self.eval(t + 0.5 * h, 1)?;
        for i in 0..n {
            self.tmp[i] = self.y[i] + h * self.k[1][i];
        }
        self.eval(t + h, 2)?;
        for i in 0..n {
            self.tmp[i] = self.y[i]
                + h / 6.0 * (self.f[i] + 2.0 * self.k[0][i] + 2.0 * self.k[1][i] + self.k[2][i]);
        }
        let t_new = if last { t_limit } else { t + h };
        check_finite(t, &self.tmp)?;
        std::mem::swap(&mut self.y_prev, &mut self.y);
        std::mem::swap(&mut self.f_prev, &mut self.f);
        self.y.copy_from_slice(&self.tmp);
        self.t_prev = t;
        self.t = t_new;
        self.stats.rhs_evals += 1;
        self.problem
            .rhs(t_new, &self.y, &mut self.f)
            .map_err(|source| SolverError::Problem { t: t_new, source })?;
        check_finite(t_new, &self.f)?;
        self.stats.steps += 1;
        Ok(t_new)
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
            &self.f_prev,
            &self.y,
            &self.f,
            t,
            y,
        );
        Ok(())
    }

    fn restart(&mut self) -> Result<(), SolverError> {
        self.stats.rhs_evals += 1;
        self.stats.restarts += 1;
        let t = self.t;
        self.problem
            .rhs(t, &self.y, &mut self.f)
            .map_err(|source| SolverError::Problem { t, source })?;
        check_finite(t, &self.f)?;
        self.t_prev = t;
        Ok(())
    }

    fn set_state(&mut self, y: &[f64]) -> Result<(), SolverError> {
        replace_state(self.t, &mut self.y, y)?;
        self.restart()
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
