//! The step strategy of a coupled run: the partitioned aeroelastic step.
//!
//! With the structure at `t_n`: move the lattice to the bodies, solve the
//! circulations, shed and convect the wake (`UvlmSolver::step`), map the node forces
//! to generalized forces `F_n`, and advance the structure to `t_n+1` with a load held
//! over the step (the integrator stops exactly on every aero time and restarts there
//! when its load changes, and on every break inside the step):
//!
//! - loose coupling holds `F_n` (or, extrapolated, `F_n + (F_n - F_n-1) / 2`, the
//!   load's value at mid-step to second order);
//! - strong coupling holds the trapezoidal mean `(F_n + F_n+1) / 2`, where `F_n+1`
//!   are the loads of the lattice at the step's end (`UvlmSolver::trial_step`): a
//!   fixed point, iterated from the extrapolated guess with an accelerator (IQN-ILS
//!   by default, or Aitken's dynamic relaxation; `coupling::accelerate`) until the relative change of the loads is below the tolerance
//!   (non-convergence is [`RunError::Coupling`]).
//!
//! - linearized coupling (joint coordinates) takes strong coupling's fixed point in
//!   one Newton step, with one load solve per step: the loads at `t_n+1` with the
//!   structure at a predicted end state (a trial solve) and, every so often, their
//!   finite-difference Jacobian `J` and the structure's linear response over the
//!   step; the structure then holds the trapezoidal mean those predict
//!   (`CoupledStep::linearized`). A second Newton step follows where the last step's
//!   first one left a large interface residual, or the Jacobian is new.
//!
//! Every scheme holds its load constant over each step, so its work on the structure
//! is exactly `F_hold . (q_n+1 - q_n)`; the run records it beside the
//! mechanical energy, so that `E(t) + D(t) - E(0) = W(t)` can be checked (for a root
//! at rest).
use wingdyn_aero::summation::Summation;
use wingdyn_aero::{AeroError, StepLoads, UvlmSolver};
use wingdyn_solver::{Stats, Stepper};

use super::error::AeroFailure;
use super::run_loop::{Horizon, Strategy};
use super::structural::{advance_structure, StructureProbe};
use super::{AeroRecord, AeroSample, Record, RunError};
use crate::coupling::{
    Accelerator, Aitken, CouplingConfig, Guard, Iqn, LatticeMap, Nyquist, Scheme,
};
use crate::formulation::{matvec, Structural};
use faer::linalg::solvers::Solve;
use faer::Mat;

/// The lattice on the structure at the last pose.
struct Lattice<'a> {
    map: &'a LatticeMap,
    /// Natural coordinates of the structure.
    n: usize,
    nodes: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
}

impl Lattice<'_> {
    /// Carry the lattice with the natural coordinates `q` and velocities `qd`.
    fn carry(&mut self, q: &[f64], qd: &[f64]) {
        self.map.positions(q, &mut self.nodes);
        self.map.positions(qd, &mut self.vel);
    }

    fn generalized(&self, t: f64, loads: &StepLoads) -> Result<Vec<f64>, RunError> {
        self.generalized_of(t, &loads.node_forces)
    }

    /// The generalized forces of node forces `forces` (checked finite).
    fn generalized_of(&self, t: f64, forces: &[[f64; 3]]) -> Result<Vec<f64>, RunError> {
        if let Some(k) = forces.iter().position(|f| f.iter().any(|v| !v.is_finite())) {
            return Err(RunError::Aero(AeroFailure {
                t,
                source: AeroError::NonFinite {
                    field: format!("node_forces[{k}]"),
                    time: t,
                },
            }));
        }
        let mut g = vec![0.0; self.n];
        self.map.add_forces(forces, &mut g);
        Ok(g)
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn aero_err(t: f64, source: AeroError) -> RunError {
    RunError::Aero(AeroFailure { t, source })
}

/// The structure and the UVLM, stepped together by the aero step.
pub(crate) struct CoupledStep<'a, P: Structural, S: Stepper<P>> {
    stepper: S,
    probe: StructureProbe,
    lattice: Lattice<'a>,
    aero: UvlmSolver,
    cfg: &'a CouplingConfig,
    /// Loads of the lattice at the current time.
    loads: StepLoads,
    /// Their generalized forces.
    f_now: Vec<f64>,
    /// The generalized forces at the previous aero time.
    f_prev: Option<Vec<f64>>,
    /// The load the structure holds.
    held: Vec<f64>,
    /// Work of the air loads on the structure since t = 0 (J).
    work: f64,
    /// Coupling iterations and relative residual of the step that ended here.
    iterations: usize,
    residual: f64,
    /// Records made (for `coupling.wake_every`).
    outputs: usize,
    /// The strong coupling's load update.
    accelerator: Accelerate,
    /// The end-of-step loads the last step assumed (for the interface residual).
    assumed: Vec<f64>,
    /// Watches the interface residual.
    guard: Guard,
    /// `auto` coupling after the guard tripped: `after_guard` from then on.
    switched: bool,
    /// What `auto` coupling turns to: linearized on joint coordinates, strong on
    /// the formulations without coordinates of their own.
    after_guard: Scheme,
    /// Warnings not yet taken by the run loop.
    warnings: Vec<String>,
    /// Linearized coupling: the loads' Jacobian and its age in aero steps.
    jacobian: Option<LoadJacobian>,
    /// Linearized coupling: Jacobians computed.
    jacobians: usize,
    /// Linearized coupling: the loads of the step that ended here at its end, with
    /// the structure at the state predicted for it, and that state: the base of the
    /// secant update.
    frozen_loads: Vec<f64>,
    frozen_state: Vec<f64>,
    /// Linearized coupling: the interface residual the last step had after its first
    /// Newton step, which decides whether the next step takes more.
    one_step_residual: f64,
    _problem: std::marker::PhantomData<P>,
}

/// The finite-difference Jacobian of the end-of-step loads with respect to the
/// structural state, in natural coordinates (for the interface residual and the
/// hold) and in the formulation's own (`R^T J`), with the structure's response.
struct LoadJacobian {
    natural: Mat<f64>,
    reduced: Mat<f64>,
    response: StructureResponse,
    age: usize,
    /// The last step's unexplained share of the change of the loads.
    drift: f64,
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

impl<'a, P: Structural, S: Stepper<P>> CoupledStep<'a, P, S> {
    /// The coupled state at t = 0: the lattice on the structure, the spin-up steps
    /// taken on it held still, and the loads at t = 0. `spin(done, total)` is called
    /// after each spin-up step and returns whether to go on: `None` when it did not.
    pub(crate) fn new(
        mut stepper: S,
        mut aero: UvlmSolver,
        (map, cfg): (&'a LatticeMap, &'a CouplingConfig),
        nyquist: Nyquist,
        spin: &mut dyn FnMut(usize, usize) -> bool,
    ) -> Result<Option<Self>, RunError> {
        let mut probe = StructureProbe::new(stepper.problem());
        let n = probe.q.len();
        let nn = map.nodes.len();
        let mut lattice = Lattice {
            map,
            n,
            nodes: vec![[0.0; 3]; nn],
            vel: vec![[0.0; 3]; nn],
        };
        probe.pose(&mut stepper);
        lattice.carry(&probe.q, &probe.qd);
        let dt = aero.dt();
        let still = vec![[0.0; 3]; nn];
        for i in (1..=cfg.spin_up).rev() {
            let t = -(i as f64) * dt;
            aero.step(t, &lattice.nodes, &still)
                .map_err(|e| aero_err(t, e))?;
            if !spin(cfg.spin_up + 1 - i, cfg.spin_up) {
                return Ok(None);
            }
        }
        let t0 = stepper.t();
        let loads = aero
            .step(t0, &lattice.nodes, &lattice.vel)
            .map_err(|e| aero_err(t0, e))?;
        let f_now = lattice.generalized(t0, &loads)?;
        let y0 = stepper.y().to_vec();
        let after_guard = match stepper.problem_mut().reduce_force(t0, &y0, &f_now) {
            Some(_) => Scheme::Linearized,
            None => Scheme::Strong,
        };
        Ok(Some(Self {
            stepper,
            probe,
            lattice,
            aero,
            cfg,
            loads,
            f_now,
            f_prev: None,
            held: vec![0.0; n],
            work: 0.0,
            iterations: 1,
            residual: 0.0,
            outputs: 0,
            accelerator: Accelerate::new(cfg),
            assumed: Vec::new(),
            guard: Guard::new(cfg.guard_residual, nyquist),
            switched: false,
            after_guard,
            warnings: Vec::new(),
            jacobian: None,
            jacobians: 0,
            frozen_loads: Vec::new(),
            frozen_state: Vec::new(),
            one_step_residual: 0.0,
            _problem: std::marker::PhantomData,
        }))
    }

    /// Hold `hold` over `[t, t_next]` and integrate there from `y_start` (`first`:
    /// the stepper is at `t` already; otherwise it is reset there), then carry the
    /// lattice to the state reached.
    fn hold_and_advance(
        &mut self,
        hold: &[f64],
        (t, y_start): (f64, &[f64]),
        t_next: f64,
        breaks: &[f64],
        first: bool,
    ) -> Result<(), RunError> {
        let changed = self.cfg.apply_loads && hold != &self.held[..];
        if changed {
            self.held.copy_from_slice(hold);
            self.stepper
                .problem_mut()
                .model_mut()
                .external
                .copy_from_slice(&self.held);
        }
        // The load is a small change for the step-size control (it follows the
        // structure's motion over one aero step): the integrator keeps its step size
        // rather than starting again from a first-step guess.
        if !first {
            self.stepper.rewind(t, y_start)?;
        } else if changed {
            self.stepper.inputs_changed()?;
        }
        let removed = advance_structure(&mut self.stepper, t_next, breaks)?;
        self.probe.projected(removed);
        self.probe.pose(&mut self.stepper);
        self.lattice.carry(&self.probe.q, &self.probe.qd);
        Ok(())
    }

    /// The scheme of the next step: `auto` is loose until the guard trips, then
    /// `after_guard`.
    fn scheme_now(&self) -> Scheme {
        match (self.cfg.scheme, self.switched) {
            (Scheme::Auto, false) => Scheme::Loose,
            (Scheme::Auto, true) => self.after_guard,
            (scheme, _) => scheme,
        }
    }

    /// Feed the step's interface residual to the guard; `auto` coupling turns strong
    /// when it trips.
    fn watch(&mut self, t: f64) {
        if let Some(mut w) = self.guard.observe(t, self.residual) {
            if self.cfg.scheme == Scheme::Auto {
                self.switched = true;
                let name = match self.after_guard {
                    Scheme::Linearized => "linearized",
                    _ => "strong",
                };
                w.push_str(&format!(
                    "; coupling = \"auto\": {name} coupling from here on"
                ));
            }
            self.warnings.push(w);
        }
    }

    /// Loose coupling: hold the loads of the step's start (or their extrapolation to
    /// mid-step).
    fn loose(
        &mut self,
        t: f64,
        y_start: &[f64],
        t_next: f64,
        breaks: &[f64],
    ) -> Result<(), RunError> {
        let hold: Vec<f64> = match (&self.f_prev, self.cfg.extrapolate) {
            (Some(fp), true) => self
                .f_now
                .iter()
                .zip(fp)
                .map(|(a, b)| 1.5 * a - 0.5 * b)
                .collect(),
            _ => self.f_now.clone(),
        };
        // The end-of-step loads a hold implies: the trapezoidal rule's F_n+1.
        self.assumed = hold
            .iter()
            .zip(&self.f_now)
            .map(|(h, f)| 2.0 * h - f)
            .collect();
        self.hold_and_advance(&hold, (t, y_start), t_next, breaks, true)?;
        self.iterations = 1;
        Ok(())
    }

    /// Strong coupling: iterate the trapezoidal hold to a fixed point of the
    /// end-of-step loads, updated between iterations by the accelerator.
    fn strong(
        &mut self,
        t: f64,
        y_start: &[f64],
        t_next: f64,
        breaks: &[f64],
    ) -> Result<(), RunError> {
        let cfg = self.cfg;
        let mut g = self.extrapolated_loads();
        self.accelerator.next_step();
        let mut it = 0;
        loop {
            it += 1;
            let hold = self.trapezoidal_hold(&g);
            self.hold_and_advance(&hold, (t, y_start), t_next, breaks, it == 1)?;
            let trial = self
                .aero
                .trial_step(t_next, &self.lattice.nodes, &self.lattice.vel)
                .map_err(|e| aero_err(t_next, e))?;
            let f_new = self.lattice.generalized(t_next, &trial)?;
            let r: Vec<f64> = f_new.iter().zip(&g).map(|(a, b)| a - b).collect();
            let rel = norm(&r) / norm(&f_new).max(f64::MIN_POSITIVE);
            if rel <= cfg.tolerance || !cfg.apply_loads {
                (self.iterations, self.residual) = (it, rel);
                self.assumed.clear();
                return Ok(());
            }
            if it >= cfg.max_iterations || !rel.is_finite() {
                return Err(RunError::Coupling {
                    t,
                    iterations: it,
                    residual: rel,
                    tolerance: cfg.tolerance,
                });
            }
            g = self.accelerator.next(&g, &f_new);
        }
    }
    /// The end-of-step loads extrapolated linearly from the last two aero times
    /// (the loads now at the first step).
    fn extrapolated_loads(&self) -> Vec<f64> {
        match &self.f_prev {
            Some(fp) => self
                .f_now
                .iter()
                .zip(fp)
                .map(|(a, b)| 2.0 * a - b)
                .collect(),
            None => self.f_now.clone(),
        }
    }

    /// Linearized coupling: strong coupling's fixed point taken in one Newton step,
    /// with one load solve. Strong coupling holds `G = (F_n + F_n+1) / 2` over the
    /// step, where `F_n+1` are the loads at the state the step reaches; here
    /// `F_n+1 ~ F_p + J (y_n+1 - y_p)` (`F_p` the loads at `t_n+1` with the structure
    /// at a predicted state `y_p`, `J` their Jacobian) and `y_n+1 - y_n ~ u + P g`,
    /// the structure's linear response over the step (`StructureResponse`) to the
    /// reduced load `g = R^T G`. That gives a linear system for `g` of the joint
    /// coordinates' size ([`CoupledStep::newton_hold`]); the structure then
    /// integrates the step once with `G` held. The loads are linearized about `y_p`,
    /// the structure's linear response to the extrapolated hold, not about `y_n`: the
    /// linearization error is quadratic in the distance to the state reached, and the
    /// prediction is much closer to it than the step's start.
    fn linearized(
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

    /// `(F_n + f_end) / 2`: the hold of the trapezoidal rule for end-of-step loads
    /// `f_end`.
    fn trapezoidal_hold(&self, f_end: &[f64]) -> Vec<f64> {
        self.f_now
            .iter()
            .zip(f_end)
            .map(|(a, b)| 0.5 * (a + b))
            .collect()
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
    fn secant_update(&mut self, t: f64, y_start: &[f64], f_next: &[f64]) -> Result<(), RunError> {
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
        Ok(LoadJacobian {
            natural,
            reduced,
            response,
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

/// `(I - J_r P / 2) x = rhs`: the interface's Newton matrix in linearized coupling
/// (`J_r = R^T J` the reduced loads' Jacobian, `P` the structure's response to a held
/// reduced load).
fn interface_solve(jac: &LoadJacobian, rhs: &[f64]) -> Vec<f64> {
    let d = rhs.len();
    let jr_p = &jac.reduced * &jac.response.load;
    let lhs = Mat::from_fn(d, d, |i, j| {
        f64::from(u8::from(i == j)) - 0.5 * jr_p[(i, j)]
    });
    let mut x = Mat::from_fn(d, 1, |i, _| rhs[i]);
    lhs.partial_piv_lu().solve_in_place(x.as_mut());
    (0..d).map(|i| x[(i, 0)]).collect()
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

/// The accelerator of a strongly coupled step.
enum Accelerate {
    Iqn(Iqn),
    Aitken(Aitken),
}

impl Accelerate {
    fn new(cfg: &CouplingConfig) -> Self {
        match cfg.accelerator {
            Accelerator::IqnIls => Self::Iqn(Iqn::new(cfg.relaxation, cfg.reuse)),
            Accelerator::Aitken => Self::Aitken(Aitken::new(cfg.relaxation)),
        }
    }

    fn next_step(&mut self) {
        match self {
            Self::Iqn(a) => a.next_step(),
            Self::Aitken(a) => a.next_step(),
        }
    }

    fn next(&mut self, x: &[f64], x_out: &[f64]) -> Vec<f64> {
        match self {
            Self::Iqn(a) => a.next(x, x_out),
            Self::Aitken(a) => a.next(x, x_out),
        }
    }
}

impl<P: Structural, S: Stepper<P>> Strategy for CoupledStep<'_, P, S> {
    type Record = Record;

    fn t(&self) -> f64 {
        self.stepper.t()
    }

    /// Every aero step changes the load, so the structure stops at each (`horizon`
    /// unused).
    fn advance(&mut self, t_next: f64, breaks: &[f64], _horizon: Horizon) -> Result<(), RunError> {
        let t = self.stepper.t();
        let q_start = self.probe.q.clone();
        let y_start = self.stepper.y().to_vec();
        match self.scheme_now() {
            Scheme::Loose | Scheme::Auto => self.loose(t, &y_start, t_next, breaks)?,
            Scheme::Strong => self.strong(t, &y_start, t_next, breaks)?,
            Scheme::Linearized => self.linearized(t, &y_start, t_next, breaks)?,
        }
        // Work of the held load over the step, exact for a constant force.
        self.work += self
            .held
            .iter()
            .zip(self.probe.q.iter().zip(&q_start))
            .map(|(f, (a, b))| f * (a - b))
            .sum::<f64>();
        // The structure is at t_next: loads there, then shed and convect.
        let loads = self
            .aero
            .step(t_next, &self.lattice.nodes, &self.lattice.vel)
            .map_err(|e| aero_err(t_next, e))?;
        let f_next = self.lattice.generalized(t_next, &loads)?;
        if !self.assumed.is_empty() {
            let r: Vec<f64> = f_next
                .iter()
                .zip(&self.assumed)
                .map(|(a, b)| a - b)
                .collect();
            self.residual = norm(&r) / norm(&f_next).max(f64::MIN_POSITIVE);
            if self.iterations == 1 {
                self.one_step_residual = self.residual;
            }
            if let Some(j) = self.jacobian.as_mut() {
                let change: Vec<f64> = f_next.iter().zip(&self.f_now).map(|(a, b)| a - b).collect();
                j.drift = norm(&r) / norm(&change).max(1e-12 * norm(&f_next));
                self.secant_update(t, &y_start, &f_next)?;
            }
        }
        self.watch(t_next);
        self.f_prev = Some(std::mem::replace(&mut self.f_now, f_next));
        self.loads = loads;
        Ok(())
    }

    fn sample(&mut self) {
        self.probe.sample(self.stepper.problem(), self.stepper.t());
    }

    fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }

    fn record(&mut self, wall: f64) -> Record {
        let (aero, cfg, loads) = (&self.aero, self.cfg, &self.loads);
        let (body_forces, body_moments) =
            self.lattice
                .map
                .body_loads(&self.probe.q, &self.lattice.nodes, &loads.node_forces);
        let wake = if cfg.wake_every > 0 && self.outputs.is_multiple_of(cfg.wake_every) {
            (0..aero.dims().len())
                .filter_map(|s| aero.wake_snapshot(s))
                .collect()
        } else {
            Vec::new()
        };
        self.outputs += 1;
        let mut r = self
            .probe
            .record(self.stepper.problem(), self.stepper.t(), wall);
        r.aero = Some(Box::new(AeroRecord {
            sample: AeroSample {
                lift: loads.lift,
                induced_drag: loads.induced_drag,
                pitching_moment: loads.pitching_moment,
                cl: loads.cl,
                cdi: loads.cdi,
                cm: loads.cm,
                work: self.work,
                wake_rings: (0..aero.dims().len())
                    .map(|s| aero.wake_rows(s) * aero.dims()[s].ns)
                    .sum(),
                iterations: self.iterations,
                residual: self.residual,
                kernel_evaluations: aero.stats().kernel_evaluations,
                expansion_evaluations: aero.stats().expansion_evaluations,
            },
            gamma: loads.gamma.clone(),
            delta_p: loads.delta_p.clone(),
            nodes: self.lattice.nodes.clone(),
            body_forces,
            body_moments,
            wake,
        }));
        r
    }

    fn stats(&self) -> Stats {
        self.stepper.stats()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::SlotSum;

    /// A non-finite node force is a typed aero error naming the node and the time,
    /// never a load handed to the structure.
    #[test]
    fn non_finite_load_is_a_typed_error() {
        let map = LatticeMap {
            nodes: vec![SlotSum::default(), SlotSum::default()],
            owners: vec![vec![], vec![]],
            body_origins: vec![],
        };
        let lp = Lattice {
            map: &map,
            n: 3,
            nodes: vec![[0.0; 3]; 2],
            vel: vec![[0.0; 3]; 2],
        };
        let loads = StepLoads {
            node_forces: vec![[1.0, 2.0, 3.0], [0.0, f64::NAN, 0.0]],
            ..StepLoads::default()
        };
        match lp.generalized(0.75, &loads) {
            Err(RunError::Aero(AeroFailure {
                t,
                source: AeroError::NonFinite { field, time },
            })) => {
                assert_eq!((t, time), (0.75, 0.75));
                assert_eq!(field, "node_forces[1]");
            }
            other => panic!("expected a non-finite error, got {other:?}"),
        }
        let fine = StepLoads {
            node_forces: vec![[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]],
            ..StepLoads::default()
        };
        assert!(lp.generalized(0.75, &fine).is_ok());
    }
}
