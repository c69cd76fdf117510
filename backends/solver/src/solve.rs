//! [`solve`]: `init` plus a loop over output times, giving a [`Solution`].
use crate::{Method, Problem, SolverError, Stats, Stepper};

/// The result of [`solve`]: states at the requested output times.
#[derive(Debug, Clone)]
pub struct Solution {
    /// Output times.
    pub t: Vec<f64>,
    /// State at each output time.
    pub y: Vec<Vec<f64>>,
    /// Work counters.
    pub stats: Stats,
}

/// Integrate `problem` from `(t0, y0)` and record the state at each of `t_out`
/// (ascending, all `>= t0`). With `dense = true` output times inside a step are
/// filled by the method's continuous extension instead of cutting the step there.
///
/// # Example
/// ```no_run
/// # fn demo<M: wingdyn_solver::Method, P: wingdyn_solver::Problem>(m: &M, p: P) {
/// let sol = wingdyn_solver::solve(m, p, 0.0, &[1.0], &[0.5, 1.0], true).unwrap();
/// # }
/// ```
pub fn solve<M: Method, P: Problem>(
    method: &M,
    problem: P,
    t0: f64,
    y0: &[f64],
    t_out: &[f64],
    dense: bool,
) -> Result<Solution, SolverError> {
    check_output_times(t0, t_out)?;
    let mut stepper = method.init(problem, t0, y0)?;
    let mut sol = Solution {
        t: Vec::with_capacity(t_out.len()),
        y: Vec::with_capacity(t_out.len()),
        stats: Stats::default(),
    };
    let t_end = t_out.last().copied().unwrap_or(t0);
    let mut buf = vec![0.0; y0.len()];
    for &t in t_out {
        if dense {
            while stepper.t() < t {
                stepper.step(t_end)?;
            }
            if stepper.t() == t {
                buf.copy_from_slice(stepper.y());
            } else {
                stepper.interpolate(t, &mut buf)?;
            }
        } else {
            stepper.advance_to(t)?;
            buf.copy_from_slice(stepper.y());
        }
        sol.t.push(t);
        sol.y.push(buf.clone());
    }
    sol.stats = stepper.stats();
    Ok(sol)
}

fn check_output_times(t0: f64, t_out: &[f64]) -> Result<(), SolverError> {
    let mut prev = t0;
    for (i, &t) in t_out.iter().enumerate() {
        if !t.is_finite() || t < prev {
            return Err(SolverError::invalid(
                "t_out",
                format!("t_out[{i}] = {t}"),
                format!("finite, ascending output times >= t0 = {t0}"),
            ));
        }
        prev = t;
    }
    Ok(())
}
