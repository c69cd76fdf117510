use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use wingdyn_solver::{Form, Problem, ProblemError};

use super::bodywise::Bodywise;
use super::kinematics::{Kinematics, Tree};
use super::Structural;
use crate::model::{Model, ModelError};

/// The velocity transformation to joint coordinates: state `y = [theta, theta']`,
/// `R^T M R theta'' = R^T (Q - M (R' theta' + s'))` (the seed paper's
/// equations 5-9). Positions follow from recursive kinematics, so there is no
/// constraint drift.
///
/// The right-hand side assembles `R^T M R` and the generalized forces body by body
/// from the body poses, without forming `R` (`src/formulation/bodywise.rs`), and
/// solves with a Cholesky factorization in preallocated memory: no allocation per
/// evaluation. [`JointCoordinates::reduced`] and
/// [`JointCoordinates::rhs_reference`] keep the dense `R^T M R` path as the
/// reference it is tested against.
#[derive(Clone)]
pub struct JointCoordinates {
    model: Model,
    tree: Tree,
    /// Kinematics with `R` (the reference path and [`JointCoordinates::kinematics`]).
    kin: Kinematics,
    /// Kinematics without `R` (the fast path).
    poses: Kinematics,
    bodywise: Option<Bodywise>,
    q_force: Vec<f64>,
    tmp: Vec<f64>,
    mr: Mat<f64>,
}

/// Clear the upper halves of the vector registers (`vzeroupper`) where AVX exists.
/// glibc's AVX-512 `memset` / `memcpy` (used by the run loop between evaluations)
/// leave them dirty, and then every switch between this SSE code and the VEX code of
/// libm's `sincos` in the recursion stalls: measured 1.6 x the whole joint-coordinate
/// benchmark (340 ms against 216 ms with those glibc variants disabled). The dense
/// reference path escaped it because faer's kernels clear the state on return.
fn clear_upper_vector_state() {
    #[cfg(target_arch = "x86_64")]
    {
        // `vzeroupper` only zeroes bits 128 and up of the vector registers, which
        // no live value of the (SSE) caller uses.
        #[target_feature(enable = "avx")]
        fn zeroupper() {
            std::arch::x86_64::_mm256_zeroupper();
        }
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: AVX is available (checked above).
            unsafe { zeroupper() }
        }
    }
}

fn singular(t: f64) -> ProblemError {
    ProblemError::new(ModelError::Singular {
        what: "reduced mass matrix R^T M R",
        t,
        hint: "a joint axis carries no inertia (massless bodies?)",
    })
}

impl JointCoordinates {
    /// The formulation for an open-tree model.
    pub fn new(model: Model) -> Result<Self, ModelError> {
        let tree = Tree::new(&model)?;
        let kin = Kinematics::new(&model);
        let poses = Kinematics::poses_only(&model);
        let bodywise = Bodywise::new(&model, &tree);
        let n = model.nq();
        let model_ndof = model.ndof();
        Ok(Self {
            model,
            tree,
            kin,
            poses,
            bodywise,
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

    /// Reduced mass matrix `R^T M R` and generalized forces `R^T (Q - M bias)` at a
    /// state, from the dense `R` and `M`: the reference for the body-by-body path of
    /// the right-hand side.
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

    /// The same as [`JointCoordinates::reduced`] assembled body by body, as the
    /// right-hand side does (`R^T M R` symmetric, full); `None` for a model without
    /// that path (a slot shared by bodies that are not on one path from the root).
    pub fn reduced_bodywise(
        &mut self,
        theta: &[f64],
        theta_d: &[f64],
        t: f64,
    ) -> Option<(Mat<f64>, Vec<f64>)> {
        let bw = self.assemble(theta, theta_d, t)?;
        let d = bw.g.len();
        let m = Mat::from_fn(d, d, |i, j| bw.mbar[(i.max(j), i.min(j))]);
        Some((m, bw.g.clone()))
    }

    /// Pose recursion, forces and the body-by-body `R^T M R`, `R^T (Q - M bias)` at a
    /// state; `None` for a model without that path.
    fn assemble(&mut self, theta: &[f64], theta_d: &[f64], t: f64) -> Option<&mut Bodywise> {
        let bw = self.bodywise.as_mut()?;
        self.tree
            .evaluate(&self.model, theta, theta_d, t, &mut self.poses);
        self.model.forces_except(
            &self.poses.q,
            &self.poses.qd,
            t,
            &bw.skip,
            &mut self.q_force,
        );
        bw.assemble(theta, theta_d, &self.poses, &self.q_force);
        Some(bw)
    }

    /// Whether the right-hand side uses the body-by-body assembly (otherwise the
    /// dense reference).
    pub fn is_bodywise(&self) -> bool {
        self.bodywise.is_some()
    }

    /// How many joint spring-dampers the right-hand side applies directly in joint
    /// coordinates (the others, and every other force, go through `Model::forces`).
    pub fn joint_space_springs(&self) -> usize {
        self.bodywise
            .as_ref()
            .map_or(0, |b| b.joint_space_springs())
    }

    /// The right-hand side from the dense reference [`JointCoordinates::reduced`]
    /// (allocates; for tests and comparisons).
    pub fn rhs_reference(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        let d = self.model.ndof();
        let (theta, theta_d) = y.split_at(d);
        let (mbar, g) = self.reduced(theta, theta_d, t);
        let llt = mbar.llt(Side::Lower).map_err(|_| singular(t))?;
        let mut rhs = Mat::from_fn(d, 1, |i, _| g[i]);
        llt.solve_in_place(rhs.as_mut());
        f[..d].copy_from_slice(theta_d);
        for i in 0..d {
            f[d + i] = rhs[(i, 0)];
        }
        Ok(())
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
        super::FormulationKind::JointCoordinates.form()
    }
    /// `y = [theta, theta']`.
    fn second_order_coordinates(&self) -> Option<usize> {
        Some(self.model.ndof())
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        if !self.is_bodywise() {
            return self.rhs_reference(t, y, f);
        }
        clear_upper_vector_state();
        let d = self.model.ndof();
        let (theta, theta_d) = y.split_at(d);
        f[..d].copy_from_slice(theta_d);
        let solved = self
            .assemble(theta, theta_d, t)
            .is_some_and(|bw| bw.solve(&mut f[d..]));
        if solved {
            Ok(())
        } else {
            Err(singular(t))
        }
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
            .evaluate(&self.model, &y[..d], &y[d..], t, &mut self.poses);
        q.copy_from_slice(&self.poses.q);
        qd.copy_from_slice(&self.poses.qd);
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
    fn reduce_force(&mut self, t: f64, y: &[f64], q_force: &[f64]) -> Option<Vec<f64>> {
        let d = self.model.ndof();
        let k = self.kinematics(&y[..d], &y[d..], t);
        Some(
            (0..d)
                .map(|j| {
                    let col = k.r.col(j);
                    q_force.iter().enumerate().map(|(i, f)| col[i] * f).sum()
                })
                .collect(),
        )
    }
    fn reduced_mass(&mut self, t: f64, y: &[f64]) -> Option<Mat<f64>> {
        let d = self.model.ndof();
        Some(self.reduced(&y[..d], &y[d..], t).0)
    }
}
