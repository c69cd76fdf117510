//! The joint-coordinate equations assembled body by body, without `R` (the fast path
//! of [`super::JointCoordinates`]).
//!
//! Natural coordinates give each body the exact rigid-body mass (`Body::g` is built
//! from its mass, centre of mass and inertia), so with `J_b` the spatial velocity
//! Jacobian of body `b` (velocity of its anchor `O`, the pose's `c`, and angular
//! velocity; nonzero only in the columns of the joints on its path from the root)
//! and `S_b` its 6 x 6 inertia about `O`:
//!
//! - `R^T M R = sum_b J_b^T S_b J_b`, evaluated as the composite-rigid-body
//!   algorithm does: entry `(i, i')`, `i'` on the path of `i`'s joint, is the unit
//!   motion of `i'` dotted with the momentum of a unit rate of `i` of the subtree
//!   outboard of `i` (its composite inertia, accumulated from the leaves);
//! - `R^T M (R' theta' + s') = sum_b J_b^T (m a_O + alpha x h + w x (w x h),
//!   I_O alpha + w x (I_O w) + h x a_O)` (Newton-Euler with the bias accelerations,
//!   `h = m (c_G - O)`);
//! - `R^T Q` from wrenches: a force `Q_s` on a point slot is a force at the point, on
//!   a vector slot `x_s` a moment `x_s x Q_s` (the column of `R` there is `e x x_s`).
//!   Each body's wrench about its anchor is carried to its parent's anchor from the
//!   leaves to the root, and a joint coordinate's force is its unit motion dotted
//!   with the wrench (the axis `e` with the moment about its pivot for a rotation,
//!   with the force for a slide).
//!
//! Everything is taken from the poses of `Tree::evaluate`, so a rotating or
//! accelerating root enters through them. A slot shared by several bodies (the
//! wing chain's joint points) moves with the one that places it (the last in the
//! tree's order); its row of `R` is that body's path as long as the others are its
//! ancestors. A model where they are not has no fast path ([`Bodywise::new`] gives
//! `None`).
use std::ops::Range;

use nalgebra::{Cholesky, DMatrix, DVectorViewMut, Matrix3, Vector3};

use super::kinematics::{DofAxis, Kinematics, Tree};
use crate::model::{JointCoord, Model, SlotKind, ROOT};

/// A body with mass or inertia that is not the root.
#[derive(Clone)]
struct Inertial {
    body: usize,
    mass: f64,
    /// Centre of mass in the reference configuration.
    cg: Vector3<f64>,
    /// Inertia about the centre of mass, reference axes.
    inertia: Matrix3<f64>,
}

/// A joint in processing order.
#[derive(Clone)]
struct Link {
    child: usize,
    /// `None` for the root (or the root body).
    parent: Option<usize>,
    dofs: Range<usize>,
}

/// Rigid-body inertia about a point `O`: mass, first moment `h = m (c_G - O)`,
/// inertia tensor `I_O`.
#[derive(Debug, Clone, Copy)]
struct Spatial {
    m: f64,
    h: Vector3<f64>,
    i: Matrix3<f64>,
}

impl Spatial {
    const ZERO: Self = Self {
        m: 0.0,
        h: Vector3::new(0.0, 0.0, 0.0),
        i: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// Add `other`, given about `O + r`, about `O`: `h + m r` and
    /// `I - [h]x [r]x - [r]x [h]x - m [r]x [r]x`.
    fn add_shifted(&mut self, other: &Self, r: &Vector3<f64>) {
        let (m, h) = (other.m, other.h);
        let diag = 2.0 * h.dot(r) + m * r.norm_squared();
        let mr = r * m;
        self.i += other.i + Matrix3::identity() * diag
            - r * h.transpose()
            - h * r.transpose()
            - mr * r.transpose();
        self.h += h + mr;
        self.m += m;
    }

    /// The momentum `(m v - h x w, h x v + I w)` of the motion `(v at O, w)`.
    fn momentum(&self, v: &Vector3<f64>, w: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        (v * self.m - self.h.cross(w), self.h.cross(v) + self.i * w)
    }
}

/// A joint spring-damper applied in joint coordinates: generalized force
/// `-(k (theta_c - rest) + c theta')` on coordinate `dof`, with the coordinate's
/// value `theta_c = theta + offset` (wrapped into `[-pi, pi)` for an angle, as
/// `atan2` is) and rate `theta'`.
#[derive(Debug, Clone, Copy)]
struct JointSpring {
    dof: usize,
    k: f64,
    c: f64,
    rest: f64,
    offset: f64,
    angle: bool,
}

/// `v` wrapped into `[-pi, pi)` (unchanged there).
fn wrap(v: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    v - TAU * ((v + PI) / TAU).floor()
}

/// The joint spring-dampers that can act in joint coordinates: those whose
/// coordinate function of `q` (`Model::forces`) is the tree's joint coordinate
/// plus a constant. This holds by construction for the kinds here (an angle about
/// the joint's axis from a direction of the parent to one of the child, a slide
/// along the axis); it is checked at three states, where a coordinate that is not
/// would be off by the order of the angles (0.6 rad): `value(q(theta)) - offset -
/// theta` (modulo 2 pi for an angle) within 1e-9 and, with damping, its rate
/// within 1e-9 (1 + |theta'|) of `theta'`.
fn joint_space_springs(model: &Model, tree: &Tree) -> Vec<JointSpring> {
    let d = model.ndof();
    let mut kin = Kinematics::poses_only(model);
    let zero = vec![0.0; d];
    tree.evaluate(model, &zero, &zero, 0.0, &mut kin);
    let q0 = kin.q.clone();
    let states: Vec<(Vec<f64>, Vec<f64>)> = (1..=3)
        .map(|s| {
            let s = f64::from(s);
            let th = (0..d).map(|i| 0.6 * (1.3 * i as f64 + 2.1 * s).sin());
            let thd = (0..d).map(|i| (0.7 * i as f64 + 1.9 * s).cos());
            (th.collect(), thd.collect())
        })
        .collect();
    let mut springs = Vec::new();
    for (j, offset) in model.joints.iter().zip(model.dof_offsets()) {
        for (a, coord) in j.coords.iter().enumerate() {
            let (k, c) = (j.stiffness[a], j.damping[a]);
            let angle = match coord {
                JointCoord::Angle(_) => true,
                JointCoord::Slide { .. } => false,
                JointCoord::Cardan { .. } => true,
            };
            if k == 0.0 && c == 0.0 || a >= j.kind.dof() {
                continue;
            }
            let dof = offset + a;
            let off = coord.value(&q0);
            let fits = states.iter().all(|(th, thd)| {
                tree.evaluate(model, th, thd, 0.0, &mut kin);
                let dv = coord.value(&kin.q) - off - th[dof];
                let dv = if angle { wrap(dv) } else { dv };
                let rate_ok = c == 0.0
                    || (coord.rate(&kin.q, &kin.qd) - thd[dof]).abs()
                        <= 1e-9 * (1.0 + thd[dof].abs());
                dv.abs() <= 1e-9 && rate_ok
            });
            if fits {
                springs.push(JointSpring {
                    dof,
                    k,
                    c,
                    rest: j.rest[a],
                    offset: off,
                    angle,
                });
            }
        }
    }
    springs
}

/// Buffers and tree data of the body-by-body assembly.
#[derive(Clone)]
pub(super) struct Bodywise {
    inertial: Vec<Inertial>,
    links: Vec<Link>,
    /// Each body's parent joint, in `links` (`None` for the root body).
    link_of: Vec<Option<usize>>,
    /// `(slot, body that places it, is a point)` for every slot with a nonzero row
    /// of `R`.
    owned: Vec<(usize, usize, bool)>,
    /// Wrench on each body's subtree about its anchor: force and moment.
    force: Vec<Vector3<f64>>,
    moment: Vec<Vector3<f64>>,
    /// Composite inertia of each body's subtree about its anchor (zero between
    /// calls).
    composite: Vec<Spatial>,
    /// The composite inertia outboard of each joint coordinate's joint.
    column: Vec<Spatial>,
    /// Entries `(i, i')`, `i > i'`, of `R^T M R` that are zero by the tree's
    /// structure (neither joint inboard of the other): zeroed one by one, since the
    /// factorization fills them. A `fill(0.0)` would call `memset`, which in
    /// glibc's AVX-512 version leaves the upper halves of the vector registers
    /// dirty and made every following `sincos` call of the recursion (SSE code
    /// calling VEX code) stall, 1.7 x the run time of the whole benchmark.
    off_path: Vec<(usize, usize)>,
    /// Joint spring-dampers applied in joint coordinates.
    springs: Vec<JointSpring>,
    /// Which joint coordinates' spring-dampers those are (for `Model::forces_except`).
    pub(super) skip: Vec<bool>,
    /// Unit motion of every joint coordinate at its joint's child anchor.
    unit: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// `R^T M R` (lower triangle; the upper is left zero), then its Cholesky factor.
    pub(super) mbar: DMatrix<f64>,
    /// `R^T (Q - M (R' theta' + s'))`.
    pub(super) g: Vec<f64>,
}

fn v3(q: &[f64], s: usize) -> Vector3<f64> {
    Vector3::new(q[3 * s], q[3 * s + 1], q[3 * s + 2])
}

/// Velocity of the anchor `o` and angular velocity for a unit rate of a joint
/// coordinate.
fn unit_motion(ax: &DofAxis, o: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    if ax.slide {
        (ax.e, Vector3::zeros())
    } else {
        (ax.e.cross(&(o - ax.p)), ax.e)
    }
}

impl Bodywise {
    /// Tree data for `model`; `None` if a slot is shared by bodies that are not on
    /// one path from the root.
    pub(super) fn new(model: &Model, tree: &Tree) -> Option<Self> {
        let nb = model.bodies.len();
        let d = model.ndof();
        let is_root = |b: usize| b == ROOT || Some(b) == model.root_body;
        let parent_of = |b: usize| -> Option<usize> {
            let j = tree.body_joint.get(b).copied().flatten()?;
            let p = model.joints[j].parent;
            (!is_root(p)).then_some(p)
        };
        let ancestor_or_self = |a: usize, mut b: usize| loop {
            if a == b {
                return true;
            }
            match parent_of(b) {
                Some(p) => b = p,
                None => return false,
            }
        };
        // Each slot moves with the body that places it (the last in the tree's
        // order); its row of R is that body's path if every other body holding it
        // is an ancestor.
        let mut owner: Vec<Option<usize>> = vec![None; model.nq() / 3];
        for (b, placed) in tree.placed.iter().enumerate() {
            for &s in placed {
                owner[s] = Some(b);
            }
        }
        for b in (0..nb).filter(|&b| !is_root(b)) {
            for &s in &tree.body_slots[b] {
                if !owner[s].is_some_and(|o| ancestor_or_self(b, o)) {
                    return None;
                }
            }
        }
        let owned = owner
            .iter()
            .enumerate()
            .filter_map(|(s, o)| o.map(|b| (s, b, model.slot_kinds[s] == SlotKind::Point)))
            .collect();
        let mut link_of = vec![None; nb];
        let links: Vec<Link> = tree
            .order
            .iter()
            .enumerate()
            .map(|(l, &j)| {
                let jt = &model.joints[j];
                let o = tree.offset[j];
                link_of[jt.child] = Some(l);
                Link {
                    child: jt.child,
                    parent: (!is_root(jt.parent)).then_some(jt.parent),
                    dofs: o..o + jt.kind.dof(),
                }
            })
            .collect();
        let inertial = model
            .bodies
            .iter()
            .enumerate()
            .filter(|(b, body)| {
                !is_root(*b) && (body.mass != 0.0 || body.inertia != Matrix3::zeros())
            })
            .map(|(b, body)| Inertial {
                body: b,
                mass: body.mass,
                cg: body.cg,
                inertia: body.inertia,
            })
            .collect();
        // Coordinates of each joint and of the joints inboard of it.
        let mut inboard = vec![vec![false; d]; d];
        for link in &links {
            let mut at = Some(link.child);
            while let Some(b) = at {
                let Some(l) = link_of[b] else { break };
                let up = &links[l];
                for i in link.dofs.clone() {
                    for i2 in up.dofs.clone() {
                        inboard[i][i2] = true;
                    }
                }
                at = up.parent;
            }
        }
        let off_path = (0..d)
            .flat_map(|i| (0..i).map(move |i2| (i, i2)))
            .filter(|&(i, i2)| !inboard[i][i2] && !inboard[i2][i])
            .collect();
        let springs = joint_space_springs(model, tree);
        let mut skip = vec![false; d];
        for sp in &springs {
            skip[sp.dof] = true;
        }
        Some(Self {
            springs,
            skip,
            inertial,
            links,
            link_of,
            owned,
            force: vec![Vector3::zeros(); nb],
            moment: vec![Vector3::zeros(); nb],
            composite: vec![Spatial::ZERO; nb],
            column: vec![Spatial::ZERO; d],
            off_path,
            unit: vec![(Vector3::zeros(), Vector3::zeros()); d],
            mbar: DMatrix::zeros(d, d),
            g: vec![0.0; d],
        })
    }

    /// How many joint spring-dampers act in joint coordinates.
    pub(super) fn joint_space_springs(&self) -> usize {
        self.springs.len()
    }

    /// `mbar = R^T M R` (lower triangle) and `g = R^T (Q - M (R' theta' + s'))` from
    /// the poses in `k` (evaluated by the tree at `theta, theta'`) and the
    /// natural-coordinate forces `q_force` at the same state, without the joint
    /// spring-dampers flagged in `skip` (`Model::forces_except`), which this adds.
    pub(super) fn assemble(
        &mut self,
        theta: &[f64],
        theta_d: &[f64],
        k: &Kinematics,
        q_force: &[f64],
    ) {
        // `force`, `moment` and `composite` are zero here: the pass from the leaves
        // resets each body's entries once it has used them (no memset: see
        // `Bodywise::off_path`).
        for &(s, b, point) in &self.owned {
            let (x, f) = (v3(&k.q, s), v3(q_force, s));
            if point {
                self.force[b] += f;
                self.moment[b] += (x - k.poses[b].c).cross(&f);
            } else {
                self.moment[b] += x.cross(&f);
            }
        }
        // Each body's inertia about its anchor, and its Newton-Euler bias wrench.
        for body in &self.inertial {
            let pose = &k.poses[body.body];
            let m = body.mass;
            let d = pose.rot * (body.cg - pose.c_ref);
            let h = d * m;
            let i_o = pose.rot * body.inertia * pose.rot.transpose()
                + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m;
            let (w, a, alpha) = (pose.w, pose.a, pose.alpha);
            self.force[body.body] -= a * m + alpha.cross(&h) + w.cross(&w.cross(&h));
            self.moment[body.body] -= i_o * alpha + w.cross(&(i_o * w)) + h.cross(&a);
            self.composite[body.body] = Spatial { m, h, i: i_o };
        }
        // From the leaves: project each subtree's wrench on its joint's coordinates,
        // then carry the wrench and the composite inertia to the parent's anchor.
        for link in self.links.iter().rev() {
            let b = link.child;
            let (f, m) = (self.force[b], self.moment[b]);
            let o = k.poses[b].c;
            for c in link.dofs.clone() {
                let (v, w) = unit_motion(&k.dof_axes[c], &o);
                self.unit[c] = (v, w);
                self.g[c] = v.dot(&f) + w.dot(&m);
            }
            let cb = self.composite[b];
            if let Some(pb) = link.parent {
                let r = o - k.poses[pb].c;
                self.force[pb] += f;
                self.moment[pb] += m + r.cross(&f);
                self.composite[pb].add_shifted(&cb, &r);
            }
            self.force[b] = Vector3::zeros();
            self.moment[b] = Vector3::zeros();
            self.column[link.dofs.start..link.dofs.end].fill(cb);
            self.composite[b] = Spatial::ZERO;
        }
        for sp in &self.springs {
            let v = theta[sp.dof] + sp.offset;
            let v = if sp.angle { wrap(v) } else { v };
            self.g[sp.dof] -= sp.k * (v - sp.rest) + sp.c * theta_d[sp.dof];
        }
        // Composite-rigid-body columns: the momentum of a unit rate of coordinate i
        // (joint j, child b) is that of b's subtree; entry (i, i') for a coordinate
        // i' of j or of a joint inboard of it is i''s unit motion dotted with it,
        // carried inboard body by body.
        for &(i, i2) in &self.off_path {
            self.mbar[(i, i2)] = 0.0;
        }
        for link in &self.links {
            let ob = k.poses[link.child].c;
            for i in link.dofs.clone() {
                let (v, w) = self.unit[i];
                let (fl, mut fa) = self.column[i].momentum(&v, &w);
                for i2 in link.dofs.start..=i {
                    let (v2, w2) = self.unit[i2];
                    self.mbar[(i, i2)] = v2.dot(&fl) + w2.dot(&fa);
                }
                let (mut at, mut o) = (link.parent, ob);
                while let Some(pb) = at {
                    let op = k.poses[pb].c;
                    fa += (o - op).cross(&fl);
                    o = op;
                    let Some(pl) = self.link_of[pb] else { break };
                    let parent_link = &self.links[pl];
                    for i2 in parent_link.dofs.clone() {
                        let (v2, w2) = self.unit[i2];
                        self.mbar[(i.max(i2), i.min(i2))] = v2.dot(&fl) + w2.dot(&fa);
                    }
                    at = parent_link.parent;
                }
            }
        }
    }

    /// Solve `mbar x = g` into `out` by a Cholesky factorization in place
    /// (`mbar` holds the factor afterwards); `false` if `mbar` is not positive
    /// definite.
    pub(super) fn solve(&mut self, out: &mut [f64]) -> bool {
        let d = self.g.len();
        out.copy_from_slice(&self.g);
        // The factorization takes the matrix and gives its storage back.
        let m = std::mem::replace(&mut self.mbar, DMatrix::zeros(0, 0));
        match Cholesky::new(m) {
            Some(llt) => {
                llt.solve_mut(&mut DVectorViewMut::from_slice(out, d));
                self.mbar = llt.unpack_dirty();
                true
            }
            None => {
                self.mbar = DMatrix::zeros(d, d);
                false
            }
        }
    }
}
