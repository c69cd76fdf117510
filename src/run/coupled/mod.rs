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
use wingdyn_aero::{AeroError, StepLoads, UvlmSolver};
use wingdyn_solver::{Stats, Stepper};

use super::error::AeroFailure;
use super::run_loop::{Horizon, Strategy};
use super::structural::{advance_structure, StructureProbe};
use super::{AeroRecord, AeroSample, Record, RunError};
use crate::coupling::{
    Accelerator, Aitken, CouplingConfig, Guard, Iqn, LatticeMap, Nyquist, Scheme,
};
use crate::formulation::Structural;

mod linearized;

use linearized::LoadJacobian;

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

    /// `(F_n + f_end) / 2`: the hold of the trapezoidal rule for end-of-step loads
    /// `f_end`.
    fn trapezoidal_hold(&self, f_end: &[f64]) -> Vec<f64> {
        self.f_now
            .iter()
            .zip(f_end)
            .map(|(a, b)| 0.5 * (a + b))
            .collect()
    }
}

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
