//! The constraints of the model: residuals `Phi(q, t)`, their Jacobian `Phi_q`
//! (bilinear rows give entries linear in `q`), `Phi_t` of the rheonomic rows (the
//! prescribed root and the drives) and the acceleration right-hand side `gamma`.
use faer::Mat;

use super::Model;

impl Model {
    /// Constraint residuals `Phi(q, t)`.
    pub fn phi(&self, q: &[f64], t: f64, out: &mut [f64]) {
        let mut nb = self.bilinear.len();
        for (r, c) in self.bilinear.iter().enumerate() {
            out[r] = c.a.eval(q).dot(&c.b.eval(q)) - c.c;
        }
        for (i, l) in self.linear.iter().enumerate() {
            let v = l.d.eval(q) - l.c;
            out[nb + 3 * i..nb + 3 * i + 3].copy_from_slice(v.as_slice());
        }
        nb += 3 * self.linear.len();
        let pose = self.root_pose(t);
        for (i, &s) in self.root.slots.iter().enumerate() {
            let x = self.root_slot(&pose, s).0;
            for k in 0..3 {
                out[nb + 3 * i + k] = q[3 * s + k] - x[k];
            }
        }
        let nd = self.drive_row();
        for (i, d) in self.drives.iter().enumerate() {
            out[nd + i] = d.point.eval(q)[d.axis] - d.reference - d.signal.eval(t).0;
        }
    }

    /// Constraint Jacobian `Phi_q` (dense, nc x nq), overwritten.
    pub fn phi_q(&self, q: &[f64], out: &mut Mat<f64>) {
        out.fill(0.0);
        self.for_phi_q(q, |r, j, v| out[(r, j)] += v);
    }

    /// Call `f(row, column, value)` for the entries of `Phi_q` at `q`; entries of the
    /// same position add up. The sequence of positions is the same for every `q` (a
    /// bilinear row's gradient has a nonzero slot for each term of its two
    /// directions, whatever their values; linear and prescribed rows are constant),
    /// so a sparse pattern built from one call holds for all.
    pub fn for_phi_q(&self, q: &[f64], mut f: impl FnMut(usize, usize, f64)) {
        let mut nb = self.bilinear.len();
        for (r, c) in self.bilinear.iter().enumerate() {
            let (a, b) = (c.a.eval(q), c.b.eval(q));
            c.a.for_grad(&b, |j, v| f(r, j, v));
            c.b.for_grad(&a, |j, v| f(r, j, v));
        }
        for (i, l) in self.linear.iter().enumerate() {
            for &(c, s) in &l.d.terms {
                for k in 0..3 {
                    f(nb + 3 * i + k, 3 * s + k, c);
                }
            }
        }
        nb += 3 * self.linear.len();
        for (i, &s) in self.root.slots.iter().enumerate() {
            for k in 0..3 {
                f(nb + 3 * i + k, 3 * s + k, 1.0);
            }
        }
        nb += 3 * self.root.slots.len();
        for (i, d) in self.drives.iter().enumerate() {
            for &(c, s) in &d.point.terms {
                f(nb + i, 3 * s + d.axis, c);
            }
        }
    }

    /// The mass matrix as slot blocks `(row slot, column slot, value)`, each block
    /// `value * I3`.
    pub fn mass_blocks(&self) -> &[(usize, usize, f64)] {
        &self.mass_blocks
    }

    /// `Phi_t`, the explicit time derivative of the constraints.
    pub fn phi_t(&self, t: f64, out: &mut [f64]) {
        let nb = self.bilinear.len() + 3 * self.linear.len();
        out[..nb].fill(0.0);
        let pose = self.root_pose(t);
        for (i, &s) in self.root.slots.iter().enumerate() {
            let v = self.root_slot(&pose, s).1;
            for k in 0..3 {
                out[nb + 3 * i + k] = -v[k];
            }
        }
        let nd = self.drive_row();
        for (i, d) in self.drives.iter().enumerate() {
            out[nd + i] = -d.signal.eval(t).1;
        }
    }

    /// `gamma = -(Phi_q q')_q q' - 2 Phi_qt q' - Phi_tt`, the right-hand side of the
    /// acceleration constraints `Phi_q q'' = gamma`.
    pub fn gamma(&self, _q: &[f64], qd: &[f64], t: f64, out: &mut [f64]) {
        let nb = self.bilinear.len() + 3 * self.linear.len();
        for (r, c) in self.bilinear.iter().enumerate() {
            out[r] = -2.0 * c.a.eval(qd).dot(&c.b.eval(qd));
        }
        out[self.bilinear.len()..nb].fill(0.0);
        let pose = self.root_pose(t);
        for (i, &s) in self.root.slots.iter().enumerate() {
            let a = self.root_slot(&pose, s).2;
            for k in 0..3 {
                out[nb + 3 * i + k] = a[k];
            }
        }
        let nd = self.drive_row();
        for (i, d) in self.drives.iter().enumerate() {
            out[nd + i] = d.signal.eval(t).2;
        }
    }

    /// The velocity constraints `Phi_q q' + Phi_t` at `(q, q', t)` into `out`: zero
    /// on the motion.
    pub fn velocity_constraints(&self, q: &[f64], qd: &[f64], t: f64, out: &mut [f64]) {
        self.phi_t(t, out);
        self.for_phi_q(q, |r, j, v| out[r] += v * qd[j]);
    }

    /// The acceleration constraints `Phi_q q'' - gamma` at `(q, q', q'', t)` into
    /// `out`: zero on the motion.
    pub fn acceleration_constraints(
        &self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        t: f64,
        out: &mut [f64],
    ) {
        self.gamma(q, qd, t, out);
        out.iter_mut().for_each(|g| *g = -*g);
        self.for_phi_q(q, |r, j, v| out[r] += v * qdd[j]);
    }
}
