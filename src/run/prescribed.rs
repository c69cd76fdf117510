//! The step strategy of an aerodynamics-only run: the rigid surface follows its
//! prescribed motion, and each step solves the lattice there.
use wingdyn_aero::{StepLoads, UvlmSolver};
use wingdyn_solver::Stats;

use super::error::AeroFailure;
use super::run_loop::{Horizon, Strategy};
use super::{PrescribedRecord, RunError};
use crate::case::PrescribedPlan;

/// The UVLM on its prescribed motion.
pub(crate) struct PrescribedStep<'a> {
    plan: &'a PrescribedPlan,
    aero: UvlmSolver,
    /// Index of the current step (its time is `n dt`).
    n: usize,
    t: f64,
    nodes: Vec<[f64; 3]>,
    loads: StepLoads,
}

impl<'a> PrescribedStep<'a> {
    /// The first step, at t = 0 (an impulsive start).
    pub(crate) fn new(plan: &'a PrescribedPlan) -> Result<Self, RunError> {
        let mut s = Self {
            plan,
            aero: plan.uvlm.clone(),
            n: 0,
            t: 0.0,
            nodes: Vec::new(),
            loads: StepLoads::default(),
        };
        s.solve(0.0)?;
        Ok(s)
    }

    fn solve(&mut self, t: f64) -> Result<(), RunError> {
        let (nodes, vel) = self.plan.motion.apply(&self.plan.nodes, t);
        self.loads = self
            .aero
            .step(t, &nodes, &vel)
            .map_err(|source| RunError::Aero(AeroFailure { t, source }))?;
        self.nodes = nodes;
        self.t = t;
        Ok(())
    }

    /// The solver's work counters.
    pub(crate) fn aero_stats(&self) -> wingdyn_aero::SolverStats {
        self.aero.stats()
    }
}

impl Strategy for PrescribedStep<'_> {
    type Record = PrescribedRecord;

    fn t(&self) -> f64 {
        self.t
    }

    fn advance(&mut self, t_next: f64, _breaks: &[f64], _horizon: Horizon) -> Result<(), RunError> {
        self.n += 1;
        self.solve(t_next)
    }

    fn sample(&mut self) {}

    fn record(&mut self, _wall: f64) -> PrescribedRecord {
        let every = self.plan.case.aero.output.wake_every;
        let last = self.n + 1 == self.plan.steps;
        let wake = if last || (every > 0 && self.n.is_multiple_of(every)) {
            (0..self.aero.dims().len())
                .filter_map(|s| self.aero.wake_snapshot(s))
                .collect()
        } else {
            Vec::new()
        };
        let st = self.plan.motion.state(self.t);
        PrescribedRecord {
            t: self.t,
            heave: st.heave,
            pitch: st.pitch,
            loads: self.loads.clone(),
            nodes: self.nodes.clone(),
            wake,
            kernel_evaluations: self.aero.stats().kernel_evaluations,
            expansion_evaluations: self.aero.stats().expansion_evaluations,
        }
    }

    fn stats(&self) -> Stats {
        Stats::default()
    }
}
