//! Prescribed motions of the root (fuselage) body.
use serde::{Deserialize, Serialize};

use super::ModelError;

/// A prescribed translation of the root body along one global axis, added to its
/// reference position: `z(t) = z0 + s(t)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Motion {
    /// No motion: the root is clamped.
    #[default]
    Fixed,
    /// `s(t) = amplitude sin(omega t + phase)` (m, rad/s, rad).
    Heave {
        /// Amplitude (m).
        amplitude: f64,
        /// Circular frequency (rad/s).
        omega: f64,
        /// Phase (rad).
        #[serde(default)]
        phase: f64,
    },
    /// A time table `(t_i, s_i)` interpolated by a C1 cubic Hermite spline with
    /// finite-difference slopes; constant outside the table.
    Table {
        /// Times (s), strictly increasing.
        t: Vec<f64>,
        /// Displacements (m).
        s: Vec<f64>,
    },
}

impl Motion {
    /// Check the motion's parameters; `field` names it in errors.
    pub fn validate(&self, field: &str) -> Result<(), ModelError> {
        match self {
            Motion::Fixed => Ok(()),
            Motion::Heave {
                amplitude,
                omega,
                phase,
            } => {
                for (name, v) in [("amplitude", amplitude), ("omega", omega), ("phase", phase)] {
                    if !v.is_finite() {
                        return Err(ModelError::invalid(
                            format!("{field}.{name}"),
                            v,
                            "a finite number",
                        ));
                    }
                }
                if *omega < 0.0 {
                    return Err(ModelError::invalid(
                        format!("{field}.omega"),
                        omega,
                        ">= 0 rad/s",
                    ));
                }
                Ok(())
            }
            Motion::Table { t, s } => {
                if t.len() != s.len() || t.len() < 2 {
                    return Err(ModelError::invalid(
                        format!("{field}.t"),
                        format!("{} times and {} values", t.len(), s.len()),
                        "at least two times, as many as values",
                    ));
                }
                if t.windows(2).any(|w| w[1] <= w[0] || w[1].is_nan())
                    || t.iter().chain(s).any(|v| !v.is_finite())
                {
                    return Err(ModelError::invalid(
                        format!("{field}.t"),
                        format!("{t:?}"),
                        "finite, strictly increasing times",
                    ));
                }
                Ok(())
            }
        }
    }

    /// Displacement, velocity and acceleration at `t`.
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        match self {
            Motion::Fixed => (0.0, 0.0, 0.0),
            Motion::Heave {
                amplitude,
                omega,
                phase,
            } => {
                let a = omega * t + phase;
                (
                    amplitude * a.sin(),
                    amplitude * omega * a.cos(),
                    -amplitude * omega * omega * a.sin(),
                )
            }
            Motion::Table { t: ts, s } => table(ts, s, t),
        }
    }
}

fn table(ts: &[f64], s: &[f64], t: f64) -> (f64, f64, f64) {
    let n = ts.len();
    if t <= ts[0] {
        return (s[0], 0.0, 0.0);
    }
    if t >= ts[n - 1] {
        return (s[n - 1], 0.0, 0.0);
    }
    let i = ts.partition_point(|&x| x <= t) - 1;
    let slope = |k: usize| {
        if k == 0 || k == n - 1 {
            0.0
        } else {
            (s[k + 1] - s[k - 1]) / (ts[k + 1] - ts[k - 1])
        }
    };
    let h = ts[i + 1] - ts[i];
    let u = (t - ts[i]) / h;
    let (p0, p1, m0, m1) = (s[i], s[i + 1], slope(i) * h, slope(i + 1) * h);
    let h00 = 2.0 * u.powi(3) - 3.0 * u * u + 1.0;
    let h10 = u.powi(3) - 2.0 * u * u + u;
    let h01 = -2.0 * u.powi(3) + 3.0 * u * u;
    let h11 = u.powi(3) - u * u;
    let d00 = 6.0 * u * u - 6.0 * u;
    let d10 = 3.0 * u * u - 4.0 * u + 1.0;
    let d11 = 3.0 * u * u - 2.0 * u;
    let dd00 = 12.0 * u - 6.0;
    let dd10 = 6.0 * u - 4.0;
    let dd11 = 6.0 * u - 2.0;
    (
        h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1,
        (d00 * p0 + d10 * m0 - d00 * p1 + d11 * m1) / h,
        (dd00 * p0 + dd10 * m0 - dd00 * p1 + dd11 * m1) / (h * h),
    )
}
