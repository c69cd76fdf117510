//! Recursive kinematics of an open tree in joint coordinates (the seed's
//! equations 5-9, for any tree of universal joints): natural coordinates `q`,
//! velocities `q' = R theta' + s(t)`, the velocity transformation matrix `R`, and
//! the bias acceleration `R' theta' + s'(t)` (the acceleration when `theta'' = 0`).
use faer::Mat;
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

use crate::model::{Model, SlotKind, ROOT};

/// Precomputed tree data.
#[derive(Debug, Clone)]
pub struct Tree {
    /// Reference axes (unit) of each joint.
    axes_ref: Vec<[Vector3<f64>; 2]>,
    /// Slots each joint's child body owns (not its origin).
    own: Vec<Vec<usize>>,
    /// Slots moved by each joint (its child's and all descendants').
    subtree: Vec<Vec<usize>>,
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
    /// Velocity transformation `R` (nq x ndof).
    pub r: Mat<f64>,
}

impl Kinematics {
    /// Zeroed buffers for a model.
    pub fn new(model: &Model) -> Self {
        let n = model.nq();
        Self {
            q: vec![0.0; n],
            qd: vec![0.0; n],
            bias: vec![0.0; n],
            r: Mat::zeros(n, model.ndof()),
        }
    }
}

fn v3(q: &[f64], s: usize) -> Vector3<f64> {
    Vector3::new(q[3 * s], q[3 * s + 1], q[3 * s + 2])
}
fn put(q: &mut [f64], s: usize, v: &Vector3<f64>) {
    q[3 * s..3 * s + 3].copy_from_slice(v.as_slice());
}

impl Tree {
    /// Analyse the model's joints as an open tree rooted at the prescribed root.
    /// A body reached twice (a closed loop) is an error naming the formulations
    /// that can run it.
    pub fn new(model: &Model) -> Result<Self, crate::model::ModelError> {
        let nb = model.bodies.len();
        let mut body_joint = vec![None; nb];
        for (j, joint) in model.joints.iter().enumerate() {
            if body_joint[joint.child].is_some() {
                return Err(crate::model::ModelError::invalid(
                    format!("joints.{}", joint.name),
                    format!(
                        "body {} has a second parent joint (a closed loop)",
                        joint.child
                    ),
                    "an open tree for the joint-coordinate formulation; closed loops run \
                     with the index-1, ggl or index-3 formulations",
                ));
            }
            if joint.parent != ROOT && joint.parent >= nb || joint.parent == joint.child {
                return Err(crate::model::ModelError::invalid(
                    format!("joints.{}.parent", joint.name),
                    joint.parent,
                    "another existing body, or the root",
                ));
            }
            body_joint[joint.child] = Some(j);
        }
        // Parents before children.
        for (j, joint) in model.joints.iter().enumerate() {
            if joint.parent != ROOT {
                match body_joint[joint.parent] {
                    Some(pj) if pj < j => {}
                    _ => {
                        return Err(crate::model::ModelError::invalid(
                            format!("joints.{}.parent", joint.name),
                            &model.bodies[joint.parent].name,
                            "a body connected to the root by joints listed earlier (an open tree, parents first)",
                        ))
                    }
                }
            }
        }
        let own: Vec<Vec<usize>> = model
            .joints
            .iter()
            .map(|jt| {
                let b = &model.bodies[jt.child];
                b.generators
                    .iter()
                    .copied()
                    .filter(|&s| s != jt.point)
                    .collect()
            })
            .collect();
        let mut subtree = own.clone();
        for j in (0..model.joints.len()).rev() {
            let p = model.joints[j].parent;
            if p != ROOT {
                if let Some(pj) = body_joint[p] {
                    let add = subtree[j].clone();
                    subtree[pj].extend(add);
                }
            }
        }
        let axes_ref = model
            .joints
            .iter()
            .map(|jt| {
                [
                    jt.axis1.eval(&model.q_ref).normalize(),
                    jt.axis2.eval(&model.q_ref).normalize(),
                ]
            })
            .collect();
        Ok(Self {
            axes_ref,
            own,
            subtree,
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
        let nj = model.joints.len();
        for &s in &model.root.slots {
            for c in 0..3 {
                let (x, xd, xdd) = model.root_coordinate(s, c, t);
                k.q[3 * s + c] = x;
                k.qd[3 * s + c] = xd;
                k.bias[3 * s + c] = xdd;
            }
        }
        let mut rot = vec![Matrix3::identity(); nb];
        let mut omega = vec![Vector3::zeros(); nb];
        let mut alpha = vec![Vector3::zeros(); nb];
        let mut axes = vec![[Vector3::zeros(); 2]; nj];
        for (j, jt) in model.joints.iter().enumerate() {
            let (rp, wp, ap) = if jt.parent == ROOT {
                (Matrix3::identity(), Vector3::zeros(), Vector3::zeros())
            } else {
                (rot[jt.parent], omega[jt.parent], alpha[jt.parent])
            };
            let [u_ref, v_ref] = self.axes_ref[j];
            let r1 = Rotation3::from_axis_angle(&Unit::new_unchecked(u_ref), theta[2 * j]);
            let r2 = Rotation3::from_axis_angle(&Unit::new_unchecked(v_ref), theta[2 * j + 1]);
            let rc = rp * r1.matrix() * r2.matrix();
            let u = rp * u_ref;
            let v = rc * v_ref;
            let (d1, d2) = (theta_d[2 * j], theta_d[2 * j + 1]);
            let wc = wp + u * d1 + v * d2;
            let ac = ap + wp.cross(&u) * d1 + wc.cross(&v) * d2;
            let c = jt.child;
            rot[c] = rc;
            omega[c] = wc;
            alpha[c] = ac;
            axes[j] = [u, v];
            let p = v3(&k.q, jt.point);
            let pd = v3(&k.qd, jt.point);
            let pdd = v3(&k.bias, jt.point);
            let p_ref = v3(&model.q_ref, jt.point);
            for &s in &self.own[j] {
                let x_ref = v3(&model.q_ref, s);
                match model.slot_kinds[s] {
                    SlotKind::Point => {
                        let d = rc * (x_ref - p_ref);
                        put(&mut k.q, s, &(p + d));
                        put(&mut k.qd, s, &(pd + wc.cross(&d)));
                        put(
                            &mut k.bias,
                            s,
                            &(pdd + ac.cross(&d) + wc.cross(&wc.cross(&d))),
                        );
                    }
                    SlotKind::Vector => {
                        let x = rc * x_ref;
                        put(&mut k.q, s, &x);
                        put(&mut k.qd, s, &wc.cross(&x));
                        put(&mut k.bias, s, &(ac.cross(&x) + wc.cross(&wc.cross(&x))));
                    }
                }
            }
        }
        k.r.fill(0.0);
        for (j, jt) in model.joints.iter().enumerate() {
            let p = v3(&k.q, jt.point);
            for (a, e) in axes[j].iter().enumerate() {
                let col = 2 * j + a;
                for &s in &self.subtree[j] {
                    let x = v3(&k.q, s);
                    let d = match model.slot_kinds[s] {
                        SlotKind::Point => e.cross(&(x - p)),
                        SlotKind::Vector => e.cross(&x),
                    };
                    for c in 0..3 {
                        k.r[(3 * s + c, col)] = d[c];
                    }
                }
            }
        }
    }
}
