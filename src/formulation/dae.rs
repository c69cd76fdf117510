//! The DAE forms for implicit backends, both with a constant mass matrix so that
//! IDA and diffsol can take them as `M y' = f(t, y)`.
use faer::Mat;
use wingdyn_solver::{Form, Problem, ProblemError};

use super::{accelerations_of_rate, project_onto, Index1, ProjectionThresholds, Structural};
use crate::model::{Model, ModelError};

fn block_mass(model: &Model, extra: usize) -> Mat<f64> {
    let n = model.nq();
    let mut m = Mat::zeros(2 * n + extra, 2 * n + extra);
    for i in 0..n {
        m[(i, i)] = 1.0;
    }
    let mass = model.mass();
    for j in 0..n {
        for i in 0..n {
            m[(n + i, n + j)] = mass[(i, j)];
        }
    }
    m
}

/// `F = M y' - f(t, y)` for `y = [q, v, ...]` with `M = diag(I, M_q, 0)`, where
/// `res` holds `f` on entry: `M_q v'` by the mass's block structure, since the
/// trait's default multiplies by the dense block mass, whose order is two to four
/// times the coordinates'.
fn mass_residual(model: &Model, yp: &[f64], mass_rate: &mut [f64], res: &mut [f64]) {
    let n = model.nq();
    model.mass_mul(&yp[n..2 * n], mass_rate);
    for i in 0..n {
        res[i] = yp[i] - res[i];
        res[n + i] = mass_rate[i] - res[n + i];
    }
    for r in &mut res[2 * n..] {
        *r = -*r;
    }
}

/// Consistent multipliers `lambda` at `(q, q', t)` from the index-1 system.
fn consistent_lambda(model: &Model, t: f64, q: &[f64], qd: &[f64]) -> Result<Vec<f64>, ModelError> {
    let mut index1 = Index1::new(model.clone(), 0.0, 0.0, false);
    index1.multipliers(t, q, qd)
}

/// The index-3 DAE as it stands: `y = [q, v, lambda]`,
/// `q' = v`, `M v' = Q - Phi_q^T lambda`, `0 = Phi(q, t)`.
pub struct Index3 {
    model: Model,
    mass: Mat<f64>,
    phi_q: Mat<f64>,
    mass_rate: Vec<f64>,
}

impl Index3 {
    /// The formulation.
    pub fn new(model: Model) -> Self {
        let (n, m) = (model.nq(), model.nc());
        Self {
            mass: block_mass(&model, m),
            phi_q: Mat::zeros(m, n),
            mass_rate: vec![0.0; n],
            model,
        }
    }
}

impl Problem for Index3 {
    fn dim(&self) -> usize {
        2 * self.model.nq() + self.model.nc()
    }
    fn form(&self) -> Form {
        super::FormulationKind::Index3.form()
    }
    fn mass(&self) -> Option<&Mat<f64>> {
        Some(&self.mass)
    }
    fn second_order_coordinates(&self) -> Option<usize> {
        Some(self.model.nq())
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        let n = self.model.nq();
        let (q, rest) = y.split_at(n);
        let (v, lam) = rest.split_at(n);
        f[..n].copy_from_slice(v);
        let force = &mut f[n..2 * n];
        self.model.forces(q, v, t, force);
        // Phi_q^T lambda from the sparse entries: a dense Phi_q is mostly zeros.
        self.model
            .for_phi_q(q, |r, j, value| force[j] -= value * lam[r]);
        self.model.phi(q, t, &mut f[2 * n..]);
        Ok(())
    }
    fn residual(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        res: &mut [f64],
    ) -> Result<(), ProblemError> {
        self.rhs(t, y, res)?;
        mass_residual(&self.model, yp, &mut self.mass_rate, res);
        Ok(())
    }
    /// Analytic `df/dy`: `[[0, I, 0], [Q_q - (Phi_q^T lambda)_q, Q_v, -Phi_q^T],
    /// [Phi_q, 0, 0]]` (`Model::add_forces_jacobian`; the constraint terms are exact
    /// since every constraint is at most quadratic in `q`).
    fn rhs_jacobian(&mut self, t: f64, y: &[f64], jac: &mut Mat<f64>) -> Result<(), ProblemError> {
        let n = self.model.nq();
        let (q, rest) = y.split_at(n);
        let (v, lam) = rest.split_at(n);
        jac.fill(0.0);
        for i in 0..n {
            jac[(i, n + i)] = 1.0;
        }
        self.model.add_forces_jacobian(q, v, t, jac, n, 0, n);
        self.model.add_phi_qq_lambda(lam, -1.0, jac, n, 0);
        self.model.phi_q(q, &mut self.phi_q);
        Model::scatter_phi_q(
            &self.phi_q,
            jac,
            Some((2 * n, 0, 1.0)),
            Some((n, 2 * n, -1.0)),
        );
        Ok(())
    }
    fn velocity_constraints(
        &mut self,
        t: f64,
        y: &[f64],
        rates: &mut [f64],
        phi_q: &mut Vec<(usize, usize, f64)>,
    ) -> Result<bool, ProblemError> {
        let n = self.model.nq();
        self.model
            .velocity_constraints(&y[..n], &y[n..2 * n], t, rates);
        phi_q.clear();
        self.model
            .for_phi_q(&y[..n], |r, j, v| phi_q.push((r, j, v)));
        Ok(true)
    }

    fn acceleration_constraints(
        &mut self,
        t: f64,
        y: &[f64],
        acc: &[f64],
        out: &mut [f64],
    ) -> Result<bool, ProblemError> {
        let n = self.model.nq();
        self.model.gamma(&y[..n], &y[n..2 * n], t, out);
        out.iter_mut().for_each(|g| *g = -*g);
        self.model
            .for_phi_q(&y[..n], |r, j, v| out[r] += v * acc[j]);
        Ok(true)
    }
}

impl Structural for Index3 {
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
    fn natural_accelerations(
        &mut self,
        _t: f64,
        _y: &[f64],
        yp: Option<&[f64]>,
        qdd: &mut [f64],
    ) -> bool {
        accelerations_of_rate(yp, qdd)
    }
    fn state_from(&mut self, t: f64, _th: &[f64], _thd: &[f64], q: &[f64], qd: &[f64]) -> Vec<f64> {
        let lam =
            consistent_lambda(&self.model, t, q, qd).unwrap_or_else(|_| vec![0.0; self.model.nc()]);
        q.iter().chain(qd).chain(&lam).copied().collect()
    }
}

/// Stabilized index-2 (Gear-Gupta-Leimkuhler): `y = [q, v, lambda, mu]`,
/// `q' = v - Phi_q^T mu`, `M v' = Q - Phi_q^T lambda`, `0 = Phi`, `0 = Phi_q v + Phi_t`.
pub struct Ggl {
    model: Model,
    mass: Mat<f64>,
    phi_q: Mat<f64>,
    phit: Vec<f64>,
    mass_rate: Vec<f64>,
}

impl Ggl {
    /// The formulation.
    pub fn new(model: Model) -> Self {
        let (n, m) = (model.nq(), model.nc());
        Self {
            mass: block_mass(&model, 2 * m),
            phi_q: Mat::zeros(m, n),
            phit: vec![0.0; m],
            mass_rate: vec![0.0; n],
            model,
        }
    }
}

impl Problem for Ggl {
    fn dim(&self) -> usize {
        2 * self.model.nq() + 2 * self.model.nc()
    }
    fn form(&self) -> Form {
        super::FormulationKind::Ggl.form()
    }
    fn mass(&self) -> Option<&Mat<f64>> {
        Some(&self.mass)
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        let (n, m) = (self.model.nq(), self.model.nc());
        let q = &y[..n];
        let v = &y[n..2 * n];
        let lam = &y[2 * n..2 * n + m];
        let mu = &y[2 * n + m..];
        f[..n].copy_from_slice(v);
        self.model.forces(q, v, t, &mut f[n..2 * n]);
        self.model.phi(q, t, &mut f[2 * n..2 * n + m]);
        self.model.phi_t(t, &mut f[2 * n + m..]);
        // q' = v - Phi_q^T mu, M v' = Q - Phi_q^T lambda and the rate Phi_q v + Phi_t
        // from the sparse entries of Phi_q, as in [`Index3`].
        let rate0 = 2 * n + m;
        self.model.for_phi_q(q, |r, j, value| {
            f[j] -= value * mu[r];
            f[n + j] -= value * lam[r];
            f[rate0 + r] += value * v[j];
        });
        Ok(())
    }
    fn residual(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        res: &mut [f64],
    ) -> Result<(), ProblemError> {
        self.rhs(t, y, res)?;
        mass_residual(&self.model, yp, &mut self.mass_rate, res);
        Ok(())
    }
    /// `h` on `lambda`, as for any index-2 multiplier, and `h^2` on `mu`: its Newton
    /// correction is `(Phi_q Phi_q^T)^-1` times the position residual over `h`, so
    /// it carries the round-off of `Phi(q)` times `1 / h`; weighted by
    /// `h / (rtol |mu| + atol)` that is `eps / atol` at every step, and at tight
    /// tolerances (atol 1e-12 on Andrews' squeezer) IDA's convergence-rate test
    /// then fails on noise alone. With `h^2` the noise falls with the step.
    fn error_weight_powers(&self) -> Option<Vec<u8>> {
        let (n, m) = (self.model.nq(), self.model.nc());
        let mut p = vec![0; 2 * n];
        p.extend(std::iter::repeat_n(1, m));
        p.extend(std::iter::repeat_n(2, m));
        Some(p)
    }
    /// Analytic `df/dy`: `[[-(Phi_q^T mu)_q, I, 0, -Phi_q^T],
    /// [Q_q - (Phi_q^T lambda)_q, Q_v, -Phi_q^T, 0], [Phi_q, 0, 0, 0],
    /// [(Phi_q v)_q, Phi_q, 0, 0]]` (exact constraint terms, as for [`Index3`]).
    fn rhs_jacobian(&mut self, t: f64, y: &[f64], jac: &mut Mat<f64>) -> Result<(), ProblemError> {
        let (n, m) = (self.model.nq(), self.model.nc());
        let q = &y[..n];
        let v = &y[n..2 * n];
        let lam = &y[2 * n..2 * n + m];
        let mu = &y[2 * n + m..];
        jac.fill(0.0);
        for i in 0..n {
            jac[(i, n + i)] = 1.0;
        }
        self.model.add_phi_qq_lambda(mu, -1.0, jac, 0, 0);
        self.model.add_forces_jacobian(q, v, t, jac, n, 0, n);
        self.model.add_phi_qq_lambda(lam, -1.0, jac, n, 0);
        self.model.add_phi_q_v_q(v, 1.0, jac, 2 * n + m, 0);
        self.model.phi_q(q, &mut self.phi_q);
        let mu0 = 2 * n + m;
        Model::scatter_phi_q(
            &self.phi_q,
            jac,
            Some((2 * n, 0, 1.0)),
            Some((0, mu0, -1.0)),
        );
        Model::scatter_phi_q(
            &self.phi_q,
            jac,
            Some((mu0, n, 1.0)),
            Some((n, 2 * n, -1.0)),
        );
        Ok(())
    }
}

impl Structural for Ggl {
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
    fn natural_accelerations(
        &mut self,
        _t: f64,
        _y: &[f64],
        yp: Option<&[f64]>,
        qdd: &mut [f64],
    ) -> bool {
        accelerations_of_rate(yp, qdd)
    }
    fn state_from(&mut self, t: f64, _th: &[f64], _thd: &[f64], q: &[f64], qd: &[f64]) -> Vec<f64> {
        let m = self.model.nc();
        let lam = consistent_lambda(&self.model, t, q, qd).unwrap_or_else(|_| vec![0.0; m]);
        q.iter()
            .chain(qd)
            .chain(&lam)
            .chain(&vec![0.0; m])
            .copied()
            .collect()
    }
    fn corrects_samples(&self) -> bool {
        true
    }
    /// The least-norm move of the sample's `q` and `v` onto `Phi = 0` and
    /// `Phi_q v + Phi_t = 0`, whatever the violation; the multipliers stay as
    /// sampled.
    fn correct_sample(&mut self, t: f64, y: &mut [f64]) -> f64 {
        let mut phi = vec![0.0; self.model.nc()];
        project_onto(
            &self.model,
            t,
            y,
            ProjectionThresholds::always(),
            (&mut self.phi_q, &mut phi, &mut self.phit),
        )
        .unwrap_or(0.0)
    }
}
