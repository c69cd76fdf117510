//! The partitioned aeroelastic step loop.
//!
//! With the structure at `t_n`: move the lattice to the bodies, solve the
//! circulations, shed and convect the wake (`UvlmSolver::step`), map the node forces
//! to generalized forces `F_n`, and advance the structure to `t_n+1` with a load held
//! over the step (the integrator stops exactly on every aero time and restarts there
//! when its load changes):
//!
//! - loose coupling holds `F_n` (or, extrapolated, `F_n + (F_n - F_n-1) / 2`, the
//!   load's value at mid-step to second order);
//! - strong coupling holds the trapezoidal mean `(F_n + F_n+1) / 2`, where `F_n+1`
//!   are the loads of the lattice at the step's end (`UvlmSolver::trial_step`): a
//!   fixed point, iterated from the extrapolated guess with Aitken's dynamic
//!   relaxation until the relative change of the loads is below the tolerance
//!   (non-convergence is [`RunError::Coupling`]).
//!
//! The air loads are constant over each step, so their work on the structure is
//! exactly `F_hold . (q_n+1 - q_n)`; the run records it beside the mechanical energy,
//! so that `E(t) + D(t) - E(0) = W(t)` can be checked (for a root at rest).
use std::time::Instant;

use serde::{Deserialize, Serialize};
use wingdyn_aero::{AeroError, StepLoads, UvlmSolver};
use wingdyn_solver::{Method, Stepper};

use super::LatticeMap;
use crate::formulation::Structural;
use crate::model::ModelError;
use crate::sim::{
    structural_record, AeroRecord, AeroSample, Dissipation, Prescribed, RunError, Sink, Summary,
};

/// A coupled run failed in the aerodynamics.
#[derive(Debug, thiserror::Error)]
#[error("aerodynamics failed at t = {t}: {source}")]
pub struct AeroFailure {
    /// Time reached.
    pub t: f64,
    /// Cause.
    #[source]
    pub source: AeroError,
}

/// Loose or strong coupling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// Loads from the start of the step (optionally extrapolated), one solve per step.
    #[default]
    Loose,
    /// Sub-iterations of each step until the loads converge.
    Strong,
}

/// The `[coupling]` table of a coupled case (docs/cases.md).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingConfig {
    /// `loose` or `strong`.
    #[serde(default)]
    pub scheme: Scheme,
    /// Loose coupling: hold the loads extrapolated to mid-step instead of those of the
    /// step's start.
    #[serde(default)]
    pub extrapolate: bool,
    /// Strong coupling: converged when |F_k+1 - F_k| <= tolerance |F_k+1| (Euclidean
    /// norms of the generalized air forces).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Strong coupling: iterations allowed per step.
    #[serde(default = "default_iterations")]
    pub max_iterations: usize,
    /// Strong coupling: first relaxation factor of Aitken's method, in (0, 1].
    #[serde(default = "default_relaxation")]
    pub relaxation: f64,
    /// Apply the air loads to the structure (false: the lattice rides along and the
    /// loads are computed and recorded, but the structure does not feel them).
    #[serde(default = "yes")]
    pub apply_loads: bool,
    /// Number of structural modes for the modal amplitudes in the output.
    #[serde(default = "default_modes")]
    pub modes: usize,
    /// Write the wake every this many output steps (0: never).
    #[serde(default = "one")]
    pub wake_every: usize,
    /// Aero steps taken on the initial lattice, held still, before t = 0: the wing
    /// has been flying steadily (its wake shed) when the run starts. 0: an impulsive
    /// start at t = 0 (the circulation jumps from zero, with the added-mass impulse
    /// rho dGamma/dt that it implies).
    #[serde(default)]
    pub spin_up: usize,
}

fn default_tolerance() -> f64 {
    1e-6
}
fn default_iterations() -> usize {
    30
}
fn default_relaxation() -> f64 {
    0.5
}
fn yes() -> bool {
    true
}
fn default_modes() -> usize {
    6
}
fn one() -> usize {
    1
}

impl Default for CouplingConfig {
    fn default() -> Self {
        Self {
            scheme: Scheme::Loose,
            extrapolate: false,
            tolerance: default_tolerance(),
            max_iterations: default_iterations(),
            relaxation: default_relaxation(),
            apply_loads: true,
            modes: default_modes(),
            wake_every: 1,
            spin_up: 0,
        }
    }
}

impl CouplingConfig {
    /// Check the ranges serde cannot.
    pub fn validate(&self) -> Result<(), ModelError> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(ModelError::invalid(
                "coupling.tolerance",
                self.tolerance,
                "a finite number > 0",
            ));
        }
        if self.max_iterations == 0 {
            return Err(ModelError::invalid("coupling.max_iterations", 0, ">= 1"));
        }
        if !(self.relaxation > 0.0 && self.relaxation <= 1.0) {
            return Err(ModelError::invalid(
                "coupling.relaxation",
                self.relaxation,
                "0 < relaxation <= 1",
            ));
        }
        Ok(())
    }
}

/// What a coupled run needs besides the structural problem.
pub struct Coupled<'a> {
    /// The UVLM, at its initial state.
    pub aero: &'a mut UvlmSolver,
    /// Lattice nodes on the bodies.
    pub map: &'a LatticeMap,
    /// Scheme and options.
    pub config: &'a CouplingConfig,
    /// End time: a whole number of aero steps.
    pub t_end: f64,
    /// A record every this many aero steps.
    pub output_every: usize,
}

/// Number of aero steps in `t_end`, or the error naming `field`.
pub fn aero_steps(t_end: f64, dt: f64, field: &str) -> Result<usize, ModelError> {
    let steps = (t_end / dt).round();
    if !(steps >= 1.0 && (steps * dt - t_end).abs() <= 1e-9 * t_end.max(dt)) {
        return Err(ModelError::invalid(
            field,
            t_end,
            format!("a positive whole multiple of the aero step dt = {dt} s"),
        ));
    }
    Ok(steps as usize)
}

struct Loop<'a> {
    map: &'a LatticeMap,
    n: usize,
    q: Vec<f64>,
    qd: Vec<f64>,
    nodes: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
}

impl Loop<'_> {
    /// Natural coordinates of the stepper's state, and the lattice they carry.
    fn pose<P: Structural, S: Stepper<P>>(&mut self, stepper: &mut S) {
        let t = stepper.t();
        let y = stepper.y().to_vec();
        stepper
            .problem_mut()
            .natural(t, &y, &mut self.q, &mut self.qd);
        self.map.positions(&self.q, &mut self.nodes);
        self.map.positions(&self.qd, &mut self.vel);
    }

    fn generalized(&self, t: f64, loads: &StepLoads) -> Result<Vec<f64>, RunError> {
        if let Some(k) = loads
            .node_forces
            .iter()
            .position(|f| f.iter().any(|v| !v.is_finite()))
        {
            return Err(RunError::Aero(AeroFailure {
                t,
                source: AeroError::NonFinite {
                    field: format!("node_forces[{k}]"),
                    time: t,
                },
            }));
        }
        let mut g = vec![0.0; self.n];
        self.map.add_forces(&loads.node_forces, &mut g);
        Ok(g)
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Run a coupled simulation from `y0` at t = 0 (see the module documentation).
/// Records go to `sink` at t = 0 and every `output_every` aero steps; the sink's
/// interrupt request stops the run after the current step with
/// [`RunError::Interrupted`].
pub fn run_coupled<P: Structural, M: Method>(
    method: &M,
    problem: P,
    y0: &[f64],
    c: Coupled<'_>,
    sink: &mut dyn Sink,
) -> Result<Summary, RunError> {
    let start = Instant::now();
    let cfg = c.config;
    let aero = c.aero;
    let dt = aero.dt();
    let steps = aero_steps(c.t_end, dt, "solver.t_end").map_err(|_| {
        RunError::Solver(wingdyn_solver::SolverError::invalid(
            "solver.t_end",
            c.t_end,
            format!("a positive whole multiple of the aero step dt = {dt} s"),
        ))
    })?;
    let output_every = c.output_every.max(1);
    let mut stepper = method.init(problem, 0.0, y0)?;
    let n = stepper.problem().model().nq();
    let nn = c.map.nodes.len();
    let mut lp = Loop {
        map: c.map,
        n,
        q: vec![0.0; n],
        qd: vec![0.0; n],
        nodes: vec![[0.0; 3]; nn],
        vel: vec![[0.0; 3]; nn],
    };
    let aero_err = |t: f64, source: AeroError| RunError::Aero(AeroFailure { t, source });
    let mut work = 0.0;
    let mut dissipation = Dissipation::default();
    let mut prescribed = Prescribed::new(stepper.problem().model());
    let mut records = 0;
    let mut outputs = 0;
    let mut f_prev: Option<Vec<f64>> = None;
    let mut held = vec![0.0; n];
    let (mut iterations, mut residual) = (1, 0.0);
    lp.pose(&mut stepper);
    let still = vec![[0.0; 3]; nn];
    for i in (1..=cfg.spin_up).rev() {
        let t = -(i as f64) * dt;
        aero.step(t, &lp.nodes, &still)
            .map_err(|e| aero_err(t, e))?;
    }
    let at = |k: usize| if k == steps { c.t_end } else { k as f64 * dt };
    for k in 0..=steps {
        let t = at(k);
        // The structure is at t: loads there, then shed and convect to t + dt.
        let loads = aero
            .step(t, &lp.nodes, &lp.vel)
            .map_err(|e| aero_err(t, e))?;
        let f_now = lp.generalized(t, &loads)?;
        let model = stepper.problem().model();
        let dissipated = dissipation.sample(model, t, &lp.q, &lp.qd);
        let work_prescribed = prescribed.sample(model, t, &lp.q, &lp.qd);
        if k % output_every == 0 || k == steps {
            let (body_forces, body_moments) =
                c.map.body_loads(&lp.q, &lp.nodes, &loads.node_forces);
            let wake = if cfg.wake_every > 0 && outputs % cfg.wake_every == 0 {
                (0..aero.dims().len())
                    .filter_map(|s| aero.wake_snapshot(s))
                    .collect()
            } else {
                Vec::new()
            };
            outputs += 1;
            let mut r = structural_record(
                model,
                t,
                &lp.q,
                &lp.qd,
                dissipated,
                work_prescribed,
                start.elapsed().as_secs_f64(),
            );
            r.aero = Some(Box::new(AeroRecord {
                sample: AeroSample {
                    lift: loads.lift,
                    induced_drag: loads.induced_drag,
                    pitching_moment: loads.pitching_moment,
                    cl: loads.cl,
                    cdi: loads.cdi,
                    cm: loads.cm,
                    work,
                    wake_rings: (0..aero.dims().len())
                        .map(|s| aero.wake_rows(s) * aero.dims()[s].ns)
                        .sum(),
                    iterations,
                    residual,
                },
                gamma: loads.gamma.clone(),
                delta_p: loads.delta_p.clone(),
                nodes: lp.nodes.clone(),
                body_forces,
                body_moments,
                wake,
            }));
            records += 1;
            sink.record(&r)
                .map_err(|message| RunError::Output { t, message })?;
        }
        sink.progress(t, k);
        if k == steps {
            break;
        }
        if sink.stop_requested() {
            return Err(RunError::Interrupted { t });
        }
        // The load to hold over [t, t + dt].
        let q_start = lp.q.clone();
        let y_start = stepper.y().to_vec();
        let t_next = at(k + 1);
        let advance = |stepper: &mut M::Stepper<P>,
                       hold: &[f64],
                       held: &mut Vec<f64>,
                       first: bool|
         -> Result<(), RunError> {
            let changed = cfg.apply_loads && hold != &held[..];
            if changed {
                held.copy_from_slice(hold);
                stepper
                    .problem_mut()
                    .model_mut()
                    .external
                    .copy_from_slice(held);
            }
            if !first {
                stepper.reset(t, &y_start)?;
            } else if changed {
                stepper.restart()?;
            }
            stepper.advance_to(t_next)?;
            let mut y = stepper.y().to_vec();
            if stepper.problem_mut().project(t_next, &mut y) {
                stepper.set_state(&y)?;
            }
            Ok(())
        };
        match cfg.scheme {
            Scheme::Loose => {
                let hold: Vec<f64> = match (&f_prev, cfg.extrapolate) {
                    (Some(fp), true) => f_now
                        .iter()
                        .zip(fp)
                        .map(|(a, b)| 1.5 * a - 0.5 * b)
                        .collect(),
                    _ => f_now.clone(),
                };
                advance(&mut stepper, &hold, &mut held, true)?;
                lp.pose(&mut stepper);
                (iterations, residual) = (1, 0.0);
            }
            Scheme::Strong => {
                // First guess of the end-of-step loads: linear extrapolation.
                let mut g: Vec<f64> = match &f_prev {
                    Some(fp) => f_now.iter().zip(fp).map(|(a, b)| 2.0 * a - b).collect(),
                    None => f_now.clone(),
                };
                let mut omega = cfg.relaxation;
                let mut r_old: Option<Vec<f64>> = None;
                let mut it = 0;
                loop {
                    it += 1;
                    let hold: Vec<f64> = f_now.iter().zip(&g).map(|(a, b)| 0.5 * (a + b)).collect();
                    advance(&mut stepper, &hold, &mut held, it == 1)?;
                    lp.pose(&mut stepper);
                    let trial = aero
                        .trial_step(t_next, &lp.nodes, &lp.vel)
                        .map_err(|e| aero_err(t_next, e))?;
                    let f_new = lp.generalized(t_next, &trial)?;
                    let r: Vec<f64> = f_new.iter().zip(&g).map(|(a, b)| a - b).collect();
                    let rel = norm(&r) / norm(&f_new).max(f64::MIN_POSITIVE);
                    if rel <= cfg.tolerance || !cfg.apply_loads {
                        (iterations, residual) = (it, rel);
                        break;
                    }
                    if it >= cfg.max_iterations || !rel.is_finite() {
                        return Err(RunError::Coupling {
                            t,
                            iterations: it,
                            residual: rel,
                            tolerance: cfg.tolerance,
                        });
                    }
                    if let Some(ro) = &r_old {
                        let dr: Vec<f64> = r.iter().zip(ro).map(|(a, b)| a - b).collect();
                        let den = dot(&dr, &dr);
                        if den > 0.0 {
                            omega = -omega * dot(ro, &dr) / den;
                        }
                    }
                    for (gi, ri) in g.iter_mut().zip(&r) {
                        *gi += omega * ri;
                    }
                    r_old = Some(r);
                }
            }
        }
        // Work of the held load over the step, exact for a constant force.
        work += held
            .iter()
            .zip(lp.q.iter().zip(&q_start))
            .map(|(f, (a, b))| f * (a - b))
            .sum::<f64>();
        f_prev = Some(f_now);
    }
    Ok(Summary {
        stats: stepper.stats(),
        wall: start.elapsed().as_secs_f64(),
        records,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Dir;

    /// A non-finite node force is a typed aero error naming the node and the time,
    /// never a load handed to the structure.
    #[test]
    fn non_finite_load_is_a_typed_error() {
        let map = LatticeMap {
            nodes: vec![Dir::default(), Dir::default()],
            owners: vec![vec![], vec![]],
            body_origins: vec![],
        };
        let lp = Loop {
            map: &map,
            n: 3,
            q: vec![0.0; 3],
            qd: vec![0.0; 3],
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
