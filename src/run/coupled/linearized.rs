//! Linearized coupling (joint coordinates): strong coupling's fixed point in one
//! Newton step. The loads' finite-difference Jacobian about the step's start, the
//! structure's linear response over the step, the predicted end state the loads are
//! linearized about, further Newton steps where one is not enough, and the secant
//! update that keeps the Jacobian between refreshes.

use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::Mat;
use wingdyn_aero::summation::Summation;
use wingdyn_solver::Stepper;

use super::{aero_err, norm, CoupledStep};
use crate::formulation::{matvec, Structural};
use crate::run::RunError;

/// The finite-difference Jacobian of the end-of-step loads with respect to the
/// structural state, in natural coordinates (for the interface residual and the
/// hold) and in the formulation's own (`R^T J`), with the structure's response.
pub(super) struct LoadJacobian {
    natural: Mat<f64>,
    reduced: Mat<f64>,
    response: StructureResponse,
    /// The factorized interface matrix `I - J_r P / 2`, which every Newton step of
    /// a linearized step solves with: formed again only when `J_r` changes.
    interface: PartialPivLu<f64>,
    age: usize,
    /// The last step's unexplained share of the change of the loads.
    pub(super) drift: f64,
}

/// The structure's linear response over one aero step `dt` about a state: for
/// `y' = f + A (y - y_n) + B (g - g_ref)` (`A` the right-hand side's Jacobian,
/// `B = [0; M^-1]` for the reduced load `g`), `y_n+1 - y_n = E f + P (g - g_ref)`
/// with `E = dt phi_1(A dt)` (the upper right block of `exp([[A, I], [0, 0]] dt)`) and
/// `P = E B`. Exact for a linear structure.
struct StructureResponse {
    state: Mat<f64>,
    load: Mat<f64>,
}

impl StructureResponse {
    fn new<P: Structural>(problem: &mut P, t: f64, y: &[f64], dt: f64) -> Result<Self, RunError> {
        let fail = |source| RunError::Solver(wingdyn_solver::SolverError::Problem { t, source });
        let m = y.len();
        let mut f0 = vec![0.0; m];
        problem.rhs(t, y, &mut f0).map_err(fail)?;
        // [[A dt, I dt], [0, 0]], A by forward differences of the right-hand side.
        let mut aug = nalgebra::DMatrix::<f64>::zeros(2 * m, 2 * m);
        let (mut yp, mut f) = (y.to_vec(), vec![0.0; m]);
        for j in 0..m {
            let h = 1e-7 * (1.0 + y[j].abs());
            yp[j] = y[j] + h;
            problem.rhs(t, &yp, &mut f).map_err(fail)?;
            yp[j] = y[j];
            for i in 0..m {
                aug[(i, j)] = dt * (f[i] - f0[i]) / h;
            }
            aug[(j, m + j)] = dt;
        }
        let exp = aug.exp();
        let state = Mat::from_fn(m, m, |i, j| exp[(i, m + j)]);
        let mass = problem.reduced_mass(t, y).ok_or(LINEARIZED_FORMULATION)?;
        let d = mass.nrows();
        // B = [0; M^-1]: the velocity rows of y.
        let mut inv = Mat::<f64>::identity(d, d);
        mass.partial_piv_lu().solve_in_place(inv.as_mut());
        let b = Mat::from_fn(m, d, |i, j| {
            if i >= m - d {
                inv[(i - (m - d), j)]
            } else {
                0.0
            }
        });
        let load = &state * &b;
        let finite = (0..d).all(|j| (0..m).all(|i| load[(i, j)].is_finite()));
        if !finite {
            return Err(fail(wingdyn_solver::ProblemError::msg(
                "the structure's linear response over the aero step is not finite (singular mass matrix?)",
            )));
        }
        Ok(Self { state, load })
    }
}

impl<P: Structural, S: Stepper<P>> CoupledStep<'_, P, S> {
    /// Linearized coupling: strong coupling's fixed point taken in one Newton step,
    /// with one load solve. Strong coupling holds `G = (F_n + F_n+1) / 2` over the
    /// step, where `F_n+1` are the loads at the state the step reaches; here
    /// `F_n+1 ~ F_p + J (y_n+1 - y_p)` (`F_p` the loads at `t_n+1` with the structure
    /// at a predicted state `y_p`, `J` their Jacobian) and `y_n+1 - y_n ~ u + P g`,
    /// the structure's linear response over the step (`StructureResponse`) to the
    /// reduced load `g = R^T G`. That gives a linear system for `g` of the joint
    /// coordinates' size ([`CoupledStep::newton_hold`]); the structure then
    /// integrates the step once with `G` held. The loads are linearized about `y_p`
    /// ([`CoupledStep::predicted_state`]), not about `y_n`: the linearization error
    /// is quadratic in the distance to the state reached, and the prediction is much
    /// closer to it than the step's start.
    pub(super) fn linearized(
        &mut self,
        t: f64,
        y_start: &[f64],
        t_next: f64,
        breaks: &[f64],
    ) -> Result<(), RunError> {
        let mut jac = match self.jacobian.take() {
            Some(j) if !self.jacobian_due(&j) => j,
            _ => {
                self.jacobians += 1;
                self.load_jacobian(t, t_next, y_start)?
            }
        };
        jac.age += 1;
        let free = self.free_response(&jac, t, y_start)?;
        let y_pred = self.predicted_state(&jac, t, y_start, &free)?;
        let f_pred = self.loads_at(t_next, &y_pred)?;
        // F* = F_p - J (y_p - y_n): the loads at y_n that the linearization about y_p
        // implies, so that the Newton step below is written from y_n as before.
        let dy_pred: Vec<f64> = y_pred.iter().zip(y_start).map(|(a, b)| a - b).collect();
        let mut f_star = vec![0.0; f_pred.len()];
        matvec(&jac.natural, &dy_pred, &mut f_star);
        for (s, f) in f_star.iter_mut().zip(&f_pred) {
            *s = f - *s;
        }
        (self.frozen_loads, self.frozen_state) = (f_pred, y_pred);
        let stepped = self.newton_steps(&jac, (t, y_start), t_next, breaks, (f_star, &free));
        self.jacobian = Some(jac);
        stepped
    }

    /// The structure's response over the step with no load, `u = E f - P g_ref`
    /// (`f` the right-hand side at the start, with the hold `g_ref` of the last step).
    fn free_response(
        &mut self,
        jac: &LoadJacobian,
        t: f64,
        y_start: &[f64],
    ) -> Result<Vec<f64>, RunError> {
        let problem = self.stepper.problem_mut();
        let mut slope = vec![0.0; y_start.len()];
        problem
            .rhs(t, y_start, &mut slope)
            .map_err(|source| wingdyn_solver::SolverError::Problem { t, source })?;
        let g_ref = reduced_force(problem, t, y_start, &self.held)?;
        let response = &jac.response;
        let mut u = vec![0.0; slope.len()];
        matvec(&response.state, &slope, &mut u);
        let mut pg = vec![0.0; slope.len()];
        matvec(&response.load, &g_ref, &mut pg);
        for (a, b) in u.iter_mut().zip(&pg) {
            *a -= b;
        }
        Ok(u)
    }

    /// The state the structure reaches at the step's end, predicted without a load
    /// solve: the Newton step of [`CoupledStep::newton_hold`] with the loads `F_n` of
    /// the step's start in place of `F*`, and the structure's linear response to its
    /// hold, `y_n + u + P R^T G`. Through `J` it carries the air's stiffness and added
    /// mass, so it holds for structures lighter than the air as well.
    fn predicted_state(
        &mut self,
        jac: &LoadJacobian,
        t: f64,
        y_start: &[f64],
        free: &[f64],
    ) -> Result<Vec<f64>, RunError> {
        let f_now = self.f_now.clone();
        let hold = self.newton_hold(jac, free, t, y_start, &f_now)?;
        let g = reduced_force(self.stepper.problem_mut(), t, y_start, &hold)?;
        let mut pg = vec![0.0; free.len()];
        matvec(&jac.response.load, &g, &mut pg);
        Ok(y_start
            .iter()
            .zip(free)
            .zip(&pg)
            .map(|((y, u), p)| y + u + p)
            .collect())
    }

    /// The Newton steps of [`CoupledStep::linearized`] with the Jacobians `jac`, from
    /// the loads `f_star` at `t_next` with the structure at `y_start` and the
    /// structure's free response `free` over the step.
    fn newton_steps(
        &mut self,
        jac: &LoadJacobian,
        (t, y_start): (f64, &[f64]),
        t_next: f64,
        breaks: &[f64],
        (f_star, free): (Vec<f64>, &[f64]),
    ) -> Result<(), RunError> {
        let mut hold = self.newton_hold(jac, free, t, y_start, &f_star)?;
        self.hold_and_advance(&hold, (t, y_start), t_next, breaks, true)?;
        // The loads the step assumes at its end are F_k + J (y_n+1 - y_k), from the
        // state y_k and the loads F_k the last Newton step linearized about.
        let (mut f_base, mut y_base) = (f_star, y_start.to_vec());
        let mut steps = 1;
        // What one Newton step left at the last step says whether this one needs more;
        // so does a Jacobian just computed (its 2 d + 1 load solves make a trial solve
        // cheap, and its first step has no residual to judge by).
        // Loads computed but not applied leave nothing to iterate.
        let nonlinear = self.cfg.apply_loads
            && (jac.age == 1 || self.one_step_residual > self.cfg.newton_residual);
        while nonlinear && steps < self.cfg.newton_steps {
            let f_k = self.loads_here(t_next)?;
            let predicted = self.assumed_loads(jac, &f_base, &y_base);
            let r: Vec<f64> = f_k.iter().zip(&predicted).map(|(a, b)| a - b).collect();
            let rel = norm(&r) / norm(&f_k).max(f64::MIN_POSITIVE);
            if steps == 1 {
                self.one_step_residual = rel;
            }
            if rel <= self.cfg.tolerance {
                break;
            }
            hold = self.newton_correction(jac, t, y_start, &f_k, &hold)?;
            (f_base, y_base) = (f_k, self.stepper.y().to_vec());
            self.hold_and_advance(&hold, (t, y_start), t_next, breaks, false)?;
            steps += 1;
        }
        self.assumed = self.assumed_loads(jac, &f_base, &y_base);
        self.iterations = steps;
        Ok(())
    }

    /// `f_base + J (y - y_base)` at the stepper's state `y`.
    fn assumed_loads(&self, jac: &LoadJacobian, f_base: &[f64], y_base: &[f64]) -> Vec<f64> {
        let dy = self.state_change(y_base);
        let mut assumed = vec![0.0; f_base.len()];
        matvec(&jac.natural, &dy, &mut assumed);
        for (a, f) in assumed.iter_mut().zip(f_base) {
            *a += f;
        }
        assumed
    }

    /// The loads of the lattice where it is (at the stepper's state), by a trial
    /// solve at `t`.
    fn loads_here(&mut self, t: f64) -> Result<Vec<f64>, RunError> {
        let trial = self
            .aero
            .trial_step(t, &self.lattice.nodes, &self.lattice.vel)
            .map_err(|e| aero_err(t, e))?;
        self.lattice.generalized(t, &trial)
    }

    /// A further Newton step on strong coupling's fixed point, about the state the
    /// last hold `hold` reached and the loads `f_k` there: with the target
    /// `T = (F_n + F_k) / 2`, `(I - J_r P / 2) dg = R^T (T - hold)`, and the new hold
    /// is `T + J P dg / 2`.
    fn newton_correction(
        &mut self,
        jac: &LoadJacobian,
        t: f64,
        y_start: &[f64],
        f_k: &[f64],
        hold: &[f64],
    ) -> Result<Vec<f64>, RunError> {
        let target = self.trapezoidal_hold(f_k);
        let gap: Vec<f64> = target.iter().zip(hold).map(|(a, b)| a - b).collect();
        let rhs = reduced_force(self.stepper.problem_mut(), t, y_start, &gap)?;
        let dg = interface_solve(jac, &rhs);
        let mut dy = vec![0.0; jac.response.load.nrows()];
        matvec(&jac.response.load, &dg, &mut dy);
        let mut j_dy = vec![0.0; target.len()];
        matvec(&jac.natural, &dy, &mut j_dy);
        finite_hold(
            target.iter().zip(&j_dy).map(|(a, v)| a + 0.5 * v).collect(),
            t,
            self.cfg.tolerance,
        )
    }

    /// Whether linearized coupling computes its Jacobians again before this step:
    /// every `coupling.jacobian_every` steps, when the last step's change of the
    /// loads was less than half explained by `J`, when the last interface residual
    /// exceeded `coupling.jacobian_residual`, and at the second step (at an impulsive
    /// start the first Jacobian is that of the jump: the geometric part of
    /// rho dGamma/dt scales with the circulation's change).
    fn jacobian_due(&self, j: &LoadJacobian) -> bool {
        j.age >= self.cfg.jacobian_every
            || j.drift > 0.5
            || self.residual > self.cfg.jacobian_residual
            || (self.jacobians == 1 && j.age == 1)
    }

    /// The hold of one Newton step on strong coupling's fixed point, from the loads
    /// `f_star` at `t_n+1` with the structure at `y_start`: with the free response
    /// `u` ([`CoupledStep::free_response`]),
    /// `(I - J_r P / 2) g = R^T (F_n + F*) / 2 + J_r u / 2` (`J_r = R^T J`), and
    /// `G = (F_n + F*) / 2 + J (u + P g) / 2`.
    fn newton_hold(
        &mut self,
        jac: &LoadJacobian,
        u: &[f64],
        t: f64,
        y_start: &[f64],
        f_star: &[f64],
    ) -> Result<Vec<f64>, RunError> {
        let mean = self.trapezoidal_hold(f_star);
        let g_mean = reduced_force(self.stepper.problem_mut(), t, y_start, &mean)?;
        let d = g_mean.len();
        let mut jr_u = vec![0.0; d];
        matvec(&jac.reduced, u, &mut jr_u);
        let rhs: Vec<f64> = (0..d).map(|i| g_mean[i] + 0.5 * jr_u[i]).collect();
        let g = interface_solve(jac, &rhs);
        let mut pg = vec![0.0; u.len()];
        matvec(&jac.response.load, &g, &mut pg);
        let dy: Vec<f64> = u.iter().zip(&pg).map(|(a, b)| a + b).collect();
        let mut j_dy = vec![0.0; mean.len()];
        matvec(&jac.natural, &dy, &mut j_dy);
        finite_hold(
            mean.iter().zip(&j_dy).map(|(m, v)| m + 0.5 * v).collect(),
            t,
            self.cfg.tolerance,
        )
    }

    /// The stepper's state minus `y_start`.
    fn state_change(&self, y_start: &[f64]) -> Vec<f64> {
        self.stepper
            .y()
            .iter()
            .zip(y_start)
            .map(|(a, b)| a - b)
            .collect()
    }

    /// Linearized coupling: a rank-one (Broyden) update of the loads' Jacobian that
    /// makes it reproduce the step just taken, `J (y_n+1 - y_p) = F_n+1 - F_p`, from
    /// the loads `f_next` the step reached (after several Newton steps, too, the
    /// secant is the whole step's, from the loads `F_p` at the predicted state). The
    /// Jacobian changes with the flow's own state (the rho dGamma/dt term, whose
    /// geometric part follows dGamma/dt); the update follows it along the direction
    /// the structure moves, at no cost.
    pub(super) fn secant_update(
        &mut self,
        t: f64,
        y_start: &[f64],
        f_next: &[f64],
    ) -> Result<(), RunError> {
        let Some(jac) = self.jacobian.as_ref() else {
            return Ok(());
        };
        let predicted = self.assumed_loads(jac, &self.frozen_loads, &self.frozen_state);
        let r: Vec<f64> = f_next.iter().zip(&predicted).map(|(a, b)| a - b).collect();
        let dy = self.state_change(&self.frozen_state);
        let dd: f64 = dy.iter().map(|v| v * v).sum();
        if dd == 0.0 {
            return Ok(());
        }
        let rr = reduced_force(self.stepper.problem_mut(), t, y_start, &r)?;
        let Some(jac) = self.jacobian.as_mut() else {
            return Ok(());
        };
        for (j, dj) in dy.iter().enumerate() {
            let w = dj / dd;
            for (i, ri) in r.iter().enumerate() {
                jac.natural[(i, j)] += ri * w;
            }
            for (i, ri) in rr.iter().enumerate() {
                jac.reduced[(i, j)] += ri * w;
            }
        }
        jac.interface = interface_matrix(&jac.reduced, &jac.response);
        Ok(())
    }

    /// The generalized loads of the lattice at `t` for the structure at state `y`
    /// (a trial solve: the UVLM's wake is not advanced); the lattice is left there.
    fn loads_at(&mut self, t: f64, y: &[f64]) -> Result<Vec<f64>, RunError> {
        let (mut q, mut qd) = (vec![0.0; self.lattice.n], vec![0.0; self.lattice.n]);
        self.stepper.problem_mut().natural(t, y, &mut q, &mut qd);
        self.lattice.carry(&q, &qd);
        let loads = self
            .aero
            .trial_step(t, &self.lattice.nodes, &self.lattice.vel)
            .map_err(|e| aero_err(t, e))?;
        self.lattice.generalized(t, &loads)
    }

    /// Forward differences of [`CoupledStep::loads_at`] at `t_next` about `y`, one
    /// state component at a time, with steps of 1e-7 (1 + |y_j|), every influence
    /// summed directly (`UvlmSolver::set_summation`); and the structure's linear
    /// response over the step from `t`.
    fn load_jacobian(&mut self, t: f64, t_next: f64, y: &[f64]) -> Result<LoadJacobian, RunError> {
        let settings = self.aero.settings();
        let configured = (settings.convection_summation, settings.wash_summation);
        self.aero
            .set_summation(Summation::Direct, Summation::Direct);
        let natural = self.load_differences(t_next, y);
        self.aero.set_summation(configured.0, configured.1);
        let natural = natural?;
        let reduced = self.reduce(t, y, &natural)?;
        let response = StructureResponse::new(self.stepper.problem_mut(), t, y, t_next - t)?;
        let interface = interface_matrix(&reduced, &response);
        Ok(LoadJacobian {
            natural,
            reduced,
            response,
            interface,
            age: 0,
            drift: 0.0,
        })
    }

    fn load_differences(&mut self, t: f64, y: &[f64]) -> Result<Mat<f64>, RunError> {
        let f0 = self.loads_at(t, y)?;
        let (n, m) = (f0.len(), y.len());
        let mut natural = Mat::zeros(n, m);
        let mut yp = y.to_vec();
        for j in 0..m {
            let h = 1e-7 * (1.0 + y[j].abs());
            yp[j] = y[j] + h;
            let f = self.loads_at(t, &yp)?;
            yp[j] = y[j];
            for i in 0..n {
                natural[(i, j)] = (f[i] - f0[i]) / h;
            }
        }
        Ok(natural)
    }

    /// The columns of a natural-coordinate force matrix in the formulation's own
    /// coordinates ([`Structural::reduce_force`]).
    fn reduce(&mut self, t: f64, y: &[f64], natural: &Mat<f64>) -> Result<Mat<f64>, RunError> {
        let problem = self.stepper.problem_mut();
        let mut cols = Vec::with_capacity(natural.ncols());
        for j in 0..natural.ncols() {
            let col: Vec<f64> = (0..natural.nrows()).map(|i| natural[(i, j)]).collect();
            cols.push(reduced_force(problem, t, y, &col)?);
        }
        let d = cols.first().map_or(0, Vec::len);
        Ok(Mat::from_fn(d, cols.len(), |i, j| cols[j][i]))
    }
}

/// The interface's Newton matrix in linearized coupling, `I - J_r P / 2`
/// (`J_r = R^T J` the reduced loads' Jacobian, `P` the structure's response to a held
/// reduced load), factorized.
fn interface_matrix(reduced: &Mat<f64>, response: &StructureResponse) -> PartialPivLu<f64> {
    let jr_p = reduced * &response.load;
    let d = jr_p.nrows();
    Mat::from_fn(d, d, |i, j| {
        f64::from(u8::from(i == j)) - 0.5 * jr_p[(i, j)]
    })
    .partial_piv_lu()
}

/// `(I - J_r P / 2) x = rhs` with the kept factorization.
fn interface_solve(jac: &LoadJacobian, rhs: &[f64]) -> Vec<f64> {
    let mut x = Mat::from_fn(rhs.len(), 1, |i, _| rhs[i]);
    jac.interface.solve_in_place(x.as_mut());
    (0..rhs.len()).map(|i| x[(i, 0)]).collect()
}

/// A linearized coupling hold, or the coupling error at `t` if it is not finite.
fn finite_hold(hold: Vec<f64>, t: f64, tolerance: f64) -> Result<Vec<f64>, RunError> {
    if hold.iter().all(|v| v.is_finite()) {
        Ok(hold)
    } else {
        Err(RunError::Coupling {
            t,
            iterations: 1,
            residual: f64::INFINITY,
            tolerance,
        })
    }
}

/// [`Structural::reduce_force`], or the error of a formulation without it.
fn reduced_force<P: Structural>(
    problem: &mut P,
    t: f64,
    y: &[f64],
    q_force: &[f64],
) -> Result<Vec<f64>, RunError> {
    problem
        .reduce_force(t, y, q_force)
        .ok_or(LINEARIZED_FORMULATION)
}

/// Linearized coupling needs the formulation's own coordinates and mass matrix.
const LINEARIZED_FORMULATION: RunError = RunError::Unsupported {
    what: "coupling.scheme = \"linearized\" with a formulation other than joint coordinates",
};
