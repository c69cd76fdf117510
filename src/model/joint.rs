//! Joints between bodies in natural coordinates: each kind is a set of constraint
//! rows on material points and directions of the two bodies (all linear or bilinear
//! in `q`, so `Phi_q` and `gamma` are exact), plus one coordinate function per
//! degree of freedom for springs, torques and output.
//!
//! | kind | rows | dof | coordinates |
//! | --- | --- | --- | --- |
//! | weld | `P_B - P_A = 0` (3), `x_A.y_B = x_A.z_B = y_A.z_B = 0` (3) | 0 | |
//! | spherical | `P_B - P_A = 0` (3) | 3 | Cardan angles about `x` (parent), `y`, `z` (child) |
//! | revolute | `P_B - P_A = 0` (3), `e_A.w1_B = e_A.w2_B = 0` (2) | 1 | angle about `e` |
//! | universal | `P_B - P_A = 0` (3), `u_A.v_B = 0` (1) | 2 | angles about `u` (parent), `v` (child) |
//! | prismatic | `(P_B - P_A).w1_A = (P_B - P_A).w2_A = 0` (2), `e_A.w1_B = e_A.w2_B = 0`, `w1_A.w2_B = 0` (3) | 1 | slide along `e` |
//!
//! `w1`, `w2` are material directions normal to the axis `e` in the reference
//! configuration; `x, y, z` the material directions of the global axes there.
use nalgebra::Vector3;

use super::{Bilinear, Body, JointAngle, Linear, ModelError, SlotSum};

/// The kind of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rigid connection (0 dof).
    Weld,
    /// Shared point (3 rotations).
    Spherical,
    /// Shared point and axis (1 rotation).
    Revolute,
    /// Shared point, perpendicular axes (2 rotations).
    Universal,
    /// Sliding along an axis without rotation (1 translation).
    Prismatic,
}

impl JointKind {
    /// Degrees of freedom the joint leaves.
    pub fn dof(self) -> usize {
        match self {
            Self::Weld => 0,
            Self::Revolute | Self::Prismatic => 1,
            Self::Universal => 2,
            Self::Spherical => 3,
        }
    }
    /// Name in case files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Weld => "weld",
            Self::Spherical => "spherical",
            Self::Revolute => "revolute",
            Self::Universal => "universal",
            Self::Prismatic => "prismatic",
        }
    }
}

/// A joint coordinate as a function of `q`.
#[derive(Debug, Clone, PartialEq)]
pub enum JointCoord {
    /// A rotation angle (revolute, universal).
    Angle(JointAngle),
    /// A slide `s = (P_B - P_A) . e_A` (prismatic; m).
    Slide {
        /// `P_B - P_A`.
        gap: SlotSum,
        /// The axis, fixed in the parent.
        axis: SlotSum,
    },
    /// Cardan angle `index` (0, 1, 2) of a spherical joint from the relative rotation
    /// `m = R_A^T R_B = Rx(theta1) Ry(theta2) Rz(theta3)`, `m_ij = p_i . c_j` with
    /// `p_i`, `c_j` the parent's and child's material directions of the global axes:
    /// `theta1 = atan2(-m_12, m_22)`, `theta2 = asin(m_02)`, `theta3 = atan2(-m_01, m_00)`
    /// (0-based). Singular at `theta2 = +-90 deg`, where `theta1` and `theta3` turn
    /// about the same axis.
    Cardan {
        /// Material directions of the global x, y, z axes in the parent.
        parent: [SlotSum; 3],
        /// The same in the child.
        child: [SlotSum; 3],
        /// Which angle.
        index: usize,
    },
}

/// A Cardan angle as a function of dot products of material directions: `atan2(-(a .
/// b), c . d)` for the first and third angles, `asin(a . b)` for the second.
pub(crate) enum CardanForm<'a> {
    /// `atan2(-(a . b), c . d)`.
    Atan2([&'a SlotSum; 4]),
    /// `asin(a . b)`.
    Asin([&'a SlotSum; 2]),
}

/// Angle `index` of `m = P^T C` (see [`JointCoord::Cardan`]).
pub(crate) fn cardan<'a>(p: &'a [SlotSum; 3], c: &'a [SlotSum; 3], index: usize) -> CardanForm<'a> {
    match index {
        0 => CardanForm::Atan2([&p[1], &c[2], &p[2], &c[2]]),
        1 => CardanForm::Asin([&p[0], &c[2]]),
        _ => CardanForm::Atan2([&p[0], &c[1], &p[0], &c[0]]),
    }
}

impl CardanForm<'_> {
    fn value(&self, q: &[f64]) -> f64 {
        match self {
            Self::Atan2([a, b, c, d]) => {
                (-a.eval(q).dot(&b.eval(q))).atan2(c.eval(q).dot(&d.eval(q)))
            }
            Self::Asin([a, b]) => a.eval(q).dot(&b.eval(q)).clamp(-1.0, 1.0).asin(),
        }
    }

    /// `(d value / dq) q'`: `(x y' - y x') / (x^2 + y^2)` or `z' / sqrt(1 - z^2)`.
    fn rate(&self, q: &[f64], qd: &[f64]) -> f64 {
        let dot_rate =
            |a: &SlotSum, b: &SlotSum| a.eval(qd).dot(&b.eval(q)) + a.eval(q).dot(&b.eval(qd));
        match self {
            Self::Atan2([a, b, c, d]) => {
                let (y, x) = (-a.eval(q).dot(&b.eval(q)), c.eval(q).dot(&d.eval(q)));
                let (yd, xd) = (-dot_rate(a, b), dot_rate(c, d));
                (x * yd - y * xd) / (x * x + y * y)
            }
            Self::Asin([a, b]) => {
                let z = a.eval(q).dot(&b.eval(q));
                dot_rate(a, b) / (1.0 - z * z).max(f64::MIN_POSITIVE).sqrt()
            }
        }
    }

    fn value_and_add_grad(
        &self,
        q: &[f64],
        weight: impl FnOnce(f64) -> f64,
        out: &mut [f64],
    ) -> f64 {
        match self {
            Self::Atan2([a, b, c, d]) => {
                let (av, bv, cv, dv) = (a.eval(q), b.eval(q), c.eval(q), d.eval(q));
                let (y, x) = (-av.dot(&bv), cv.dot(&dv));
                let theta = y.atan2(x);
                let w = weight(theta) / (x * x + y * y);
                // d theta = (x dy - y dx) / r^2, dy = -(b . da + a . db), dx = d . dc + c . dd.
                a.add_grad(&bv, -x * w, out);
                b.add_grad(&av, -x * w, out);
                c.add_grad(&dv, -y * w, out);
                d.add_grad(&cv, -y * w, out);
                theta
            }
            Self::Asin([a, b]) => {
                let (av, bv) = (a.eval(q), b.eval(q));
                let z = av.dot(&bv).clamp(-1.0, 1.0);
                let theta = z.asin();
                let w = weight(theta) / (1.0 - z * z).max(f64::MIN_POSITIVE).sqrt();
                a.add_grad(&bv, w, out);
                b.add_grad(&av, w, out);
                theta
            }
        }
    }
}

impl JointCoord {
    /// Value at `q` (rad or m).
    pub fn value(&self, q: &[f64]) -> f64 {
        match self {
            Self::Angle(a) => a.value(q),
            Self::Slide { gap, axis } => gap.eval(q).dot(&axis.eval(q)),
            Self::Cardan {
                parent,
                child,
                index,
            } => cardan(parent, child, *index).value(q),
        }
    }
    /// Rate `(d value / dq) q'`.
    pub fn rate(&self, q: &[f64], qd: &[f64]) -> f64 {
        match self {
            Self::Angle(a) => a.rate(q, qd),
            Self::Slide { gap, axis } => {
                gap.eval(qd).dot(&axis.eval(q)) + gap.eval(q).dot(&axis.eval(qd))
            }
            Self::Cardan {
                parent,
                child,
                index,
            } => cardan(parent, child, *index).rate(q, qd),
        }
    }
    /// Add `w d value / dq` into `out`.
    pub fn add_grad(&self, q: &[f64], w: f64, out: &mut [f64]) {
        self.value_and_add_grad(q, |_| w, out);
    }
    /// The value, and `weight(value) d value / dq` added into `out`, evaluating the
    /// coordinate's directions once.
    pub fn value_and_add_grad(
        &self,
        q: &[f64],
        weight: impl FnOnce(f64) -> f64,
        out: &mut [f64],
    ) -> f64 {
        match self {
            Self::Angle(a) => a.value_and_add_grad(q, weight, out),
            Self::Slide { gap, axis } => {
                let (g, e) = (gap.eval(q), axis.eval(q));
                let s = g.dot(&e);
                let w = weight(s);
                gap.add_grad(&e, w, out);
                axis.add_grad(&g, w, out);
                s
            }
            Self::Cardan {
                parent,
                child,
                index,
            } => cardan(parent, child, *index).value_and_add_grad(q, weight, out),
        }
    }
}

/// A joint between a parent (a body, the root body, or [`super::ROOT`]) and a child
/// body, with a spring-damper on each degree of freedom:
/// generalized force `-(k (theta - theta_rest) + c theta') d theta / dq`.
#[derive(Debug, Clone)]
pub struct Joint {
    /// Name for output and messages.
    pub name: String,
    /// Kind.
    pub kind: JointKind,
    /// Parent body index, or [`super::ROOT`].
    pub parent: usize,
    /// Child body index.
    pub child: usize,
    /// Joint point in the reference configuration (m).
    pub point: Vector3<f64>,
    /// Reference axes (unit): revolute and prismatic `[e]`, universal `[u, v]` (u
    /// fixed in the parent, v in the child), spherical `[x, y, z]`, weld none.
    pub axes: Vec<Vector3<f64>>,
    /// One coordinate per degree of freedom.
    pub coords: Vec<JointCoord>,
    /// Constraint rows of the joint (bilinear).
    pub bilinear: Vec<Bilinear>,
    /// Constraint rows of the joint (linear, 3 each).
    pub linear: Vec<Linear>,
    /// Spring stiffness per dof (N m/rad or N/m).
    pub stiffness: Vec<f64>,
    /// Damping per dof (N m s/rad or N s/m).
    pub damping: Vec<f64>,
    /// Rest value of each coordinate (rad or m).
    pub rest: Vec<f64>,
}

/// Any unit vector normal to `e`.
fn normal_to(e: &Vector3<f64>) -> Vector3<f64> {
    let t = if e.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    e.cross(&t).normalize()
}

fn check_unit(name: &str, field: &str, e: &Vector3<f64>) -> Result<Vector3<f64>, ModelError> {
    let n = e.norm();
    if !n.is_finite() || (n - 1.0).abs() > 1e-9 {
        return Err(ModelError::invalid(
            format!("joints.{name}.{field}"),
            format!("{e:?} (length {n})"),
            "a unit vector (length 1 within 1e-9)",
        ));
    }
    Ok(*e)
}

/// What a joint builder needs: the two bodies and whether the joint point is a slot
/// they share (then the point rows are implied).
pub struct JointSpec<'a> {
    /// Name.
    pub name: &'a str,
    /// Kind.
    pub kind: JointKind,
    /// Parent body and its index (or [`super::ROOT`] with its frame body).
    pub parent: (usize, &'a Body),
    /// Child body and its index.
    pub child: (usize, &'a Body),
    /// Joint point, reference configuration (m).
    pub point: Vector3<f64>,
    /// Axes (see [`Joint::axes`]; spherical and weld may leave it empty).
    pub axes: Vec<Vector3<f64>>,
    /// The joint point is a slot of both bodies (no point rows).
    pub shared_point: bool,
}

/// Build a joint's rows and coordinates (springs zero; set them afterwards).
pub fn build_joint(s: &JointSpec) -> Result<Joint, ModelError> {
    let (pa, a) = s.parent;
    let (pb, b) = s.child;
    let name = s.name;
    let mut bilinear = Vec::new();
    let mut linear = Vec::new();
    let gap = a
        .material_point(&s.point)
        .scaled(-1.0)
        .plus(&b.material_point(&s.point));
    let point_rows = |linear: &mut Vec<Linear>| {
        if !s.shared_point {
            linear.push(Linear {
                d: gap.clone(),
                c: Vector3::zeros(),
            });
        }
    };
    let zero_row = |x: SlotSum, y: SlotSum| Bilinear { a: x, b: y, c: 0.0 };
    let global = [Vector3::x(), Vector3::y(), Vector3::z()];
    let need = match s.kind {
        JointKind::Revolute | JointKind::Prismatic => 1,
        JointKind::Universal => 2,
        _ => 0,
    };
    if s.axes.len() != need {
        return Err(ModelError::invalid(
            format!("joints.{name}.axis"),
            format!("{} axes", s.axes.len()),
            format!("{need} for a {} joint", s.kind.name()),
        ));
    }
    let mut axes = Vec::new();
    let mut coords = Vec::new();
    match s.kind {
        JointKind::Weld => {
            point_rows(&mut linear);
            let (x, y, z) = (global[0], global[1], global[2]);
            bilinear.push(zero_row(a.material_dir(&x), b.material_dir(&y)));
            bilinear.push(zero_row(a.material_dir(&x), b.material_dir(&z)));
            bilinear.push(zero_row(a.material_dir(&y), b.material_dir(&z)));
        }
        JointKind::Spherical => {
            point_rows(&mut linear);
            axes = global.to_vec();
            let pf = global.map(|g| a.material_dir(&g));
            let cf = global.map(|g| b.material_dir(&g));
            for index in 0..3 {
                coords.push(JointCoord::Cardan {
                    parent: pf.clone(),
                    child: cf.clone(),
                    index,
                });
            }
        }
        JointKind::Revolute => {
            point_rows(&mut linear);
            let e = check_unit(name, "axis", &s.axes[0])?;
            let w1 = normal_to(&e);
            let w2 = e.cross(&w1);
            bilinear.push(zero_row(a.material_dir(&e), b.material_dir(&w1)));
            bilinear.push(zero_row(a.material_dir(&e), b.material_dir(&w2)));
            coords.push(JointCoord::Angle(JointAngle {
                a: a.material_dir(&w1),
                b: b.material_dir(&w1),
                axis: a.material_dir(&e),
            }));
            axes.push(e);
        }
        JointKind::Universal => {
            point_rows(&mut linear);
            let u = check_unit(name, "parent_axis", &s.axes[0])?;
            let v = check_unit(name, "axis", &s.axes[1])?;
            if u.dot(&v).abs() > 1e-9 {
                return Err(ModelError::invalid(
                    format!("joints.{name}"),
                    format!(
                        "axis1 . axis2 = {:.3e} in the reference configuration",
                        u.dot(&v)
                    ),
                    "perpendicular universal-joint axes",
                ));
            }
            bilinear.push(zero_row(a.material_dir(&u), b.material_dir(&v)));
            coords.push(JointCoord::Angle(JointAngle {
                a: a.material_dir(&v),
                b: b.material_dir(&v),
                axis: a.material_dir(&u),
            }));
            coords.push(JointCoord::Angle(JointAngle {
                a: a.material_dir(&u),
                b: b.material_dir(&u),
                axis: b.material_dir(&v),
            }));
            axes = vec![u, v];
        }
        JointKind::Prismatic => {
            let e = check_unit(name, "axis", &s.axes[0])?;
            let w1 = normal_to(&e);
            let w2 = e.cross(&w1);
            bilinear.push(zero_row(gap.clone(), a.material_dir(&w1)));
            bilinear.push(zero_row(gap.clone(), a.material_dir(&w2)));
            bilinear.push(zero_row(a.material_dir(&e), b.material_dir(&w1)));
            bilinear.push(zero_row(a.material_dir(&e), b.material_dir(&w2)));
            bilinear.push(zero_row(a.material_dir(&w1), b.material_dir(&w2)));
            coords.push(JointCoord::Slide {
                gap,
                axis: a.material_dir(&e),
            });
            axes.push(e);
        }
    }
    let d = s.kind.dof();
    Ok(Joint {
        name: name.to_string(),
        kind: s.kind,
        parent: pa,
        child: pb,
        point: s.point,
        axes,
        coords,
        bilinear,
        linear,
        stiffness: vec![0.0; d],
        damping: vec![0.0; d],
        rest: vec![0.0; d],
    })
}
