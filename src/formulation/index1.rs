use faer::linalg::solvers::Solve;
use faer::{Mat, MatMut, Side};
use wingdyn_solver::{fd_jacobian, Form, Problem, ProblemError, SparseLu};

use super::kkt::ReducedKkt;
use super::{add_matvec_t, matvec, Structural};
use crate::model::{Model, ModelError};

/// Index-1 formulation: state `y = [q, q']`; the accelerations solve
/// `[M Phi_q^T; Phi_q 0] [q''; lambda] = [Q; gamma - 2 alpha Phi' - beta^2 Phi]`
/// (Baumgarte terms optional). Drift is monitored and, with `projection`, removed
/// after every output step by projecting `q` and `q'` back onto the constraints.
///
/// The augmented matrix is sparse with a pattern that does not depend on `q`
/// ([`Model::for_phi_q`]). Where the coordinates the constraints leave free carry a
/// positive definite mass (every model whose massless slots are prescribed), it is
/// solved by a sparse `L D L^T` of the reduced system without pivoting, in an order
/// fixed once (`formulation/kkt.rs`). Otherwise a sparse LU (faer, COLAMD column order,
/// partial pivoting on rows) does it, and a dense LU if faer cannot allocate either.
/// Each evaluation refills the values in place and refactors numerically.
pub struct Index1 {
    model: Model,
    /// Baumgarte velocity gain (1/s).
    pub alpha: f64,
    /// Baumgarte position gain (1/s).
    pub beta: f64,
    /// Project after every output step.
    pub projection: bool,
    /// The violations above which the projection acts
    /// ([`Index1::with_projection_tolerances`]).
    projection_threshold: Thresholds,
    solver: Solver,
    /// `Phi_q` for the projection (dense normal equations, once per output step).
    phi_q: Mat<f64>,
    buf: Vec<f64>,
    phi: Vec<f64>,
    phit: Vec<f64>,
    /// `Phi_q q' + Phi_t` for the Baumgarte terms.
    rate: Vec<f64>,
    /// Right-hand sides of the analytic Jacobian, `(nq + nc) x 2 nq`.
    jac_rhs: Mat<f64>,
}

/// How the augmented system is factored.
enum Solver {
    Reduced(Box<ReducedKkt>),
    Sparse(Box<Sparse>),
    Dense(Mat<f64>),
}

/// The augmented matrix `[M Phi_q^T; Phi_q 0]` as a [`SparseLu`], with the constant
/// part and where each constraint derivative goes.
struct Sparse {
    lu: SparseLu,
    /// The constant part (`M`) in the pattern's order.
    base: Vec<f64>,
    /// For the `k`-th entry of [`Model::for_phi_q`], its positions in the values in
    /// the lower (`Phi_q`) and upper (`Phi_q^T`) blocks.
    phi_pos: Vec<(usize, usize)>,
}

impl Sparse {
    /// The pattern and symbolic factorization, or `None` if faer cannot allocate them.
    fn new(model: &Model, max_rhs: usize) -> Option<Self> {
        let (n, m) = (model.nq(), model.nc());
        let mut idx = Vec::new();
        for &(si, sj, _) in model.mass_blocks() {
            for k in 0..3 {
                idx.push((3 * si + k, 3 * sj + k));
            }
        }
        let n_mass = idx.len();
        model.for_phi_q(&model.q_ref, |r, j, _| {
            idx.push((n + r, j));
            idx.push((j, n + r));
        });
        let lu = SparseLu::new(n + m, &idx, max_rhs)?;
        let pos = |&(i, j): &(usize, usize)| lu.position(i, j);
        let mut base = vec![0.0; lu.entries().count()];
        let mut at = 0;
        for &(_, _, v) in model.mass_blocks() {
            for _ in 0..3 {
                base[pos(&idx[at])?] += v;
                at += 1;
            }
        }
        let phi_pos = idx[n_mass..]
            .chunks_exact(2)
            .map(|p| Some((pos(&p[0])?, pos(&p[1])?)))
            .collect::<Option<Vec<_>>>()?;
        Some(Self { lu, base, phi_pos })
    }

    /// Refill the values at `q` (and `rate += Phi_q q'` if `qd` is given) and factor.
    fn factor(&mut self, model: &Model, q: &[f64], qd: Option<(&[f64], &mut [f64])>) -> bool {
        let values = self.lu.values_mut();
        values.copy_from_slice(&self.base);
        let pos = &self.phi_pos;
        let mut k = 0;
        match qd {
            Some((qd, rate)) => model.for_phi_q(q, |r, j, v| {
                let (lo, up) = pos[k];
                values[lo] += v;
                values[up] += v;
                rate[r] += v * qd[j];
                k += 1;
            }),
            None => model.for_phi_q(q, |_, _, v| {
                let (lo, up) = pos[k];
                values[lo] += v;
                values[up] += v;
                k += 1;
            }),
        }
        self.lu.factor()
    }

    /// Solve in place with the last factorization.
    fn solve(&mut self, rhs: MatMut<'_, f64>) {
        self.lu.solve(rhs);
    }
}

/// The error of a singular augmented matrix at `t`.
fn singular(t: f64) -> ModelError {
    ModelError::Singular {
        what: "augmented matrix [M Phi_q^T; Phi_q 0]",
        t,
        hint: "redundant constraints or a massless degree of freedom",
    }
}

/// Fill the dense augmented matrix `[M Phi_q^T; Phi_q 0]` at `q`.
fn fill_dense(model: &Model, q: &[f64], aug: &mut Mat<f64>) {
    let n = model.nq();
    aug.fill(0.0);
    let mass = model.mass();
    for j in 0..n {
        for i in 0..n {
            aug[(i, j)] = mass[(i, j)];
        }
    }
    model.for_phi_q(q, |r, j, v| {
        aug[(n + r, j)] += v;
        aug[(j, n + r)] += v;
    });
}

impl Index1 {
    /// The formulation with Baumgarte gains `alpha`, `beta` (0 for none).
    pub fn new(model: Model, alpha: f64, beta: f64, projection: bool) -> Self {
        let (n, m) = (model.nq(), model.nc());
        let solver = if let Some(r) = ReducedKkt::new(&model, 2 * n) {
            Solver::Reduced(Box::new(r))
        } else if let Some(s) = Sparse::new(&model, 2 * n) {
            Solver::Sparse(Box::new(s))
        } else {
            Solver::Dense(Mat::zeros(n + m, n + m))
        };
        Self {
            solver,
            phi_q: Mat::zeros(m, n),
            buf: vec![0.0; n + m],
            phi: vec![0.0; m],
            phit: vec![0.0; m],
            rate: vec![0.0; m],
            jac_rhs: Mat::zeros(0, 0),
            projection_threshold: Thresholds::floor(),
            model,
            alpha,
            beta,
            projection,
        }
    }

    /// The projection's thresholds for a backend of tolerances `(rtol, atol)` (`None`
    /// for a fixed-step one): a multiple of the position and rate errors the
    /// tolerance accepts.
    pub fn with_projection_tolerances(mut self, tolerances: Option<(f64, f64)>) -> Self {
        self.projection_threshold = Thresholds::new(&self.model, tolerances);
        self
    }

    /// The Lagrange multipliers of the constraints at `(q, q', t)` (without Baumgarte
    /// terms): consistent initial values for the DAE forms.
    pub fn multipliers(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<Vec<f64>, ModelError> {
        let n = self.model.nq();
        self.accelerations(t, q, qd).map_err(|_| singular(t))?;
        Ok(self.buf[n..].to_vec())
    }

    /// The velocities just after the constraints are imposed at `(q, t)` by an
    /// impulse on a system moving with `qd`: `[M Phi_q^T; Phi_q 0] [q'+; mu] =
    /// [M q'; -Phi_t]`, the velocities nearest `qd` in the kinetic-energy norm that
    /// satisfy `Phi_q q'+ + Phi_t = 0` (`mu` is the impulse). A consistent start for
    /// drives whose motion does not begin at rest.
    pub fn impulsive_velocities(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
    ) -> Result<Vec<f64>, ModelError> {
        let n = self.model.nq();
        if !self.factor(q, None) {
            return Err(singular(t));
        }
        let mut buf = vec![0.0; self.buf.len()];
        let dim = buf.len();
        self.model.mass_mul(qd, &mut buf[..n]);
        self.model.phi_t(t, &mut buf[n..]);
        for b in &mut buf[n..] {
            *b = -*b;
        }
        self.solve(MatMut::from_column_major_slice_mut(&mut buf, dim, 1));
        if buf.iter().any(|v| !v.is_finite()) {
            return Err(singular(t));
        }
        buf.truncate(n);
        Ok(buf)
    }

    fn baumgarte(&self) -> bool {
        self.alpha != 0.0 || self.beta != 0.0
    }

    /// Factor the augmented matrix at `q` and set up its right-hand side in
    /// `self.buf`; with Baumgarte terms, `self.rate = Phi_q q'` on the way.
    /// Factor the augmented matrix at `q`; with `qd`, also `self.rate = Phi_q q'`.
    /// `false` if the factorization failed.
    fn factor(&mut self, q: &[f64], qd: Option<&[f64]>) -> bool {
        self.rate.fill(0.0);
        match &mut self.solver {
            Solver::Reduced(r) => r.factor(&self.model, q, qd.map(|qd| (qd, &mut self.rate[..]))),
            Solver::Sparse(s) => s.factor(&self.model, q, qd.map(|qd| (qd, &mut self.rate[..]))),
            Solver::Dense(aug) => {
                fill_dense(&self.model, q, aug);
                if let Some(qd) = qd {
                    let rate = &mut self.rate;
                    self.model.for_phi_q(q, |r, j, v| rate[r] += v * qd[j]);
                }
                true
            }
        }
    }

    fn factor_and_rhs(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<(), ProblemError> {
        let n = self.model.nq();
        let baumgarte = self.baumgarte();
        if !self.factor(q, baumgarte.then_some(qd)) {
            return Err(ProblemError::new(singular(t)));
        }
        let (top, bottom) = self.buf.split_at_mut(n);
        self.model.forces(q, qd, t, top);
        self.model.gamma(q, qd, t, bottom);
        if baumgarte {
            // Phi' = Phi_q q' + Phi_t; the acceleration rows get -2 alpha Phi' - beta^2 Phi.
            self.model.phi(q, t, &mut self.phi);
            self.model.phi_t(t, &mut self.phit);
            for (r, b) in bottom.iter_mut().enumerate() {
                *b -= 2.0 * self.alpha * (self.rate[r] + self.phit[r])
                    + self.beta * self.beta * self.phi[r];
            }
        }
        Ok(())
    }

    /// Solve with the last factorization, in place.
    fn solve(&mut self, rhs: MatMut<'_, f64>) {
        match &mut self.solver {
            Solver::Reduced(r) => r.solve(rhs),
            Solver::Sparse(s) => s.solve(rhs),
            Solver::Dense(aug) => aug.partial_piv_lu().solve_in_place(rhs),
        }
    }

    /// Accelerations and multipliers at `(q, q', t)`, into `self.buf`.
    fn accelerations(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<(), ProblemError> {
        self.factor_and_rhs(t, q, qd)?;
        let mut buf = std::mem::take(&mut self.buf);
        let dim = buf.len();
        self.solve(MatMut::from_column_major_slice_mut(&mut buf, dim, 1));
        self.buf = buf;
        if self.buf.iter().any(|v| !v.is_finite()) {
            return Err(ProblemError::new(singular(t)));
        }
        Ok(())
    }
}

impl Problem for Index1 {
    fn dim(&self) -> usize {
        2 * self.model.nq()
    }
    fn form(&self) -> Form {
        super::FormulationKind::Index1 {
            alpha: self.alpha,
            beta: self.beta,
            projection: self.projection,
        }
        .form()
    }
    /// `y = [q, q']`.
    fn second_order_coordinates(&self) -> Option<usize> {
        Some(self.model.nq())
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
    /// `q` dependence: its bilinear rows are `-2 a(q') . b(q')`). The `2 nq` columns
    /// are solved with the factorization of `A` that gave `x`.
    fn rhs_jacobian(&mut self, t: f64, y: &[f64], jac: &mut Mat<f64>) -> Result<(), ProblemError> {
        let (n, m) = (self.model.nq(), self.model.nc());
        let (q, qd) = y.split_at(n);
        // x = [q''; lambda] and the factorization of A at (q, q').
        self.accelerations(t, q, qd)?;
        let (acc, lam) = self.buf.split_at(n);
        // b' - A' x as an (n + m) x 2n matrix: columns dq, then dq'.
        let mut rhs = std::mem::replace(&mut self.jac_rhs, Mat::zeros(0, 0));
        rhs.resize_with(n + m, 2 * n, |_, _| 0.0);
        rhs.fill(0.0);
        self.model.add_forces_jacobian(q, qd, t, &mut rhs, 0, 0, n);
        self.model.add_phi_qq_lambda(lam, -1.0, &mut rhs, 0, 0);
        self.model.add_phi_q_v_q(acc, -1.0, &mut rhs, n, 0);
        self.model.add_phi_q_v_q(qd, -2.0, &mut rhs, n, n);
        if self.baumgarte() {
            self.model
                .add_phi_q_v_q(qd, -2.0 * self.alpha, &mut rhs, n, 0);
            let (a, b) = (self.alpha, self.beta);
            self.model.for_phi_q(q, |r, j, v| {
                rhs[(n + r, j)] -= b * b * v;
                rhs[(n + r, n + j)] -= 2.0 * a * v;
            });
        }
        self.solve(rhs.as_mut());
        let finite = (0..2 * n).all(|j| (0..n).all(|i| rhs[(i, j)].is_finite()));
        if finite {
            jac.fill(0.0);
            for i in 0..n {
                jac[(i, n + i)] = 1.0;
            }
            for j in 0..2 * n {
                for i in 0..n {
                    jac[(n + i, j)] = rhs[(i, j)];
                }
            }
        }
        self.jac_rhs = rhs;
        if !finite {
            // Fallback: A singular up to round-off may still give a finite x for the
            // right-hand side b but not for every column of db - dA x; finite
            // differences of the right-hand side then do what they did before.
            return fd_jacobian(self, t, y, jac);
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
    /// The accelerations of the index-1 solve at `y` (Baumgarte terms included),
    /// or the integrator's `y'`.
    fn natural_accelerations(
        &mut self,
        t: f64,
        y: &[f64],
        yp: Option<&[f64]>,
        qdd: &mut [f64],
    ) -> bool {
        if super::accelerations_of_rate(yp, qdd) {
            return true;
        }
        let n = self.model.nq();
        let mut f = vec![0.0; y.len()];
        if self.rhs(t, y, &mut f).is_err() {
            return false;
        }
        qdd.copy_from_slice(&f[n..2 * n]);
        true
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
    fn project(&mut self, t: f64, y: &mut [f64]) -> Option<f64> {
        if !self.projection {
            return None;
        }
        project(
            &self.model,
            t,
            y,
            self.projection_threshold,
            (&mut self.phi_q, &mut self.phi, &mut self.phit),
        )
    }
}

/// Violation below which the state is left alone whatever the tolerance (and with a
/// fixed-step backend): projecting away round-off would only disturb the integrator.
const PROJECTION_FLOOR: f64 = 1e-10;

/// With an adaptive backend, a violation within this many times what the tolerance
/// accepts (`atol + rtol x` the size of the positions, or of the velocities, through
/// the row's gradient) is left alone: the integrator's own error is of that order,
/// and projecting it away costs a restart of the step history for nothing the
/// tolerance promises.
const PROJECTION_TOLERANCE_FACTOR: f64 = 10.0;

/// The violations above which [`project`] acts, row by row: of `Phi` against the
/// structure's size (at least 1, the unit vectors), of `Phi_q q' + Phi_t` against the
/// speeds of the state at hand, each times the absolute row sum of the row's
/// gradient, since coordinates each within the tolerance move a row by up to that
/// sum times their error (a bilinear row's gradient sums to several times the lengths
/// it joins; without it, IDA's Newton error alone tripped the rate threshold after
/// every step on Andrews' squeezer at rtol 1e-10, and each projection restarted IDA
/// at order 1). A rate threshold from the positions' size would be too tight on a
/// fast mechanism (Andrews' squeezer, 7 m/s: a projection at nearly every output, each
/// a restart of IDA's order and step) and too loose on a slow one.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Thresholds {
    /// `(rtol, atol)` of an adaptive backend; `None` for a fixed step.
    tolerances: Option<(f64, f64)>,
    /// `max(1, max |q_ref|)`.
    size: f64,
    /// The violation below which the state is always left alone.
    floor: f64,
}

impl Thresholds {
    /// The round-off floor alone (a fixed-step backend).
    pub(crate) fn floor() -> Self {
        Self {
            tolerances: None,
            size: 1.0,
            floor: PROJECTION_FLOOR,
        }
    }

    /// No threshold: project whatever the violation (a start that must be exact).
    pub(crate) fn always() -> Self {
        Self {
            floor: 0.0,
            ..Self::floor()
        }
    }

    fn new(model: &Model, tolerances: Option<(f64, f64)>) -> Self {
        let size = model.q_ref.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        Self {
            tolerances,
            size,
            floor: PROJECTION_FLOOR,
        }
    }

    /// The violation of a constraint row whose gradient has the absolute row sum
    /// `gradient` that coordinates of magnitude `size` produce when each is off by
    /// what the tolerance accepts, times the factor.
    fn accepted(&self, gradient: f64, size: f64) -> f64 {
        self.tolerances.map_or(self.floor, |(rtol, atol)| {
            (PROJECTION_TOLERANCE_FACTOR * gradient * (atol + rtol * size)).max(self.floor)
        })
    }

    /// For a row of `Phi`, its gradient's absolute row sum `gradient`.
    fn position(&self, gradient: f64) -> f64 {
        self.accepted(gradient, self.size)
    }

    /// For a row of `Phi_q q' + Phi_t`, at speeds up to `speed`.
    fn rate(&self, gradient: f64, speed: f64) -> f64 {
        self.accepted(gradient, speed)
    }
}

/// Minimum-norm projection of `y = [q, q', ...]` onto `Phi = 0` (Gauss-Newton, up to
/// five iterations) and `Phi_q q' + Phi_t = 0`, when either violation exceeds its
/// threshold; returns the largest violation before, `None` if it did not act.
pub(crate) fn project(
    model: &Model,
    t: f64,
    y: &mut [f64],
    threshold: Thresholds,
    (phi_q, phi, phit): (&mut Mat<f64>, &mut [f64], &mut [f64]),
) -> Option<f64> {
    let n = model.nq();
    let before = {
        model.phi(&y[..n], t, phi);
        model.phi_q(&y[..n], phi_q);
        model.phi_t(t, phit);
        let mut rate = vec![0.0; phit.len()];
        matvec(phi_q, &y[n..2 * n], &mut rate);
        for (r, pt) in rate.iter_mut().zip(phit.iter()) {
            *r += pt;
        }
        let speed = y[n..2 * n].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let exceeds = (0..phi.len()).any(|i| {
            let gradient = (0..n).map(|j| phi_q[(i, j)].abs()).sum::<f64>();
            phi[i].abs() >= threshold.position(gradient)
                || rate[i].abs() >= threshold.rate(gradient, speed)
        });
        if !exceeds {
            return None;
        }
        let largest = |v: &[f64]| v.iter().fold(0.0f64, |m, p| m.max(p.abs()));
        largest(phi).max(largest(&rate))
    };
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
            None => return None,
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
    Some(before)
}

#[cfg(test)]
mod tests {
    //! The sparse augmented solve against the dense LU of the same matrix (faer's
    //! `partial_piv_lu` of the dense `[M Phi_q^T; Phi_q 0]`, kept as
    //! [`Solver::Dense`]), at consistent states: `q` the reference configuration
    //! deflected by a few percent and `q'` random, both projected onto `Phi = 0`,
    //! `Phi_q q' + Phi_t = 0` ([`project`]), for chains the model layer builds (a
    //! clamped cantilever, a welded-root wing with offset centres of mass on a heaving
    //! root, a double pendulum; the other joint kinds are cross-checked through the
    //! bundled cases in tests/system.rs), and at one state off the constraints by a
    //! few percent, with and without Baumgarte gains.
    //!
    //! Tolerance: both are LU factorizations with row pivoting (in different column
    //! orders), so each computed `x` solves `(A + E) x = b` with
    //! `|E| <= 3 N eps |L| |U|` (Higham, Accuracy and Stability of Numerical
    //! Algorithms, 2nd ed., Thm. 9.3), `N = nq + nc`, and its relative error in a block
    //! is at most `3 N eps cond_B(A, x)` times the pivot growth `|L| |U| / |A|`, with
    //! the componentwise (Skeel) condition
    //! `cond_B(A, x) = max_B (|A^-1| |A| |x|) / max_B |x|` over the block `B` (`q''` or
    //! `lambda`). It is computed here: 1-30 (the 2-norm condition number of the wing's
    //! matrix is 9e9, but that is mostly the scaling of masses against constraint
    //! rows, to which row pivoting is blind). The test asserts the difference of the
    //! two solutions below `1e-10` relative and that twice the bound is at least 10 x
    //! smaller (room for pivot growth), so that the tolerance stays meaningful if the
    //! cases change. Measured: 9.4e-13 or less.
    use super::*;
    use crate::model::wing::{build_chain, uniform_cantilever, RootKind};
    use crate::model::Motion;

    /// The chains of the test, built by the model layer: a clamped cantilever, a
    /// welded-root wing on a heaving fuselage with offset centres of mass, a double
    /// pendulum (no springs).
    fn models() -> Vec<(&'static str, Model)> {
        let cantilever = uniform_cantilever(6, 4.0, 2.0e5, 1.0e5, 20.0, 1.0);
        let mut wing = uniform_cantilever(6, 16.0, 5.0e8, 2.0e8, 300.0, 80.0);
        wing.root = RootKind::WeldedBody;
        wing.masses.iter_mut().for_each(|m| m.cg_offset = 0.4);
        wing.motion = Motion::Heave {
            amplitude: 0.1,
            omega: 6.0,
            phase: 0.3,
        };
        let mut pendulum = uniform_cantilever(2, 2.0, 0.0, 0.0, 3.0, 0.01);
        pendulum.gravity = nalgebra::Vector3::new(0.0, 0.0, -9.81);
        [
            ("cantilever", cantilever),
            ("wing", wing),
            ("double pendulum", pendulum),
        ]
        .into_iter()
        .map(|(n, spec)| (n, build_chain(&spec).expect("chain").0))
        .collect()
    }

    /// A deterministic pseudo-random sequence in (-1, 1).
    fn noise(seed: u64, n: usize) -> Vec<f64> {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
            })
            .collect()
    }

    /// Largest absolute entry.
    fn norm(x: &[f64]) -> f64 {
        x.iter().fold(0.0f64, |a, b| a.max(b.abs()))
    }

    #[test]
    fn sparse_matches_dense() {
        let mut worst = 0.0f64;
        for (name, model) in models() {
            let (n, m) = (model.nq(), model.nc());
            let dim = n + m;
            // The third state stays off the constraints, so that the Baumgarte terms
            // are not negligible.
            for (seed, t, on) in [(1, 0.0, true), (2, 0.37, true), (3, 0.81, false)] {
                let mut y: Vec<f64> = model
                    .q_ref
                    .iter()
                    .zip(noise(seed, n))
                    .map(|(x, d)| x + 0.03 * d)
                    .chain(noise(seed + 100, n))
                    .collect();
                let (mut pq, mut p, mut pt) = (Mat::zeros(m, n), vec![0.0; m], vec![0.0; m]);
                if on {
                    project(
                        &model,
                        t,
                        &mut y,
                        Thresholds::floor(),
                        (&mut pq, &mut p, &mut pt),
                    );
                }
                let (q, qd) = y.split_at(n);
                // |A^-1| |A| for the componentwise condition.
                let mut aug = Mat::zeros(dim, dim);
                fill_dense(&model, q, &mut aug);
                let mut inv = Mat::<f64>::identity(dim, dim);
                aug.partial_piv_lu().solve_in_place(inv.as_mut());
                let abs_inv = Mat::from_fn(dim, dim, |i, j| inv[(i, j)].abs());
                let abs_a = Mat::from_fn(dim, dim, |i, j| aug[(i, j)].abs());
                let skeel = &abs_inv * &abs_a;
                for (alpha, beta, lu) in [
                    (0.0, 0.0, false),
                    (5.0, 10.0, false),
                    (0.0, 0.0, true),
                    (5.0, 10.0, true),
                ] {
                    let mut sparse = Index1::new(model.clone(), alpha, beta, false);
                    assert!(matches!(sparse.solver, Solver::Reduced(_)), "{name}");
                    if lu {
                        let s = Sparse::new(&model, 2 * n).expect("sparse LU");
                        sparse.solver = Solver::Sparse(Box::new(s));
                    }
                    let mut dense = Index1::new(model.clone(), alpha, beta, false);
                    dense.solver = Solver::Dense(Mat::zeros(dim, dim));
                    sparse.accelerations(t, q, qd).expect("sparse");
                    dense.accelerations(t, q, qd).expect("dense");
                    let x_abs: Vec<f64> = dense.buf.iter().map(|v| v.abs()).collect();
                    let mut w = vec![0.0; dim];
                    matvec(&skeel, &x_abs, &mut w);
                    for (what, range) in [("q''", 0..n), ("lambda", n..dim)] {
                        let (a, b) = (&sparse.buf[range.clone()], &dense.buf[range.clone()]);
                        let scale = norm(b).max(f64::MIN_POSITIVE);
                        let diff: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
                        let rel = norm(&diff) / scale;
                        let cond = norm(&w[range]) / scale;
                        let bound = 2.0 * 3.0 * dim as f64 * f64::EPSILON * cond;
                        eprintln!(
                            "{name} t = {t} alpha = {alpha} lu {lu} {what}: difference \
                             {rel:.2e}, cond(A, x) {cond:.2e}, twice the bound {bound:.2e}"
                        );
                        assert!(bound < 1e-11, "{name} {what}: bound {bound:.2e}");
                        assert!(rel < 1e-10, "{name} {what}: {rel:.2e}");
                        worst = worst.max(rel);
                    }
                }
            }
        }
        eprintln!("largest relative difference {worst:.2e}");
    }

    /// The analytic Jacobian solves `2 nq` right-hand sides at once: the reduced
    /// `L D L^T` gives the LU's to the same 1e-10 (relative to the largest entry of
    /// each), on every chain of [`models`] off the constraints.
    #[test]
    fn reduced_jacobian_matches_the_lu() {
        for (name, model) in models() {
            let n = model.nq();
            let y: Vec<f64> = model
                .q_ref
                .iter()
                .zip(noise(7, n))
                .map(|(x, d)| x + 0.03 * d)
                .chain(noise(8, n))
                .collect();
            let mut reduced = Index1::new(model.clone(), 0.0, 0.0, false);
            let mut lu = Index1::new(model.clone(), 0.0, 0.0, false);
            lu.solver = Solver::Sparse(Box::new(Sparse::new(&model, 2 * n).expect("LU")));
            let (mut a, mut b) = (Mat::zeros(2 * n, 2 * n), Mat::zeros(2 * n, 2 * n));
            reduced.rhs_jacobian(0.2, &y, &mut a).expect("reduced");
            lu.rhs_jacobian(0.2, &y, &mut b).expect("lu");
            let scale = (0..2 * n)
                .flat_map(|j| (0..2 * n).map(move |i| (i, j)))
                .fold(0.0f64, |s, (i, j)| s.max(b[(i, j)].abs()));
            let diff = (0..2 * n)
                .flat_map(|j| (0..2 * n).map(move |i| (i, j)))
                .fold(0.0f64, |s, (i, j)| s.max((a[(i, j)] - b[(i, j)]).abs()));
            eprintln!("{name}: Jacobian difference {:.2e}", diff / scale);
            assert!(diff <= 1e-10 * scale, "{name}: {diff:e} of {scale:e}");
        }
    }
}
