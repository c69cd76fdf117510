//! Checked [`Tolerances`] and the weighted RMS norm of error estimates.
use crate::SolverError;

/// Relative and absolute error tolerances, checked on construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance (> 0).
    pub rtol: f64,
    /// Absolute tolerance (> 0).
    pub atol: f64,
}

impl Tolerances {
    /// Checked tolerances: both must be finite and positive, and `rtol` at least
    /// 100 machine epsilons so the error test can be met.
    pub fn new(rtol: f64, atol: f64) -> Result<Self, SolverError> {
        if !(rtol.is_finite() && rtol >= 100.0 * f64::EPSILON) {
            return Err(SolverError::invalid(
                "rtol",
                rtol,
                "a finite number >= 2.2e-14 (100 machine epsilons)",
            ));
        }
        if !(atol.is_finite() && atol > 0.0) {
            return Err(SolverError::invalid("atol", atol, "a finite number > 0"));
        }
        Ok(Self { rtol, atol })
    }
}

/// Weighted RMS norm of an error estimate `e` with weights from the states `y0`,
/// `y1` at the start and end of the step: `sqrt(mean((e_i / (atol + rtol max(|y0_i|,
/// |y1_i|)))^2))`, as in Hairer, Norsett & Wanner, Solving ODEs I, II.4.
pub fn weighted_rms_norm(tol: &Tolerances, e: &[f64], y0: &[f64], y1: &[f64]) -> f64 {
    if e.is_empty() {
        return 0.0;
    }
    let mut s = 0.0;
    for i in 0..e.len() {
        let sc = tol.atol + tol.rtol * y0[i].abs().max(y1[i].abs());
        let r = e[i] / sc;
        s += r * r;
    }
    (s / e.len() as f64).sqrt()
}
