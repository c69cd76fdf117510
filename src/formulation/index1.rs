use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use wingdyn_solver::{fd_jacobian, Form, Problem, ProblemError};

use super::{add_matvec_t, matvec, Structural};
use crate::model::{Model, ModelError};

/// Index-1 formulation: state `y = [q, q']`; the accelerations solve
/// `[M Phi_q^T; Phi_q 0] [q''; lambda] = [Q; gamma - 2 alpha Phi' - beta^2 Phi]`
/// (Baumgarte terms optional). Drift is monitored and, with `projection`, removed
/// after every output step by projecting `q` and `q'` back onto the constraints.
pub struct Index1 {
    model: Model,
    /// Baumgarte velocity gain (1/s).
    pub alpha: f64,
    /// Baumgarte position gain (1/s).
    pub beta: f64,
    /// Project after every output step.
    pub projection: bool,
    phi_q: Mat<f64>,
    aug: Mat<f64>,
    buf: Vec<f64>,
    phi: Vec<f64>,
    phit: Vec<f64>,
}

impl Index1 {
    /// The formulation with Baumgarte gains `alpha`, `beta` (0 for none).
    pub fn new(model: Model, alpha: f64, beta: f64, projection: bool) -> Self {
        let (n, m) = (model.nq(), model.nc());
        Self {
            phi_q: Mat::zeros(m, n),
            aug: Mat::zeros(n + m, n + m),
            buf: vec![0.0; n + m],
            phi: vec![0.0; m],
            phit: vec![0.0; m],
            model,
            alpha,
            beta,
            projection,
        }
    }

    /// The Lagrange multipliers of the constraints at `(q, q', t)` (without Baumgarte
    /// terms): consistent initial values for the DAE forms.
    pub fn multipliers(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<Vec<f64>, ModelError> {
        let n = self.model.nq();
        self.accelerations(t, q, qd)
            .map_err(|_| ModelError::Singular {
                what: "augmented matrix [M Phi_q^T; Phi_q 0]",
                t,
                hint: "redundant constraints or a massless degree of freedom",
            })?;
        Ok(self.buf[n..].to_vec())
    }

    /// Accelerations and multipliers at `(q, q', t)`, into `self.buf`.
    fn accelerations(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<(), ProblemError> {
        let (n, m) = (self.model.nq(), self.model.nc());
        self.model.phi_q(q, &mut self.phi_q);
        let mass = self.model.mass();
        for j in 0..n {
            for i in 0..n {
                self.aug[(i, j)] = mass[(i, j)];
            }
        }
        for r in 0..m {
            for j in 0..n {
                let v = self.phi_q[(r, j)];
                self.aug[(n + r, j)] = v;
                self.aug[(j, n + r)] = v;
            }
            for c in 0..m {
                self.aug[(n + r, n + c)] = 0.0;
            }
        }
        let mut baumgarte = Vec::new();
        if self.alpha != 0.0 || self.beta != 0.0 {
            // Phi' = Phi_q q' + Phi_t; the acceleration rows get -2 alpha Phi' - beta^2 Phi.
            self.model.phi(q, t, &mut self.phi);
            self.model.phi_t(t, &mut self.phit);
            let mut rate = vec![0.0; m];
            matvec(&self.phi_q, qd, &mut rate);
            baumgarte = (0..m)
                .map(|r| {
                    2.0 * self.alpha * (rate[r] + self.phit[r])
                        + self.beta * self.beta * self.phi[r]
                })
                .collect();
        }
        let (top, bottom) = self.buf.split_at_mut(n);
        self.model.forces(q, qd, t, top);
        self.model.gamma(q, qd, t, bottom);
        for (b, s) in bottom.iter_mut().zip(&baumgarte) {
            *b -= s;
        }
        let lu = self.aug.partial_piv_lu();
        let mut x = Mat::from_fn(n + m, 1, |i, _| self.buf[i]);
        lu.solve_in_place(x.as_mut());
        for i in 0..n + m {
            let v = x[(i, 0)];
            if !v.is_finite() {
                return Err(ProblemError::new(ModelError::Singular {
                    what: "augmented matrix [M Phi_q^T; Phi_q 0]",
                    t,
                    hint: "redundant constraints or a massless degree of freedom",
                }));
            }
            self.buf[i] = v;
        }
        Ok(())
    }
}

impl Problem for Index1 {
    fn dim(&self) -> usize {
        2 * self.model.nq()
    }
    fn form(&self) -> Form {
        Form::Explicit
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        let n = self.model.nq();
        let (q, qd) = y.split_at(n);
        self.accelerations(t, q, qd)?;
        f[..n].copy_from_slice(qd);
        f[n..].copy_from_slice(&self.buf[..n]);
        Ok(())
    }

    /// Analytic `df/dy`. With `A x = b`, `A = [M Phi_q^T; Phi_q 0]`,
    /// `x = [q''; lambda]`: `dx = A^-1 (db - dA x)`, where
    /// `dA x = [(Phi_q^T lambda)_q; (Phi_q q'')_q] dq` (exact: constant constraint
    /// Hessians), `db = [Q_q dq + Q_v dq'; gamma_q' dq' - 2 alpha ((Phi_q q')_q dq +
    /// Phi_q dq') - beta^2 Phi_q dq]` with `gamma_q' = -2 (Phi_q q')_q` (gamma has no
    /// `q` dependence: its bilinear rows are `-2 a(q') . b(q')`).
    fn rhs_jacobian(&mut self, t: f64, y: &[f64], jac: &mut Mat<f64>) -> Result<(), ProblemError> {
        let (n, m) = (self.model.nq(), self.model.nc());
        let (q, qd) = y.split_at(n);
        // x = [q''; lambda] and the matrix A at (q, q').
        self.accelerations(t, q, qd)?;
        let (acc, lam) = self.buf.split_at(n);
        // b' - A' x as an (n + m) x 2n matrix: columns dq, then dq'.
        let mut rhs = Mat::zeros(n + m, 2 * n);
        self.model.add_forces_jacobian(q, qd, t, &mut rhs, 0, 0, n);
        self.model.add_phi_qq_lambda(lam, -1.0, &mut rhs, 0, 0);
        self.model.add_phi_q_v_q(acc, -1.0, &mut rhs, n, 0);
        self.model.add_phi_q_v_q(qd, -2.0, &mut rhs, n, n);
        if self.alpha != 0.0 || self.beta != 0.0 {
            self.model
                .add_phi_q_v_q(qd, -2.0 * self.alpha, &mut rhs, n, 0);
            for r in 0..m {
                for j in 0..n {
                    let v = self.phi_q[(r, j)];
                    rhs[(n + r, j)] -= self.beta * self.beta * v;
                    rhs[(n + r, n + j)] -= 2.0 * self.alpha * v;
                }
            }
        }
        let lu = self.aug.partial_piv_lu();
        lu.solve_in_place(rhs.as_mut());
        if (0..2 * n).any(|j| (0..n).any(|i| !rhs[(i, j)].is_finite())) {
            // Fallback: A singular up to round-off may still give a finite x for the
            // right-hand side b but not for every column of db - dA x; finite
            // differences of the right-hand side then do what they did before.
            return fd_jacobian(self, t, y, jac);
        }
        jac.fill(0.0);
        for i in 0..n {
            jac[(i, n + i)] = 1.0;
        }
        for j in 0..2 * n {
            for i in 0..n {
                jac[(n + i, j)] = rhs[(i, j)];
            }
        }
        Ok(())
    }
}

impl Structural for Index1 {
    fn model(&self) -> &Model {
        &self.model
    }
    fn model_mut(&mut self) -> &mut Model {
        &mut self.model
    }
    fn natural(&mut self, _t: f64, y: &[f64], q: &mut [f64], qd: &mut [f64]) {
        let n = self.model.nq();
        q.copy_from_slice(&y[..n]);
        qd.copy_from_slice(&y[n..2 * n]);
    }
    fn state_from(
        &mut self,
        _t: f64,
        _th: &[f64],
        _thd: &[f64],
        q: &[f64],
        qd: &[f64],
    ) -> Vec<f64> {
        q.iter().chain(qd).copied().collect()
    }
    fn project(&mut self, t: f64, y: &mut [f64]) -> bool {
        if !self.projection {
            return false;
        }
        project(
            &self.model,
            t,
            y,
            &mut self.phi_q,
            &mut self.phi,
            &mut self.phit,
        )
    }
}

/// Violation below which the state is left alone: projecting away round-off would
/// only restart the integrator.
const PROJECTION_THRESHOLD: f64 = 1e-10;

/// Minimum-norm projection of `y = [q, q', ...]` onto `Phi = 0` (Gauss-Newton, up to
/// five iterations) and `Phi_q q' + Phi_t = 0`, when either violation exceeds
/// [`PROJECTION_THRESHOLD`]; returns whether the state changed.
pub(crate) fn project(
    model: &Model,
    t: f64,
    y: &mut [f64],
    phi_q: &mut Mat<f64>,
    phi: &mut [f64],
    phit: &mut [f64],
) -> bool {
    let n = model.nq();
    {
        model.phi(&y[..n], t, phi);
        model.phi_q(&y[..n], phi_q);
        model.phi_t(t, phit);
        let mut rate = vec![0.0; phit.len()];
        matvec(phi_q, &y[n..2 * n], &mut rate);
        let worst = phi
            .iter()
            .zip(&rate)
            .zip(phit.iter())
            .map(|((p, r), pt)| p.abs().max((r + pt).abs()))
            .fold(0.0f64, f64::max);
        if worst < PROJECTION_THRESHOLD {
            return false;
        }
    }
    let solve_normal = |phi_q: &Mat<f64>, r: &[f64]| -> Option<Vec<f64>> {
        let a = phi_q * phi_q.transpose();
        let llt = a.llt(Side::Lower).ok()?;
        let mut x = Mat::from_fn(r.len(), 1, |i, _| r[i]);
        llt.solve_in_place(x.as_mut());
        let lam: Vec<f64> = (0..r.len()).map(|i| x[(i, 0)]).collect();
        let mut dq = vec![0.0; n];
        add_matvec_t(phi_q, &lam, &mut dq);
        Some(dq)
    };
    for _ in 0..5 {
        model.phi(&y[..n], t, phi);
        let norm = phi.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        if norm < 1e-14 {
            break;
        }
        model.phi_q(&y[..n], phi_q);
        match solve_normal(phi_q, phi) {
            Some(dq) => {
                for i in 0..n {
                    y[i] -= dq[i];
                }
            }
            None => return false,
        }
    }
    model.phi_q(&y[..n], phi_q);
    model.phi_t(t, phit);
    let mut rate = vec![0.0; phit.len()];
    matvec(phi_q, &y[n..2 * n], &mut rate);
    for (r, p) in rate.iter_mut().zip(phit.iter()) {
        *r += p;
    }
    if let Some(dv) = solve_normal(phi_q, &rate) {
        for i in 0..n {
            y[n + i] -= dv[i];
        }
    }
    true
}
