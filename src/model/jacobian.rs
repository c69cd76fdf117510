//! Analytic derivatives of the constraints and of the applied forces, for the
//! Jacobians of the DAE forms.
//!
//! Every constraint row is at most quadratic in `q`: bilinear rows `a(q) . b(q) = c`
//! (rigid bodies, joint axis conditions) have the constant Hessian `A^T B + B^T A`
//! (`a = A q`, `b = B q`); linear rows (joint points, extra slots) and the root rows
//! `q_i = r_i(t)` have none. So `d/dq (Phi_q^T lambda)` and `d/dq (Phi_q v)` below are
//! exact.
//!
//! The applied forces that depend on `q` or `q'` all have the form `Q = tau grad s`
//! for a scalar `s(u)` of a few slot combinations `u = P q` (a joint angle, a slide,
//! a spring length) with `tau = -k (s - s_rest) - c s'` (joint spring-dampers,
//! point-to-point springs) or `tau = f(t) torque` (joint torques). With `g` and `H`
//! the gradient and Hessian of `s` in `u` and `u' = P q'`:
//! `dQ/dq = P^T (-k g g^T - c g (H u')^T + tau H) P` and `dQ/dq' = -c P^T g g^T P`.
//! Gravity, the constant and time-dependent point forces and the external loads do
//! not depend on `q` or `q'`.
use faer::Mat;
use nalgebra::{Matrix3, Vector3};

use super::joint::{cardan, CardanForm};
use super::{JointCoord, LoadTarget, Model, SlotSum};

/// `[w]_x`, the matrix of `w x .`.
fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w[2], w[1], w[2], 0.0, -w[0], -w[1], w[0], 0.0)
}

/// A scalar `s(u)` of a few slot combinations `u = (d_1, d_2, d_3)(q)`: its
/// value, gradient and Hessian with respect to `u`.
struct Local<'a> {
    dirs: Vec<&'a SlotSum>,
    value: f64,
    g: Vec<f64>,
    /// Row-major `3 p x 3 p`.
    h: Vec<f64>,
}

impl<'a> Local<'a> {
    fn new(dirs: Vec<&'a SlotSum>) -> Self {
        let nu = 3 * dirs.len();
        Self {
            dirs,
            value: 0.0,
            g: vec![0.0; nu],
            h: vec![0.0; nu * nu],
        }
    }
    fn nu(&self) -> usize {
        self.g.len()
    }
    fn set_block(&mut self, bi: usize, bj: usize, m: &Matrix3<f64>) {
        let nu = self.nu();
        for a in 0..3 {
            for b in 0..3 {
                self.h[(3 * bi + a) * nu + 3 * bj + b] = m[(a, b)];
            }
        }
    }

    /// The slide `s = gap . axis`.
    fn slide(gap: &'a SlotSum, axis: &'a SlotSum, q: &[f64]) -> Self {
        let mut l = Self::new(vec![gap, axis]);
        let (d, e) = (gap.eval(q), axis.eval(q));
        l.value = d.dot(&e);
        l.g[..3].copy_from_slice(e.as_slice());
        l.g[3..].copy_from_slice(d.as_slice());
        l.set_block(0, 1, &Matrix3::identity());
        l.set_block(1, 0, &Matrix3::identity());
        l
    }

    /// The angle `theta = atan2(y, x)`, `y = (a x b) . e`, `x = a . b`
    /// ([`super::JointAngle`]).
    fn angle(ad: &'a SlotSum, bd: &'a SlotSum, ed: &'a SlotSum, q: &[f64]) -> Self {
        let mut l = Self::new(vec![ad, bd, ed]);
        let (a, b, e) = (ad.eval(q), bd.eval(q), ed.eval(q));
        let (y, x) = (a.cross(&b).dot(&e), a.dot(&b));
        let mut gx = [0.0; 9];
        let mut gy = [0.0; 9];
        gx[..3].copy_from_slice(b.as_slice());
        gx[3..6].copy_from_slice(a.as_slice());
        gy[..3].copy_from_slice(b.cross(&e).as_slice());
        gy[3..6].copy_from_slice(e.cross(&a).as_slice());
        gy[6..].copy_from_slice(a.cross(&b).as_slice());
        // Hessians of x = a . b and of the triple product y = a . (b x e).
        let i3 = Matrix3::identity();
        let mut hx = Local::new(vec![ad, bd, ed]);
        hx.set_block(0, 1, &i3);
        hx.set_block(1, 0, &i3);
        let mut hy = Local::new(vec![ad, bd, ed]);
        hy.set_block(0, 1, &-skew(&e));
        hy.set_block(1, 0, &skew(&e));
        hy.set_block(0, 2, &skew(&b));
        hy.set_block(2, 0, &-skew(&b));
        hy.set_block(1, 2, &-skew(&a));
        hy.set_block(2, 1, &skew(&a));
        l.set_atan2(y, x, &gy, &gx, &hy.h, &hx.h);
        l
    }

    /// Value, gradient and Hessian of `theta = atan2(y, x)` from those of `y` and `x`
    /// (all in this local's `u`): `g = (x gy - y gx) / r2`,
    /// `H = (gy gx^T - gx gy^T + x Hy - y Hx) / r2 - g (2 x gx + 2 y gy)^T / r2`.
    fn set_atan2(&mut self, y: f64, x: f64, gy: &[f64], gx: &[f64], hy: &[f64], hx: &[f64]) {
        let nu = self.nu();
        let r2 = x * x + y * y;
        self.value = y.atan2(x);
        for i in 0..nu {
            self.g[i] = (x * gy[i] - y * gx[i]) / r2;
        }
        for i in 0..nu {
            for j in 0..nu {
                let k = i * nu + j;
                self.h[k] = (gy[i] * gx[j] - gx[i] * gy[j] + x * hy[k] - y * hx[k]) / r2
                    - self.g[i] * (2.0 * x * gx[j] + 2.0 * y * gy[j]) / r2;
            }
        }
    }

    /// A Cardan angle of a spherical joint ([`super::JointCoord::Cardan`]):
    /// `atan2(-(a . b), c . d)` or `asin(a . b)`.
    fn cardan(form: &CardanForm<'a>, q: &[f64]) -> Self {
        let i3 = Matrix3::identity();
        match form {
            CardanForm::Atan2([a, b, c, d]) => {
                let mut l = Self::new(vec![*a, *b, *c, *d]);
                let (av, bv, cv, dv) = (a.eval(q), b.eval(q), c.eval(q), d.eval(q));
                let (y, x) = (-av.dot(&bv), cv.dot(&dv));
                let mut gy = [0.0; 12];
                let mut gx = [0.0; 12];
                gy[..3].copy_from_slice((-bv).as_slice());
                gy[3..6].copy_from_slice((-av).as_slice());
                gx[6..9].copy_from_slice(dv.as_slice());
                gx[9..].copy_from_slice(cv.as_slice());
                let mut hy = Self::new(vec![*a, *b, *c, *d]);
                hy.set_block(0, 1, &-i3);
                hy.set_block(1, 0, &-i3);
                let mut hx = Self::new(vec![*a, *b, *c, *d]);
                hx.set_block(2, 3, &i3);
                hx.set_block(3, 2, &i3);
                l.set_atan2(y, x, &gy, &gx, &hy.h, &hx.h);
                l
            }
            CardanForm::Asin([a, b]) => {
                let mut l = Self::new(vec![*a, *b]);
                let (av, bv) = (a.eval(q), b.eval(q));
                let z = av.dot(&bv).clamp(-1.0, 1.0);
                let sq = (1.0 - z * z).max(f64::MIN_POSITIVE).sqrt();
                l.value = z.asin();
                let mut gz = [0.0; 6];
                gz[..3].copy_from_slice(bv.as_slice());
                gz[3..].copy_from_slice(av.as_slice());
                // H = Hz / s + z gz gz^T / s^3, Hz = [0 I; I 0].
                l.set_block(0, 1, &(i3 / sq));
                l.set_block(1, 0, &(i3 / sq));
                for i in 0..6 {
                    l.g[i] = gz[i] / sq;
                    for j in 0..6 {
                        l.h[i * 6 + j] += z * gz[i] * gz[j] / (sq * sq * sq);
                    }
                }
                l
            }
        }
    }

    /// The length `L = |d|` of `d = gap(q)` (zero length: `None`, no force).
    fn length(gap: &'a SlotSum, q: &[f64]) -> Option<Self> {
        let d = gap.eval(q);
        let len = d.norm();
        if len == 0.0 {
            return None;
        }
        let e = d / len;
        let mut l = Self::new(vec![gap]);
        l.value = len;
        l.g.copy_from_slice(e.as_slice());
        l.set_block(0, 0, &((Matrix3::identity() - e * e.transpose()) / len));
        Some(l)
    }

    /// `u' = P q'`.
    fn rate_u(&self, qd: &[f64]) -> Vec<f64> {
        self.dirs
            .iter()
            .flat_map(|d| {
                let v = d.eval(qd);
                [v[0], v[1], v[2]]
            })
            .collect()
    }

    /// Add the derivatives of `Q = tau P^T g`, `tau = tau0 - k s - c s'` (`tau0`
    /// holds the rest and load terms), into `jac`: `dQ/dq` at `(row, col_q)`,
    /// `dQ/dq'` at `(row, col_v)`.
    #[allow(clippy::too_many_arguments)]
    fn add_force_jacobian(
        &self,
        tau0: f64,
        k: f64,
        c: f64,
        qd: &[f64],
        jac: &mut Mat<f64>,
        row: usize,
        col_q: usize,
        col_v: usize,
    ) {
        let nu = self.nu();
        let ud = self.rate_u(qd);
        let rate: f64 = self.g.iter().zip(&ud).map(|(a, b)| a * b).sum();
        let tau = tau0 - k * self.value - c * rate;
        let mut hud = vec![0.0; nu];
        if c != 0.0 {
            for (i, h) in hud.iter_mut().enumerate() {
                *h = (0..nu).map(|j| self.h[i * nu + j] * ud[j]).sum();
            }
        }
        let mut kq = vec![0.0; nu * nu];
        let mut kv = vec![0.0; nu * nu];
        for i in 0..nu {
            for j in 0..nu {
                let gg = self.g[i] * self.g[j];
                kq[i * nu + j] = -k * gg - c * self.g[i] * hud[j] + tau * self.h[i * nu + j];
                kv[i * nu + j] = -c * gg;
            }
        }
        self.scatter(&kq, jac, row, col_q);
        if c != 0.0 {
            self.scatter(&kv, jac, row, col_v);
        }
    }

    /// `jac[(row.., col..)] += P^T K P` for a row-major `K` in `u`.
    fn scatter(&self, kmat: &[f64], jac: &mut Mat<f64>, row: usize, col: usize) {
        let nu = self.nu();
        for (bi, di) in self.dirs.iter().enumerate() {
            for (bj, dj) in self.dirs.iter().enumerate() {
                for &(ci, si) in &di.terms {
                    for &(cj, sj) in &dj.terms {
                        let w = ci * cj;
                        for a in 0..3 {
                            for b in 0..3 {
                                let kab = kmat[(3 * bi + a) * nu + 3 * bj + b];
                                if kab != 0.0 {
                                    jac[(row + 3 * si + a, col + 3 * sj + b)] += w * kab;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

impl JointCoord {
    fn local<'a>(&'a self, q: &[f64]) -> Option<Local<'a>> {
        match self {
            Self::Angle(a) => Some(Local::angle(&a.a, &a.b, &a.axis, q)),
            Self::Slide { gap, axis } => Some(Local::slide(gap, axis, q)),
            Self::Cardan {
                parent,
                child,
                index,
            } => Some(Local::cardan(&cardan(parent, child, *index), q)),
        }
    }
}

impl Model {
    /// Add `dQ/dq` (at `(row, col_q)`) and `dQ/dq'` (at `(row, col_v)`) of
    /// [`Model::forces`] into `jac`, analytically (module documentation).
    #[allow(clippy::too_many_arguments)]
    pub fn add_forces_jacobian(
        &self,
        q: &[f64],
        qd: &[f64],
        t: f64,
        jac: &mut Mat<f64>,
        row: usize,
        col_q: usize,
        col_v: usize,
    ) {
        for j in &self.joints {
            for (a, coord) in j.coords.iter().enumerate() {
                let (k, c) = (j.stiffness[a], j.damping[a]);
                if k == 0.0 && c == 0.0 {
                    continue;
                }
                if let Some(l) = coord.local(q) {
                    l.add_force_jacobian(k * j.rest[a], k, c, qd, jac, row, col_q, col_v);
                }
            }
        }
        for s in &self.springs {
            let gap = s.b.plus(&s.a.scaled(-1.0));
            if let Some(l) = Local::length(&gap, q) {
                let (k, c) = (s.stiffness, s.damping);
                l.add_force_jacobian(k * s.rest_length, k, c, qd, jac, row, col_q, col_v);
            }
        }
        for l in &self.loads {
            if let LoadTarget::JointTorque { joint, dof, torque } = &l.target {
                let f = l.time.eval(t);
                if f == 0.0 {
                    continue;
                }
                let coord = self.joints.get(*joint).and_then(|j| j.coords.get(*dof));
                if let Some(loc) = coord.and_then(|c| c.local(q)) {
                    // tau = f torque - 0 s - 0 s': the value term must cancel.
                    loc.add_force_jacobian(f * torque, 0.0, 0.0, qd, jac, row, col_q, col_v);
                }
            }
        }
    }

    /// `jac[(row.., col..)] += w d/dq (Phi_q^T lambda)`, exact (constant Hessians of
    /// the bilinear rows; the linear and root rows have none).
    pub fn add_phi_qq_lambda(
        &self,
        lambda: &[f64],
        w: f64,
        jac: &mut Mat<f64>,
        row: usize,
        col: usize,
    ) {
        for (r, c) in self.bilinear.iter().enumerate() {
            let l = w * lambda[r];
            if l == 0.0 {
                continue;
            }
            for &(ca, sa) in &c.a.terms {
                for &(cb, sb) in &c.b.terms {
                    let v = l * ca * cb;
                    for k in 0..3 {
                        jac[(row + 3 * sa + k, col + 3 * sb + k)] += v;
                        jac[(row + 3 * sb + k, col + 3 * sa + k)] += v;
                    }
                }
            }
        }
    }

    /// `jac[(row.., col..)] += w d/dq (Phi_q v)`, exact: row `r` of a bilinear
    /// constraint is `b(v)^T A + a(v)^T B`; the other rows are zero.
    pub fn add_phi_q_v_q(&self, v: &[f64], w: f64, jac: &mut Mat<f64>, row: usize, col: usize) {
        for (r, c) in self.bilinear.iter().enumerate() {
            let (a, b) = (c.a.eval(v), c.b.eval(v));
            c.a.for_grad(&b, |j, x| jac[(row + r, col + j)] += w * x);
            c.b.for_grad(&a, |j, x| jac[(row + r, col + j)] += w * x);
        }
    }

    /// `jac[at] += w Phi_q` and `jac[transpose_at] += w' Phi_q^T` (each given as
    /// `(row, col, w)`), from a `Phi_q` already evaluated.
    pub fn scatter_phi_q(
        phi_q: &Mat<f64>,
        jac: &mut Mat<f64>,
        at: Option<(usize, usize, f64)>,
        transpose_at: Option<(usize, usize, f64)>,
    ) {
        for j in 0..phi_q.ncols() {
            for i in 0..phi_q.nrows() {
                let x = phi_q[(i, j)];
                if x == 0.0 {
                    continue;
                }
                if let Some((r, c, w)) = at {
                    jac[(r + i, c + j)] += w * x;
                }
                if let Some((r, c, w)) = transpose_at {
                    jac[(r + j, c + i)] += w * x;
                }
            }
        }
    }
}
