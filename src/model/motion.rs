//! Prescribed motions of the root (fuselage or ground) body: a translation along one
//! global axis (`heave`, `table`), or a general rigid motion (`rigid`): a translation
//! of a centre point and a rotation about it by yaw, pitch and roll angles, each a
//! scalar function of time.
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use serde::{Deserialize, Serialize};

use super::ModelError;

/// A scalar function of time with two continuous derivatives where it is smooth, for
/// the components of a rigid motion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Signal {
    /// `s(t) = 0`.
    #[default]
    Zero,
    /// `s(t) = offset + amplitude sin(omega t + phase)`.
    Sine {
        /// Amplitude (m or rad).
        amplitude: f64,
        /// Circular frequency (rad/s, >= 0).
        omega: f64,
        /// Phase (rad).
        #[serde(default)]
        phase: f64,
        /// Constant offset (m or rad).
        #[serde(default)]
        offset: f64,
    },
    /// `s(t) = rate t`: a constant velocity or angular rate.
    Ramp {
        /// Rate (m/s or rad/s).
        rate: f64,
    },
    /// A time table `(t_i, s_i)`, C1 cubic Hermite with finite-difference slopes;
    /// constant outside the table.
    Table {
        /// Times (s), strictly increasing.
        t: Vec<f64>,
        /// Values (m or rad).
        s: Vec<f64>,
    },
}

impl Signal {
    /// Check the parameters; `field` names the signal in errors.
    pub fn validate(&self, field: &str) -> Result<(), ModelError> {
        match self {
            Signal::Zero => Ok(()),
            Signal::Sine {
                amplitude,
                omega,
                phase,
                offset,
            } => sine_check(field, &[amplitude, omega, phase, offset], *omega),
            Signal::Ramp { rate } => finite(field, "rate", *rate),
            Signal::Table { t, s } => table_check(field, t, s, 2),
        }
    }

    /// Times where the second derivative jumps: a table's knots (C1 spline).
    pub fn breaks(&self) -> Vec<f64> {
        match self {
            Signal::Table { t, .. } => t.clone(),
            _ => Vec::new(),
        }
    }

    /// A few words for `wingdyn check`.
    pub fn describe(&self) -> String {
        match self {
            Signal::Zero => "held".into(),
            Signal::Sine {
                amplitude, omega, ..
            } => format!(
                "sine {amplitude} at {:.4} Hz",
                omega / (2.0 * std::f64::consts::PI)
            ),
            Signal::Ramp { rate } => format!("ramp {rate}/s"),
            Signal::Table { t, .. } => format!("table of {} points", t.len()),
        }
    }

    /// Value, first and second derivative at `t`.
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        match self {
            Signal::Zero => (0.0, 0.0, 0.0),
            Signal::Sine {
                amplitude,
                omega,
                phase,
                offset,
            } => {
                let (s, c) = (omega * t + phase).sin_cos();
                (
                    offset + amplitude * s,
                    amplitude * omega * c,
                    -amplitude * omega * omega * s,
                )
            }
            Signal::Ramp { rate } => (rate * t, *rate, 0.0),
            Signal::Table { t: ts, s } => table(ts, s, t),
        }
    }
}

/// A prescribed motion of the root body (case section `[motion]`). One per model, so
/// the size of the `rigid` variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Motion {
    /// No motion: the root is clamped.
    #[default]
    Fixed,
    /// Vertical: `s(t) = amplitude sin(omega t + phase)` (m, rad/s, rad).
    Heave {
        /// Amplitude (m).
        amplitude: f64,
        /// Circular frequency (rad/s).
        omega: f64,
        /// Phase (rad).
        #[serde(default)]
        phase: f64,
    },
    /// Vertical: a time table `(t_i, s_i)` interpolated by a C1 cubic Hermite spline
    /// with finite-difference slopes; constant outside the table.
    Table {
        /// Times (s), strictly increasing.
        t: Vec<f64>,
        /// Displacements (m).
        s: Vec<f64>,
    },
    /// A general rigid motion: the material point at `center` (reference position)
    /// moves to `center + (x, y, z)(t)` and the body turns about it by
    /// `Rz(yaw) Ry(pitch) Rx(roll)` (angles about the global axes, applied roll
    /// first). Every component defaults to zero.
    Rigid {
        /// Centre of rotation in the reference configuration (m).
        #[serde(default)]
        center: [f64; 3],
        /// Translation along x (m).
        #[serde(default)]
        x: Signal,
        /// Translation along y (m).
        #[serde(default)]
        y: Signal,
        /// Translation along z (m).
        #[serde(default)]
        z: Signal,
        /// Roll angle about x (rad).
        #[serde(default)]
        roll: Signal,
        /// Pitch angle about y (rad).
        #[serde(default)]
        pitch: Signal,
        /// Yaw angle about z (rad).
        #[serde(default)]
        yaw: Signal,
    },
}

/// The field names of a rigid motion's components, in declaration order.
const COMPONENTS: [&str; 6] = ["x", "y", "z", "roll", "pitch", "yaw"];

/// The root's pose at one time: a material point at reference position `x_ref` is at
/// `c + rot (x_ref - center)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootPose {
    /// Reference position of the centre.
    pub center: Vector3<f64>,
    /// Current position of the centre.
    pub c: Vector3<f64>,
    /// Rotation from the reference configuration.
    pub rot: Matrix3<f64>,
    /// Velocity of the centre.
    pub v: Vector3<f64>,
    /// Angular velocity.
    pub w: Vector3<f64>,
    /// Acceleration of the centre.
    pub a: Vector3<f64>,
    /// Angular acceleration.
    pub alpha: Vector3<f64>,
}

impl RootPose {
    /// The identity pose (a clamped root).
    pub fn identity() -> Self {
        Self {
            center: Vector3::zeros(),
            c: Vector3::zeros(),
            rot: Matrix3::identity(),
            v: Vector3::zeros(),
            w: Vector3::zeros(),
            a: Vector3::zeros(),
            alpha: Vector3::zeros(),
        }
    }

    /// Position, velocity and acceleration of the material point at `x_ref`.
    pub fn point(&self, x_ref: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let d = self.rot * (x_ref - self.center);
        let wd = self.w.cross(&d);
        (
            self.c + d,
            self.v + wd,
            self.a + self.alpha.cross(&d) + self.w.cross(&wd),
        )
    }

    /// Value, rate and second rate of the material direction at `x_ref`.
    pub fn dir(&self, x_ref: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let d = self.rot * x_ref;
        let wd = self.w.cross(&d);
        (d, wd, self.alpha.cross(&d) + self.w.cross(&wd))
    }
}

fn finite(field: &str, name: &str, v: f64) -> Result<(), ModelError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ModelError::invalid(
            format!("{field}.{name}"),
            v,
            "a finite number",
        ))
    }
}

fn sine_check(field: &str, values: &[&f64], omega: f64) -> Result<(), ModelError> {
    for (name, v) in ["amplitude", "omega", "phase", "offset"].iter().zip(values) {
        finite(field, name, **v)?;
    }
    if omega < 0.0 {
        return Err(ModelError::invalid(
            format!("{field}.omega"),
            omega,
            ">= 0 rad/s",
        ));
    }
    Ok(())
}

/// Check a time table `(t_i, s_i)`: at least `min_len` points, as many values as
/// times, finite, strictly increasing times; `field` names it in errors.
pub(crate) fn table_check(
    field: &str,
    t: &[f64],
    s: &[f64],
    min_len: usize,
) -> Result<(), ModelError> {
    if t.len() != s.len() || t.len() < min_len {
        return Err(ModelError::invalid(
            format!("{field}.t"),
            format!("{} times and {} values", t.len(), s.len()),
            format!("at least {min_len} time(s), as many as values"),
        ));
    }
    if t.windows(2).any(|w| w[1] <= w[0] || w[1].is_nan())
        || t.iter().chain(s).any(|v| !v.is_finite())
    {
        return Err(ModelError::invalid(
            format!("{field}.t"),
            format!("{t:?}"),
            "finite, strictly increasing times and finite values",
        ));
    }
    Ok(())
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
            } => sine_check(field, &[amplitude, omega, phase, &0.0], *omega),
            Motion::Table { t, s } => table_check(field, t, s, 2),
            Motion::Rigid {
                center,
                x,
                y,
                z,
                roll,
                pitch,
                yaw,
            } => {
                for (k, c) in center.iter().enumerate() {
                    finite(field, &format!("center[{k}]"), *c)?;
                }
                for (name, s) in COMPONENTS.iter().zip([x, y, z, roll, pitch, yaw]) {
                    s.validate(&format!("{field}.{name}"))?;
                }
                Ok(())
            }
        }
    }

    /// One line for `wingdyn check`.
    pub fn describe(&self) -> String {
        match self {
            Motion::Fixed => "fixed".into(),
            Motion::Heave {
                amplitude, omega, ..
            } => format!(
                "vertical heave {amplitude} m at {:.4} Hz",
                omega / (2.0 * std::f64::consts::PI)
            ),
            Motion::Table { t, .. } => format!("vertical table of {} points", t.len()),
            Motion::Rigid {
                center,
                x,
                y,
                z,
                roll,
                pitch,
                yaw,
            } => {
                let parts: Vec<String> = COMPONENTS
                    .iter()
                    .zip([x, y, z, roll, pitch, yaw])
                    .filter(|(_, s)| **s != Signal::Zero)
                    .map(|(name, s)| format!("{name} {}", s.describe()))
                    .collect();
                format!("rigid about {center:?}: {}", parts.join(", "))
            }
        }
    }

    /// Times where the motion's acceleration jumps: the knots of its tables.
    pub fn breaks(&self) -> Vec<f64> {
        match self {
            Motion::Table { t, .. } => t.clone(),
            Motion::Rigid {
                x,
                y,
                z,
                roll,
                pitch,
                yaw,
                ..
            } => [x, y, z, roll, pitch, yaw]
                .iter()
                .flat_map(|s| s.breaks())
                .collect(),
            _ => Vec::new(),
        }
    }

    /// Whether the root stays clamped.
    pub fn is_fixed(&self) -> bool {
        matches!(self, Motion::Fixed)
    }

    /// The pose at `t`; `axis` (0 x, 1 y, 2 z) is the direction of the one-axis kinds.
    pub fn pose(&self, axis: usize, t: f64) -> RootPose {
        let mut p = RootPose::identity();
        let along = |s: (f64, f64, f64)| {
            let e = Vector3::ith(axis.min(2), 1.0);
            (e * s.0, e * s.1, e * s.2)
        };
        match self {
            Motion::Fixed => {}
            Motion::Heave {
                amplitude,
                omega,
                phase,
            } => {
                let s = Signal::Sine {
                    amplitude: *amplitude,
                    omega: *omega,
                    phase: *phase,
                    offset: 0.0,
                };
                (p.c, p.v, p.a) = along(s.eval(t));
            }
            Motion::Table { t: ts, s } => (p.c, p.v, p.a) = along(table(ts, s, t)),
            Motion::Rigid {
                center,
                x,
                y,
                z,
                roll,
                pitch,
                yaw,
            } => {
                p.center = Vector3::from(*center);
                for (k, s) in [x, y, z].iter().enumerate() {
                    let (v, vd, vdd) = s.eval(t);
                    p.c[k] = p.center[k] + v;
                    p.v[k] = vd;
                    p.a[k] = vdd;
                }
                // Successive rotations about the axes carried by the body: z, then
                // the turned y, then the twice-turned x (= Rz Ry Rx about fixed axes).
                for (k, s) in [(2, yaw), (1, pitch), (0, roll)] {
                    let (ang, rate, acc) = s.eval(t);
                    let a_ref = Vector3::ith(k, 1.0);
                    let e = p.rot * a_ref;
                    p.alpha += p.w.cross(&e) * rate + e * acc;
                    p.w += e * rate;
                    p.rot *= Rotation3::from_axis_angle(&Unit::new_unchecked(a_ref), ang).matrix();
                }
            }
        }
        p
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

#[cfg(test)]
mod tests {
    use super::*;

    fn rigid() -> Motion {
        let sine = |amplitude, omega, phase| Signal::Sine {
            amplitude,
            omega,
            phase,
            offset: 0.1,
        };
        Motion::Rigid {
            center: [0.3, -0.2, 1.0],
            x: sine(0.2, 3.0, 0.1),
            y: Signal::Ramp { rate: 0.4 },
            z: Signal::Table {
                t: vec![0.0, 0.5, 1.0, 2.0],
                s: vec![0.0, 0.1, -0.05, 0.2],
            },
            roll: sine(0.3, 2.0, 0.4),
            pitch: sine(0.5, 1.5, -0.3),
            yaw: sine(0.7, 2.5, 1.0),
        }
    }

    /// The rotation is Rz(yaw) Ry(pitch) Rx(roll) about the global axes.
    #[test]
    fn rotation_is_yaw_pitch_roll() {
        let p = rigid().pose(2, 0.37);
        let (r, pi, y) = (
            rigid_angle(0, 0.37),
            rigid_angle(1, 0.37),
            rigid_angle(2, 0.37),
        );
        let expect = Rotation3::from_axis_angle(&Vector3::z_axis(), y)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), pi)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), r);
        assert!((p.rot - expect.matrix()).norm() < 1e-15);
    }

    fn rigid_angle(k: usize, t: f64) -> f64 {
        let Motion::Rigid {
            roll, pitch, yaw, ..
        } = rigid()
        else {
            unreachable!()
        };
        [roll, pitch, yaw][k].eval(t).0
    }

    /// Velocities and accelerations are the time derivatives of the positions:
    /// central differences with h = 1e-5 s are accurate to about h^2 |x'''| ~ 1e-9;
    /// the second difference of positions uses h = 1e-3 s (truncation
    /// h^2 |x''''| / 12 ~ 1e-5, rounding eps |x| / h^2 ~ 1e-9).
    #[test]
    fn pose_rates_are_time_derivatives() {
        let m = rigid();
        let x_ref = Vector3::new(1.0, 2.0, -0.5);
        let h = 1e-5;
        for &t in &[0.2, 0.7, 1.3] {
            let (p0, pm, pp) = (m.pose(2, t), m.pose(2, t - h), m.pose(2, t + h));
            // Angular velocity: (R(t+h) - R(t-h)) / 2h = [w]x R.
            let rd = (pp.rot - pm.rot) / (2.0 * h);
            let wx = rd * p0.rot.transpose();
            let w = Vector3::new(wx[(2, 1)], wx[(0, 2)], wx[(1, 0)]);
            assert!((w - p0.w).norm() < 1e-8, "w at {t}: {w} vs {}", p0.w);
            assert!(((pp.w - pm.w) / (2.0 * h) - p0.alpha).norm() < 1e-8);
            for f in [RootPose::point, RootPose::dir] {
                let (x, v, a) = f(&p0, &x_ref);
                let (xm, vm, _) = f(&pm, &x_ref);
                let (xp, vp, _) = f(&pp, &x_ref);
                assert!(((xp - xm) / (2.0 * h) - v).norm() < 1e-8);
                assert!(((vp - vm) / (2.0 * h) - a).norm() < 1e-8);
                let (h2, pm2, pp2) = (1e-3, m.pose(2, t - 1e-3), m.pose(2, t + 1e-3));
                let (xm2, xp2) = (f(&pm2, &x_ref).0, f(&pp2, &x_ref).0);
                assert!(((xp2 - 2.0 * x + xm2) / (h2 * h2) - a).norm() < 1e-4);
            }
        }
        // The centre's reference point follows the translation.
        let p = m.pose(2, 0.0);
        let (c, _, _) = p.point(&Vector3::new(0.3, -0.2, 1.0));
        assert!((c - p.c).norm() < 1e-15);
    }

    #[test]
    fn rigid_components_are_validated() {
        let mut m = rigid();
        if let Motion::Rigid { pitch, .. } = &mut m {
            *pitch = Signal::Table {
                t: vec![0.0, 0.0],
                s: vec![0.0, 1.0],
            };
        }
        let e = m.validate("motion").unwrap_err().to_string();
        assert!(e.contains("motion.pitch.t"), "{e}");
        assert!(rigid().validate("motion").is_ok());
    }
}
