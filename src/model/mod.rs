//! The multibody model in natural coordinates: slots (basic points and unit
//! vectors), rigid bodies, a prescribed root body, joints (weld, spherical,
//! revolute, universal, prismatic) with spring-dampers on their degrees of freedom,
//! point-to-point spring-dampers, gravity, constant and time-dependent loads.
//!
//! Equations: `M q'' + Phi_q^T lambda = Q(q, q', t)`, `Phi(q, t) = 0`,
//! with `M` constant. All constraints here are bilinear in `q` (rigid-body dot
//! products, joint axis conditions) or linear (shared joint points, extra slots of a
//! body, the prescribed root, the driven point coordinates), so
//! `Phi_q` is linear in `q` and `(Phi_q q')_q q'` is exact and cheap.
mod angle;
mod body;
mod constraints;
mod energy;
mod force;
mod jacobian;
mod joint;
mod motion;
mod slot_sum;
pub mod wing;

pub use angle::JointAngle;
pub use body::{Body, SlotKind};
pub use energy::Energy;
pub use force::{Load, LoadTarget, Spring, TimeFn};
pub use joint::{build_joint, Joint, JointCoord, JointKind, JointSpec};
pub use motion::{Motion, RootPose, Signal};
pub use slot_sum::SlotSum;

use faer::Mat;
use nalgebra::Vector3;
use thiserror::Error;

/// Errors in building or evaluating a model.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    /// An input outside its allowed range.
    #[error("invalid {field} = {value}: allowed {allowed}")]
    Invalid {
        /// Field path, as in the case file.
        field: String,
        /// The value found.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A linear system of the model was singular.
    #[error("singular {what} at t = {t}: {hint}")]
    Singular {
        /// Which matrix.
        what: &'static str,
        /// Time.
        t: f64,
        /// Likely cause.
        hint: &'static str,
    },
}

impl ModelError {
    /// Shorthand for [`ModelError::Invalid`].
    pub fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// A number for a message: plain digits in the usual range, scientific notation for
/// the very large and the very small (1e300 is not 301 digits).
pub fn readable(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-3..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A bilinear constraint `a(q) . b(q) = c`.
#[derive(Debug, Clone)]
pub struct Bilinear {
    /// First factor.
    pub a: SlotSum,
    /// Second factor.
    pub b: SlotSum,
    /// Constant.
    pub c: f64,
}

/// The parent of a joint: the prescribed root body or another body.
pub const ROOT: usize = usize::MAX;

/// A linear constraint `d(q) = c` (3 rows).
#[derive(Debug, Clone)]
pub struct Linear {
    /// A linear combination of slots.
    pub d: SlotSum,
    /// Constant.
    pub c: Vector3<f64>,
}

/// The root body: its slots follow the reference configuration moved rigidly by a
/// prescribed motion (the one-axis kinds along global axis `axis`: 0 x, 1 y, 2 z).
#[derive(Debug, Clone)]
pub struct Root {
    /// Slots of the root (all prescribed).
    pub slots: Vec<usize>,
    /// The prescribed motion.
    pub motion: Motion,
    /// Global axis of the motion.
    pub axis: usize,
}

/// A driving constraint: one global coordinate of a material point follows a
/// prescribed function of time, `e_axis . r_P(q) = reference + s(t)` (one row,
/// rheonomic and linear in `q`).
#[derive(Debug, Clone)]
pub struct Drive {
    /// Name, as in the case file (`drives.<name>.<axis>`).
    pub name: String,
    /// The material point, a linear combination of its body's slots.
    pub point: SlotSum,
    /// Global axis (0 x, 1 y, 2 z).
    pub axis: usize,
    /// The coordinate in the reference configuration (m).
    pub reference: f64,
    /// The displacement from it (m).
    pub signal: Signal,
}

/// A point load on a body: force (N, global axes) at a material point.
#[derive(Debug, Clone)]
pub struct PointLoad {
    /// Body index.
    pub body: usize,
    /// Shape weights of the material point over the body's four slots.
    pub weights: nalgebra::Vector4<f64>,
    /// Force (N).
    pub force: Vector3<f64>,
}

/// A multibody system in natural coordinates.
#[derive(Debug, Clone)]
pub struct Model {
    /// Kind of each slot.
    pub slot_kinds: Vec<SlotKind>,
    /// Name of each slot.
    pub slot_names: Vec<String>,
    /// Reference configuration (3 coordinates per slot).
    pub q_ref: Vec<f64>,
    /// Bodies (the root body, if it has mass, is among them but prescribed).
    pub bodies: Vec<Body>,
    /// Index of the root body in `bodies`, if it is a body.
    pub root_body: Option<usize>,
    /// The prescribed root.
    pub root: Root,
    /// Joints.
    pub joints: Vec<Joint>,
    /// Rigid-body and joint constraints (bilinear rows).
    pub bilinear: Vec<Bilinear>,
    /// Joint-point and extra-slot constraints (linear, 3 rows each).
    pub linear: Vec<Linear>,
    /// Point-to-point spring-dampers.
    pub springs: Vec<Spring>,
    /// Time-dependent loads.
    pub loads: Vec<Load>,
    /// Gravity (m/s^2).
    pub gravity: Vector3<f64>,
    /// Constant point loads.
    pub point_loads: Vec<PointLoad>,
    /// Driving constraints on point coordinates (after the root rows in `Phi`).
    pub drives: Vec<Drive>,
    /// External generalized forces in natural coordinates (for example air loads),
    /// set from outside between steps.
    pub external: Vec<f64>,
    mass: Mat<f64>,
    /// The mass matrix as slot blocks `(row slot, column slot, value)`, each block
    /// `value * I3`: natural coordinates make M block-sparse.
    mass_blocks: Vec<(usize, usize, f64)>,
    q_gravity: Vec<f64>,
}

impl Model {
    /// The slot of the tip point (`/structure/tip`): of the last body that is not
    /// the root, its first generator that is a point (the wing chain's outboard
    /// point), or its origin; `None` for a model whose only body is the root.
    pub fn tip_slot(&self) -> Option<usize> {
        let (_, body) = self
            .bodies
            .iter()
            .enumerate()
            .rev()
            .find(|(i, _)| Some(*i) != self.root_body)?;
        let point = (0..3).find(|&k| body.generator_is_point[k]);
        Some(point.map_or(body.origin, |k| body.generators[k]))
    }

    /// Assemble a model; builds the mass matrix and the constraint rows once.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        slot_kinds: Vec<SlotKind>,
        slot_names: Vec<String>,
        q_ref: Vec<f64>,
        bodies: Vec<Body>,
        root_body: Option<usize>,
        root: Root,
        joints: Vec<Joint>,
        gravity: Vector3<f64>,
    ) -> Result<Self, ModelError> {
        let n = q_ref.len();
        let mut mass = Mat::zeros(n, n);
        let mut q_gravity = vec![0.0; n];
        let mut bilinear = Vec::new();
        for (bi, b) in bodies.iter().enumerate() {
            let slots = b.slots();
            for i in 0..4 {
                for j in 0..4 {
                    for k in 0..3 {
                        mass[(3 * slots[i] + k, 3 * slots[j] + k)] += b.g[(i, j)];
                    }
                }
                for k in 0..3 {
                    q_gravity[3 * slots[i] + k] += b.g_first[i] * gravity[k];
                }
            }
            if Some(bi) == root_body {
                continue;
            }
            // Rigid body: the generators keep their dot products (6 rows).
            for k in 0..3 {
                for l in k..3 {
                    let (dk, dl) = (b.generator_dir(k), b.generator_dir(l));
                    let c = dk.eval(&q_ref).dot(&dl.eval(&q_ref));
                    bilinear.push(Bilinear { a: dk, b: dl, c });
                }
            }
        }
        let mut linear = Vec::new();
        for b in &bodies {
            // Extra slots are tied to the body's basis: x_s = (material point or
            // direction at its reference position).
            for &s in &b.extra {
                // A prescribed slot (the ground's extra points) follows the root
                // motion already: a tie row would repeat its prescribed rows.
                if root.slots.contains(&s) {
                    continue;
                }
                let x = Vector3::new(q_ref[3 * s], q_ref[3 * s + 1], q_ref[3 * s + 2]);
                let tie = match slot_kinds[s] {
                    SlotKind::Point => b.material_point(&x),
                    SlotKind::Vector => b.material_dir(&x),
                };
                linear.push(Linear {
                    d: SlotSum::slot(s).plus(&tie.scaled(-1.0)),
                    c: Vector3::zeros(),
                });
            }
        }
        for j in &joints {
            for r in &j.bilinear {
                let c = r.a.eval(&q_ref).dot(&r.b.eval(&q_ref)) - r.c;
                if c.abs() > 1e-9 {
                    return Err(ModelError::invalid(
                        format!("joints.{}", j.name),
                        format!(
                            "a {} joint row is violated by {c:.3e} in the reference configuration",
                            j.kind.name()
                        ),
                        "a joint whose axes and points fit the reference configuration",
                    ));
                }
            }
            for r in &j.linear {
                let c = (r.d.eval(&q_ref) - r.c).norm();
                if c > 1e-9 {
                    return Err(ModelError::invalid(
                        format!("joints.{}", j.name),
                        format!("the joint point is {c:.3e} m apart on the two bodies"),
                        "coincident joint points in the reference configuration",
                    ));
                }
            }
            bilinear.extend(j.bilinear.iter().cloned());
            linear.extend(j.linear.iter().cloned());
        }
        let ns = n / 3;
        let mut mass_blocks = Vec::new();
        for si in 0..ns {
            for sj in 0..ns {
                let v = mass[(3 * si, 3 * sj)];
                if v != 0.0 {
                    mass_blocks.push((si, sj, v));
                }
            }
        }
        let model = Self {
            mass_blocks,
            external: vec![0.0; n],
            slot_kinds,
            slot_names,
            q_ref,
            bodies,
            root_body,
            root,
            joints,
            bilinear,
            linear,
            springs: Vec::new(),
            loads: Vec::new(),
            gravity,
            point_loads: Vec::new(),
            drives: Vec::new(),
            mass,
            q_gravity,
        };
        Ok(model)
    }

    /// Number of natural coordinates.
    pub fn nq(&self) -> usize {
        self.q_ref.len()
    }
    /// Number of constraint equations.
    pub fn nc(&self) -> usize {
        self.bilinear.len() + 3 * self.linear.len() + 3 * self.root.slots.len() + self.drives.len()
    }
    /// First row of the driving constraints in `Phi`.
    pub fn drive_row(&self) -> usize {
        self.bilinear.len() + 3 * self.linear.len() + 3 * self.root.slots.len()
    }
    /// Times where a load, the root motion or a drive is not smooth (a step load
    /// switches, a table has a knot), ascending and without repeats: an integrator
    /// should stop there and restart rather than step across.
    pub fn breaks(&self) -> Vec<f64> {
        let mut t: Vec<f64> = self
            .loads
            .iter()
            .flat_map(|l| l.time.breaks())
            .chain(self.root.motion.breaks())
            .chain(self.drives.iter().flat_map(|d| d.signal.breaks()))
            .filter(|t| t.is_finite())
            .collect();
        t.sort_by(f64::total_cmp);
        t.dedup();
        t
    }

    /// The model without its driving constraints (the tree that positions it).
    pub fn without_drives(&self) -> Model {
        let mut m = self.clone();
        m.drives.clear();
        m
    }
    /// Number of joint coordinates (degrees of freedom of the tree).
    pub fn ndof(&self) -> usize {
        self.joints.iter().map(|j| j.kind.dof()).sum()
    }
    /// First joint coordinate of each joint.
    pub fn dof_offsets(&self) -> Vec<usize> {
        let mut o = Vec::with_capacity(self.joints.len());
        let mut k = 0;
        for j in &self.joints {
            o.push(k);
            k += j.kind.dof();
        }
        o
    }
    /// The constant mass matrix.
    pub fn mass(&self) -> &Mat<f64> {
        &self.mass
    }

    /// `y = M x` using the block structure of `M`.
    pub fn mass_mul(&self, x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        for &(i, j, v) in &self.mass_blocks {
            for k in 0..3 {
                y[3 * i + k] += v * x[3 * j + k];
            }
        }
    }

    /// `M R` for a dense `R` (nq x d), using the block structure of `M`.
    pub fn mass_mul_mat(&self, r: &Mat<f64>, out: &mut Mat<f64>) {
        out.fill(0.0);
        for c in 0..r.ncols() {
            let rc = r.col(c);
            let mut oc = out.col_mut(c);
            for &(i, j, v) in &self.mass_blocks {
                for k in 0..3 {
                    oc[3 * i + k] += v * rc[3 * j + k];
                }
            }
        }
    }

    /// The root's pose at `t`.
    pub fn root_pose(&self, t: f64) -> RootPose {
        self.root.motion.pose(self.root.axis, t)
    }

    /// Prescribed position, velocity and acceleration of root slot `slot` at `pose`.
    pub fn root_slot(
        &self,
        pose: &RootPose,
        slot: usize,
    ) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let x = Vector3::new(
            self.q_ref[3 * slot],
            self.q_ref[3 * slot + 1],
            self.q_ref[3 * slot + 2],
        );
        match self.slot_kinds[slot] {
            SlotKind::Point => pose.point(&x),
            SlotKind::Vector => pose.dir(&x),
        }
    }

    /// Generalized forces `Q(q, q', t)` in natural coordinates: gravity, point loads,
    /// joint spring-dampers `-(k (theta - theta_rest) + c theta') d theta/dq`,
    /// point-to-point spring-dampers, time-dependent loads and the external forces.
    pub fn forces(&self, q: &[f64], qd: &[f64], t: f64, out: &mut [f64]) {
        self.forces_except(q, qd, t, &[], out);
    }

    /// [`Model::forces`] without the spring-dampers of the joint coordinates `i`
    /// with `skip[i]` (a caller that applies them in joint coordinates; `skip`
    /// shorter than the number of joint coordinates skips none beyond it).
    pub fn forces_except(&self, q: &[f64], qd: &[f64], t: f64, skip: &[bool], out: &mut [f64]) {
        out.copy_from_slice(&self.q_gravity);
        for (o, e) in out.iter_mut().zip(&self.external) {
            *o += e;
        }
        self.add_point_loads(out);
        let mut offset = 0;
        for j in &self.joints {
            let first = offset;
            offset += j.kind.dof();
            for (a, coord) in j.coords.iter().enumerate() {
                let (k, c) = (j.stiffness[a], j.damping[a]);
                if k == 0.0 && c == 0.0 || skip.get(first + a).copied().unwrap_or(false) {
                    continue;
                }
                let rate = if c != 0.0 { coord.rate(q, qd) } else { 0.0 };
                // The torque from the value, then the gradient scattered with it.
                let rest = j.rest[a];
                coord.value_and_add_grad(q, |theta| -(k * (theta - rest) + c * rate), out);
            }
        }
        for s in &self.springs {
            s.add_force(q, qd, out);
        }
        for l in &self.loads {
            let f = l.time.eval(t);
            if f == 0.0 {
                continue;
            }
            match &l.target {
                LoadTarget::Force { point, force } => point.add_grad(force, f, out),
                LoadTarget::JointTorque { joint, dof, torque } => {
                    if let Some(c) = self.joints.get(*joint).and_then(|j| j.coords.get(*dof)) {
                        c.add_grad(q, f * torque, out);
                    }
                }
            }
        }
    }

    fn add_point_loads(&self, out: &mut [f64]) {
        for p in &self.point_loads {
            let slots = self.bodies[p.body].slots();
            for i in 0..4 {
                for k in 0..3 {
                    out[3 * slots[i] + k] += p.weights[i] * p.force[k];
                }
            }
        }
    }

    /// Joint coordinates (one per degree of freedom) at `q`.
    pub fn joint_angles(&self, q: &[f64]) -> Vec<f64> {
        self.joints
            .iter()
            .flat_map(|j| j.coords.iter().map(|a| a.value(q)))
            .collect()
    }

    /// Joint angle rates at `(q, q')`.
    pub fn joint_rates(&self, q: &[f64], qd: &[f64]) -> Vec<f64> {
        self.joints
            .iter()
            .flat_map(|j| j.coords.iter().map(|a| a.rate(q, qd)))
            .collect()
    }

    /// The load each joint coordinate's spring and damper carries at joint
    /// coordinates `angles` and rates `rates` (as [`Self::joint_angles`] orders them):
    /// `k (theta - rest) + c theta'`, N m for a rotation, N for a translation. For a
    /// wing chain the first joint's are the root bending moment and torsion.
    pub fn joint_loads(&self, angles: &[f64], rates: &[f64]) -> Vec<f64> {
        let springs = self.joints.iter().flat_map(|j| {
            (0..j.coords.len()).map(move |a| (j.stiffness[a], j.damping[a], j.rest[a]))
        });
        springs
            .zip(angles.iter().zip(rates))
            .map(|((k, c, rest), (theta, rate))| k * (theta - rest) + c * rate)
            .collect()
    }

    /// Position of a material point of body `b` with shape weights `w`.
    pub fn point(&self, b: usize, w: &nalgebra::Vector4<f64>, q: &[f64]) -> Vector3<f64> {
        let slots = self.bodies[b].slots();
        let mut r = Vector3::zeros();
        for i in 0..4 {
            r += w[i] * Vector3::new(q[3 * slots[i]], q[3 * slots[i] + 1], q[3 * slots[i] + 2]);
        }
        r
    }
}
