use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use wingdyn_solver::{Form, Problem, ProblemError};

use super::kinematics::{Kinematics, Tree};
use super::Structural;
use crate::model::{Model, ModelError};

/// The velocity transformation to joint coordinates: state `y = [theta, theta']`,
/// `R^T M R theta'' = R^T (Q - M (R' theta' + s'))` (design.md; the seed's
/// equations 5-9). Positions follow from recursive kinematics, so there is no
/// constraint drift.
pub struct JointCoordinates {
    model: Model,
    tree: Tree,
    kin: Kinematics,
    q_force: Vec<f64>,
    tmp: Vec<f64>,
    mr: Mat<f64>,
}

impl JointCoordinates {
    /// The formulation for an open-tree model.
    pub fn new(model: Model) -> Result<Self, ModelError> {
        let tree = Tree::new(&model)?;
        let kin = Kinematics::new(&model);
        let n = model.nq();
        let model_ndof = model.ndof();
        Ok(Self {
            model,
            tree,
            kin,
            q_force: vec![0.0; n],
            tmp: vec![0.0; n],
            mr: Mat::zeros(n, model_ndof),
        })
    }

    /// Kinematics at `(theta, theta', t)`.
    pub fn kinematics(&mut self, theta: &[f64], theta_d: &[f64], t: f64) -> &Kinematics {
        self.tree
            .evaluate(&self.model, theta, theta_d, t, &mut self.kin);
        &self.kin
    }

    /// Reduced mass matrix `R^T M R` and generalized forces `R^T (Q - M bias)` at a state.
    pub fn reduced(&mut self, theta: &[f64], theta_d: &[f64], t: f64) -> (Mat<f64>, Vec<f64>) {
        self.tree
            .evaluate(&self.model, theta, theta_d, t, &mut self.kin);
        let k = &self.kin;
        self.model.forces(&k.q, &k.qd, t, &mut self.q_force);
        self.model.mass_mul(&k.bias, &mut self.tmp);
        for (f, m) in self.q_force.iter_mut().zip(&self.tmp) {
            *f -= m;
        }
        self.model.mass_mul_mat(&k.r, &mut self.mr);
        let mbar = k.r.transpose() * &self.mr;
        let d = self.model.ndof();
        let mut g = vec![0.0; d];
        for (j, gj) in g.iter_mut().enumerate() {
            let col = k.r.col(j);
            *gj = (0..self.q_force.len())
                .map(|i| col[i] * self.q_force[i])
                .sum();
        }
        (mbar, g)
    }

    /// The tree structure.
    pub fn tree(&self) -> &Tree {
        &self.tree
    }
}

impl Problem for JointCoordinates {
    fn dim(&self) -> usize {
        2 * self.model.ndof()
    }
    fn form(&self) -> Form {
        Form::Explicit
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        let d = self.model.ndof();
        let (theta, theta_d) = y.split_at(d);
        let (mbar, g) = self.reduced(theta, theta_d, t);
        let llt = mbar.llt(Side::Lower).map_err(|_| {
            ProblemError::new(ModelError::Singular {
                what: "reduced mass matrix R^T M R",
                t,
                hint: "a joint axis carries no inertia (massless bodies?)",
            })
        })?;
        let mut rhs = Mat::from_fn(d, 1, |i, _| g[i]);
        llt.solve_in_place(rhs.as_mut());
        f[..d].copy_from_slice(theta_d);
        for i in 0..d {
            f[d + i] = rhs[(i, 0)];
        }
        Ok(())
    }
}

impl Structural for JointCoordinates {
    fn model(&self) -> &Model {
        &self.model
    }
    fn model_mut(&mut self) -> &mut Model {
        &mut self.model
    }
    fn natural(&mut self, t: f64, y: &[f64], q: &mut [f64], qd: &mut [f64]) {
        let d = self.model.ndof();
        self.tree
            .evaluate(&self.model, &y[..d], &y[d..], t, &mut self.kin);
        q.copy_from_slice(&self.kin.q);
        qd.copy_from_slice(&self.kin.qd);
    }
    fn state_from(
        &mut self,
        _t: f64,
        theta: &[f64],
        theta_d: &[f64],
        _q: &[f64],
        _qd: &[f64],
    ) -> Vec<f64> {
        theta.iter().chain(theta_d).copied().collect()
    }
}
