//! Recursive kinematics of an open tree in joint coordinates (the seed's
//! equations 5-9, for any tree of weld, revolute, prismatic, universal and spherical
//! joints): natural coordinates `q`, velocities `q' = R theta' + s(t)`, the velocity
//! transformation matrix `R`, and the bias acceleration `R' theta' + s'(t)` (the
//! acceleration when `theta'' = 0`).
//!
//! Each body's pose is its rotation `R_b` from the reference configuration and the
//! position of an anchor (its parent joint's point): a material point at `x_ref` is
//! at `c + R_b (x_ref - c_ref)`. A joint composes the parent's pose with
//! `Rot(a1, theta1) Rot(a2, theta2) ...` about its reference axes (rotations) or a
//! slide along its axis (prismatic). A spherical joint uses Cardan angles about x
//! (fixed in the parent), y, z (fixed in the child): singular where
//! `theta2 = +-90 deg` (x and the rotated z align).
use faer::Mat;
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

use crate::model::{JointKind, Model, ModelError, SlotKind, ROOT};

/// Precomputed tree data.
#[derive(Debug, Clone)]
pub struct Tree {
    /// Joints in processing order (parents before children).
    pub(super) order: Vec<usize>,
    /// First joint coordinate of each joint.
    pub(super) offset: Vec<usize>,
    /// Slots of each body.
    pub(super) body_slots: Vec<Vec<usize>>,
    /// Slots each body places: its slots that no body later in `order` holds (a
    /// slot shared by several bodies, such as a joint point, moves with the last).
    pub(super) placed: Vec<Vec<usize>>,
    /// Slots moved by each joint (its child's and all descendants').
    subtree: Vec<Vec<usize>>,
    /// The parent joint of each body (`None` for the root body).
    pub(super) body_joint: Vec<Option<usize>>,
}

/// Output of [`Tree::evaluate`].
#[derive(Debug, Clone)]
pub struct Kinematics {
    /// Natural coordinates.
    pub q: Vec<f64>,
    /// Natural velocities.
    pub qd: Vec<f64>,
    /// Bias acceleration `R' theta' + s'` (natural coordinates).
    pub bias: Vec<f64>,
    /// Velocity transformation `R` (nq x ndof); 0 x 0 for buffers made by
    /// [`Kinematics::poses_only`].
    pub r: Mat<f64>,
    /// Whether [`Tree::evaluate`] fills `r` and `bias` (beyond the root's slots).
    full: bool,
    /// Pose of every body (the root's for the root body).
    pub(super) poses: Vec<Pose>,
    /// Current axis (unit), pivot and whether it is a slide, for every joint
    /// coordinate: the column of `R` for a slot at `x` is `e x (x - p)` for a point
    /// and `e x x` for a vector (rotation), `e` and 0 (slide).
    pub(super) dof_axes: Vec<DofAxis>,
}

/// Axis, pivot and kind of a joint coordinate (see `Kinematics::dof_axes`).
#[derive(Debug, Clone, Copy)]
pub(super) struct DofAxis {
    pub(super) e: Vector3<f64>,
    pub(super) p: Vector3<f64>,
    pub(super) slide: bool,
}

impl Kinematics {
    /// Zeroed buffers for a model.
    pub fn new(model: &Model) -> Self {
        let mut k = Self::poses_only(model);
        k.r = Mat::zeros(model.nq(), model.ndof());
        k.full = true;
        k
    }

    /// Buffers for positions, velocities and body poses (with their bias
    /// accelerations) only: [`Tree::evaluate`] fills neither `r` (0 x 0) nor `bias`
    /// beyond the root's slots.
    pub fn poses_only(model: &Model) -> Self {
        let n = model.nq();
        let zero = Vector3::zeros();
        Self {
            q: vec![0.0; n],
            qd: vec![0.0; n],
            bias: vec![0.0; n],
            r: Mat::zeros(0, 0),
            full: false,
            poses: Vec::with_capacity(model.bodies.len()),
            dof_axes: vec![
                DofAxis {
                    e: zero,
                    p: zero,
                    slide: false
                };
                model.ndof()
            ],
        }
    }
}

fn v3(q: &[f64], s: usize) -> Vector3<f64> {
    Vector3::new(q[3 * s], q[3 * s + 1], q[3 * s + 2])
}
fn put(q: &mut [f64], s: usize, v: &Vector3<f64>) {
    q[3 * s..3 * s + 3].copy_from_slice(v.as_slice());
}

/// A body's pose: a material point at `x_ref` is at `c + rot (x_ref - c_ref)`;
/// `v`, `w` the velocity of the anchor `c` and the angular velocity, `a`, `alpha`
/// their bias accelerations (at `theta'' = 0`).
#[derive(Debug, Clone, Copy)]
pub(super) struct Pose {
    pub(super) c: Vector3<f64>,
    pub(super) c_ref: Vector3<f64>,
    pub(super) rot: Matrix3<f64>,
    pub(super) v: Vector3<f64>,
    pub(super) w: Vector3<f64>,
    pub(super) a: Vector3<f64>,
    pub(super) alpha: Vector3<f64>,
}

impl Pose {
    /// Position, velocity and bias acceleration of the material point at `x_ref`.
    fn point(&self, x_ref: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let d = self.rot * (x_ref - self.c_ref);
        (
            self.c + d,
            self.v + self.w.cross(&d),
            self.a + self.alpha.cross(&d) + self.w.cross(&self.w.cross(&d)),
        )
    }
}

fn loop_error(name: &str, what: String) -> ModelError {
    ModelError::invalid(
        format!("joints.{name}"),
        what,
        "an open tree for the joint-coordinate formulation; closed loops run \
         with the index-1, ggl or index-3 formulations",
    )
}

impl Tree {
    /// Analyse the model's joints as an open tree rooted at the prescribed root.
    /// A body reached twice (a closed loop) is an error naming the formulations
    /// that can run it.
    pub fn new(model: &Model) -> Result<Self, ModelError> {
        if let Some(d) = model.drives.first() {
            return Err(ModelError::invalid(
                format!("drives.{}", d.name),
                "a driven point (a rheonomic constraint on the tree)",
                "no drives for the joint-coordinate formulation; driven points run with \
                 the index-1, ggl or index-3 formulations",
            ));
        }
        let nb = model.bodies.len();
        let is_root = |b: usize| b == ROOT || Some(b) == model.root_body;
        let mut body_joint = vec![None; nb];
        for (j, joint) in model.joints.iter().enumerate() {
            if joint.parent != ROOT && joint.parent >= nb
                || joint.parent == joint.child
                || joint.child >= nb
                || is_root(joint.child)
            {
                return Err(ModelError::invalid(
                    format!("joints.{}.parent", joint.name),
                    joint.parent,
                    "another existing body, or the root, as parent of a body",
                ));
            }
            if body_joint[joint.child].is_some() {
                return Err(loop_error(
                    &joint.name,
                    format!(
                        "body {} has a second parent joint (a closed loop)",
                        model.bodies[joint.child].name
                    ),
                ));
            }
            body_joint[joint.child] = Some(j);
        }
        // Parents before children, breadth first from the root.
        let mut order = Vec::new();
        let mut reached: Vec<bool> = (0..nb).map(&is_root).collect();
        loop {
            let before = order.len();
            for (j, joint) in model.joints.iter().enumerate() {
                if !reached[joint.child] && (is_root(joint.parent) || reached[joint.parent]) {
                    reached[joint.child] = true;
                    order.push(j);
                }
            }
            if order.len() == before {
                break;
            }
        }
        if let Some(j) = (0..model.joints.len()).find(|j| !order.contains(j)) {
            return Err(loop_error(
                &model.joints[j].name,
                "a chain of joints that does not reach the ground (a closed loop)".into(),
            ));
        }
        if let Some(b) = (0..nb).find(|&b| !reached[b]) {
            return Err(ModelError::invalid(
                format!("bodies.{}", model.bodies[b].name),
                "a body connected to no joint",
                "every body joined to the ground through joints for the joint-coordinate \
                 formulation; free bodies run with the index-1, ggl or index-3 formulations",
            ));
        }
        let body_slots: Vec<Vec<usize>> = model.bodies.iter().map(|b| b.all_slots()).collect();
        let mut subtree: Vec<Vec<usize>> = model
            .joints
            .iter()
            .map(|jt| body_slots[jt.child].clone())
            .collect();
        for &j in order.iter().rev() {
            let p = model.joints[j].parent;
            if !is_root(p) {
                if let Some(pj) = body_joint[p] {
                    let add = subtree[j].clone();
                    subtree[pj].extend(add);
                }
            }
        }
        for s in &mut subtree {
            s.sort_unstable();
            s.dedup();
        }
        let mut last = vec![None; model.nq() / 3];
        for &j in &order {
            let b = model.joints[j].child;
            for &s in &body_slots[b] {
                last[s] = Some(b);
            }
        }
        let placed = (0..nb)
            .map(|b| {
                let mine = body_slots[b].iter().filter(|&&s| last[s] == Some(b));
                mine.copied().collect()
            })
            .collect();
        Ok(Self {
            order,
            offset: model.dof_offsets(),
            body_slots,
            placed,
            subtree,
            body_joint,
        })
    }

    /// Positions, velocities, `R` and the bias acceleration at `(theta, theta', t)`.
    pub fn evaluate(
        &self,
        model: &Model,
        theta: &[f64],
        theta_d: &[f64],
        t: f64,
        k: &mut Kinematics,
    ) {
        let nb = model.bodies.len();
        let rp = model.root_pose(t);
        for &s in &model.root.slots {
            let (x, xd, xdd) = model.root_slot(&rp, s);
            put(&mut k.q, s, &x);
            put(&mut k.qd, s, &xd);
            put(&mut k.bias, s, &xdd);
        }
        let root = Pose {
            c: rp.c,
            c_ref: rp.center,
            rot: rp.rot,
            v: rp.v,
            w: rp.w,
            a: rp.a,
            alpha: rp.alpha,
        };
        k.poses.clear();
        k.poses.resize(nb, root);
        let pose = &mut k.poses;
        let dof_axes = &mut k.dof_axes;
        for &j in &self.order {
            let jt = &model.joints[j];
            let pp = if jt.parent == ROOT || Some(jt.parent) == model.root_body {
                root
            } else {
                pose[jt.parent]
            };
            let (p, pv, pa) = pp.point(&jt.point);
            let o = self.offset[j];
            let mut child = Pose {
                c: p,
                c_ref: jt.point,
                rot: pp.rot,
                v: pv,
                w: pp.w,
                a: pa,
                alpha: pp.alpha,
            };
            match jt.kind {
                JointKind::Weld => {}
                JointKind::Prismatic => {
                    let u = pp.rot * jt.axes[0];
                    let (s, sd) = (theta[o], theta_d[o]);
                    let wu = pp.w.cross(&u);
                    child.c = p + u * s;
                    child.v = pv + wu * s + u * sd;
                    child.a = pa + (pp.alpha.cross(&u) + pp.w.cross(&wu)) * s + wu * (2.0 * sd);
                    dof_axes[o] = DofAxis {
                        e: u,
                        p: child.c,
                        slide: true,
                    };
                }
                _ => {
                    // Successive rotations about the reference axes.
                    let mut rot = pp.rot;
                    let mut w = pp.w;
                    let mut alpha = pp.alpha;
                    for (i, a_ref) in jt.axes.iter().enumerate() {
                        let ei = rot * a_ref;
                        let d = theta_d[o + i];
                        alpha += w.cross(&ei) * d;
                        w += ei * d;
                        rot *=
                            Rotation3::from_axis_angle(&Unit::new_unchecked(*a_ref), theta[o + i])
                                .matrix();
                        dof_axes[o + i] = DofAxis {
                            e: ei,
                            p,
                            slide: false,
                        };
                    }
                    child.rot = rot;
                    child.w = w;
                    child.alpha = alpha;
                }
            }
            pose[jt.child] = child;
            for &s in &self.placed[jt.child] {
                let x_ref = v3(&model.q_ref, s);
                match model.slot_kinds[s] {
                    SlotKind::Point => {
                        let d = child.rot * (x_ref - child.c_ref);
                        let wd = child.w.cross(&d);
                        put(&mut k.q, s, &(child.c + d));
                        put(&mut k.qd, s, &(child.v + wd));
                        if k.full {
                            let xdd = child.a + child.alpha.cross(&d) + child.w.cross(&wd);
                            put(&mut k.bias, s, &xdd);
                        }
                    }
                    SlotKind::Vector => {
                        let x = child.rot * x_ref;
                        let wx = child.w.cross(&x);
                        put(&mut k.q, s, &x);
                        put(&mut k.qd, s, &wx);
                        if k.full {
                            let xdd = child.alpha.cross(&x) + child.w.cross(&wx);
                            put(&mut k.bias, s, &xdd);
                        }
                    }
                }
            }
        }
        if !k.full {
            return;
        }
        k.r.fill(0.0);
        for (j, jt) in model.joints.iter().enumerate() {
            let o = self.offset[j];
            for (col, &DofAxis { e, p, slide }) in
                k.dof_axes.iter().enumerate().skip(o).take(jt.kind.dof())
            {
                for &s in &self.subtree[j] {
                    let x = v3(&k.q, s);
                    let d = match (model.slot_kinds[s], slide) {
                        (SlotKind::Point, false) => e.cross(&(x - p)),
                        (SlotKind::Vector, false) => e.cross(&x),
                        (SlotKind::Point, true) => e,
                        (SlotKind::Vector, true) => Vector3::zeros(),
                    };
                    for c in 0..3 {
                        k.r[(3 * s + c, col)] = d[c];
                    }
                }
            }
        }
    }
}
