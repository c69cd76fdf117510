//! Force elements: point-to-point spring-dampers and loads given as functions of
//! time (point forces and joint torques).
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{ModelError, SlotSum};

/// A dimensionless factor as a function of time, multiplying a load.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum TimeFn {
    /// `f(t) = value`.
    Constant {
        /// Value.
        value: f64,
    },
    /// `f(t) = amplitude sin(2 pi frequency t + phase)`.
    Sine {
        /// Amplitude.
        amplitude: f64,
        /// Frequency (Hz, >= 0).
        frequency: f64,
        /// Phase (rad).
        #[serde(default)]
        phase: f64,
    },
    /// `f(t) = before` for `t < time`, `after` from `time` on.
    Step {
        /// Switching time (s).
        time: f64,
        /// Value before (default 0).
        #[serde(default)]
        before: f64,
        /// Value from `time` on (default 1).
        #[serde(default = "one")]
        after: f64,
    },
    /// A half-sine pulse of peak 1 from `time` to `time + duration`, 0 elsewhere:
    /// `f(t) = sin(pi (t - time) / duration)`.
    Pulse {
        /// Start (s).
        time: f64,
        /// Duration (s, > 0).
        duration: f64,
    },
    /// A half-sine pulse of unit area (1 s) from `time` to `time + duration`:
    /// `f(t) = pi / (2 duration) sin(pi (t - time) / duration)`, so that the load's
    /// value is its impulse (N s, or N m s on a joint).
    Impulse {
        /// Start (s).
        time: f64,
        /// Duration (s, > 0).
        duration: f64,
    },
    /// Piecewise-linear interpolation of `(t_i, value_i)`; constant outside.
    Table {
        /// Times (s), strictly increasing.
        t: Vec<f64>,
        /// Values.
        value: Vec<f64>,
    },
}

fn one() -> f64 {
    1.0
}

/// `sin(pi (t - start) / duration)` on `[start, start + duration)`, 0 elsewhere.
fn half_sine(t: f64, start: f64, duration: f64) -> f64 {
    let u = (t - start) / duration;
    if (0.0..1.0).contains(&u) {
        (std::f64::consts::PI * u).sin()
    } else {
        0.0
    }
}

impl Default for TimeFn {
    fn default() -> Self {
        Self::Constant { value: 1.0 }
    }
}

impl TimeFn {
    /// Check the parameters; `field` names the function in errors.
    pub fn validate(&self, field: &str) -> Result<(), ModelError> {
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(ModelError::invalid(
                    format!("{field}.{name}"),
                    v,
                    "a finite number",
                ))
            }
        };
        match self {
            Self::Constant { value } => finite("value", *value),
            Self::Sine {
                amplitude,
                frequency,
                phase,
            } => {
                finite("amplitude", *amplitude)?;
                finite("phase", *phase)?;
                if !(frequency.is_finite() && *frequency >= 0.0) {
                    return Err(ModelError::invalid(
                        format!("{field}.frequency"),
                        frequency,
                        "a finite frequency >= 0 Hz",
                    ));
                }
                Ok(())
            }
            Self::Step {
                time,
                before,
                after,
            } => {
                finite("time", *time)?;
                finite("before", *before)?;
                finite("after", *after)
            }
            Self::Pulse { time, duration } | Self::Impulse { time, duration } => {
                finite("time", *time)?;
                if !(duration.is_finite() && *duration > 0.0) {
                    return Err(ModelError::invalid(
                        format!("{field}.duration"),
                        duration,
                        "a finite duration > 0 s",
                    ));
                }
                Ok(())
            }
            Self::Table { t, value } => super::motion::table_check(field, t, value, 1),
        }
    }

    /// Times where the function or its slope jumps: a step's switching time, a
    /// pulse's start and end, a table's knots.
    pub fn breaks(&self) -> Vec<f64> {
        match self {
            Self::Step { time, .. } => vec![*time],
            Self::Pulse { time, duration } | Self::Impulse { time, duration } => {
                vec![*time, time + duration]
            }
            Self::Table { t, .. } => t.clone(),
            _ => Vec::new(),
        }
    }

    /// Value at `t`.
    pub fn eval(&self, t: f64) -> f64 {
        match self {
            Self::Constant { value } => *value,
            Self::Sine {
                amplitude,
                frequency,
                phase,
            } => amplitude * (2.0 * std::f64::consts::PI * frequency * t + phase).sin(),
            Self::Step {
                time,
                before,
                after,
            } => {
                if t < *time {
                    *before
                } else {
                    *after
                }
            }
            Self::Pulse { time, duration } => half_sine(t, *time, *duration),
            Self::Impulse { time, duration } => {
                std::f64::consts::FRAC_PI_2 / duration * half_sine(t, *time, *duration)
            }
            Self::Table { t: ts, value } => {
                let n = ts.len();
                if n == 0 {
                    return 0.0;
                }
                if t <= ts[0] {
                    return value[0];
                }
                if t >= ts[n - 1] {
                    return value[n - 1];
                }
                let i = ts.partition_point(|&x| x <= t) - 1;
                let u = (t - ts[i]) / (ts[i + 1] - ts[i]);
                value[i] + u * (value[i + 1] - value[i])
            }
        }
    }
}

/// A linear spring-damper between two material points: force along the line,
/// tension `f = k (L - L0) + c L'`, generalized force `-f (dL/dq)^T`, energy
/// `1/2 k (L - L0)^2`, dissipated power `c L'^2`.
#[derive(Debug, Clone)]
pub struct Spring {
    /// Name for output and messages.
    pub name: String,
    /// First end point.
    pub a: SlotSum,
    /// Second end point.
    pub b: SlotSum,
    /// Stiffness (N/m).
    pub stiffness: f64,
    /// Damping (N s/m).
    pub damping: f64,
    /// Rest length (m).
    pub rest_length: f64,
}

impl Spring {
    fn gap(&self, x: &[f64]) -> Vector3<f64> {
        self.b.eval(x) - self.a.eval(x)
    }
    /// Length and its rate.
    pub fn length_rate(&self, q: &[f64], qd: &[f64]) -> (f64, f64) {
        let d = self.gap(q);
        let l = d.norm();
        if l == 0.0 {
            return (0.0, 0.0);
        }
        (l, d.dot(&self.gap(qd)) / l)
    }
    /// Add the generalized force into `out`.
    pub fn add_force(&self, q: &[f64], qd: &[f64], out: &mut [f64]) {
        let d = self.gap(q);
        let l = d.norm();
        if l == 0.0 {
            return;
        }
        let e = d / l;
        let rate = if self.damping != 0.0 {
            e.dot(&self.gap(qd))
        } else {
            0.0
        };
        let f = self.stiffness * (l - self.rest_length) + self.damping * rate;
        self.b.add_grad(&e, -f, out);
        self.a.add_grad(&e, f, out);
    }
    /// Strain energy (J).
    pub fn energy(&self, q: &[f64]) -> f64 {
        let l = self.gap(q).norm();
        0.5 * self.stiffness * (l - self.rest_length).powi(2)
    }
    /// Dissipated power (W).
    pub fn power(&self, q: &[f64], qd: &[f64]) -> f64 {
        self.damping * self.length_rate(q, qd).1.powi(2)
    }
}

/// What a time-dependent load acts on.
#[derive(Debug, Clone)]
pub enum LoadTarget {
    /// A force (N, global axes) at a material point.
    Force {
        /// The point.
        point: SlotSum,
        /// Force at `f(t) = 1` (N).
        force: Vector3<f64>,
    },
    /// A torque (N m) or force (N, prismatic) on degree of freedom `dof` of a joint:
    /// generalized force `tau f(t) d theta / dq`.
    JointTorque {
        /// Joint index.
        joint: usize,
        /// Degree of freedom within the joint.
        dof: usize,
        /// Torque at `f(t) = 1`.
        torque: f64,
    },
}

/// A load `f(t) * target`.
#[derive(Debug, Clone)]
pub struct Load {
    /// Name for messages.
    pub name: String,
    /// What it acts on.
    pub target: LoadTarget,
    /// The time function.
    pub time: TimeFn,
}
