//! Running a plan: the one run loop ([`run_loop`]) and the step strategies plugged
//! into it — a structure alone, a structure coupled to the UVLM (loose or strong),
//! and the UVLM on a prescribed motion. Every run ends with a typed [`StopReason`].
mod coupled;
mod dispatch;
mod energy;
mod error;
mod prescribed;
mod record;
mod run_loop;
mod stop;
mod structural;

pub use error::{AeroFailure, RunError};
pub use record::{AeroRecord, AeroSample, PrescribedRecord, Record, Sink, Summary};
pub use stop::{Ended, StopReason};

use std::time::Instant;

use wingdyn_solver::{Method, Stepper};

use crate::case::{
    Case, CaseError, CoupledAeroPlan, Plan, PlanKind, PrescribedPlan, StructurePlan,
};
use crate::coupling::CouplingConfig;
use crate::formulation::Structural;
use coupled::CoupledStep;
use dispatch::{dispatch, ProblemJob};
use prescribed::PrescribedStep;
use run_loop::{drive, Schedule};
use structural::StructureStep;

/// Run a plan with a structure (structural or coupled), handing records to `sink`.
/// An aerodynamics-only plan ends at once as failed: run it with [`run_prescribed`].
pub fn run(plan: &Plan, sink: &mut dyn Sink) -> Ended {
    match &plan.kind {
        PlanKind::Structure(s) => dispatch(s, Alone { plan: s, sink }),
        PlanKind::Coupled(s, a) => dispatch(
            s,
            WithAir {
                plan: s,
                aero: a,
                config: &s.case.coupling,
                sink,
            },
        ),
        PlanKind::Prescribed(_) => wingdyn_solver::SolverError::invalid(
            "plan",
            "an aerodynamics-only plan",
            "a plan with a structure (use run_prescribed)",
        )
        .into(),
    }
}

/// A structure alone: a step per output time.
struct Alone<'a> {
    plan: &'a StructurePlan,
    sink: &'a mut dyn Sink,
}

impl ProblemJob for Alone<'_> {
    fn with<P: Structural, M: Method>(self, method: &M, problem: P, y0: Vec<f64>) -> Ended {
        run_problem(
            method,
            problem,
            0.0,
            &y0,
            &self.plan.output_times,
            self.sink,
        )
    }
}

/// Integrate `problem` with `method` from `(t0, y0)` through the run loop, stopping
/// exactly on each of `t_out` (and on the model's breaks) and handing a record to
/// `sink` at `t0` and every output time.
pub fn run_problem<P: Structural, M: Method>(
    method: &M,
    problem: P,
    t0: f64,
    y0: &[f64],
    t_out: &[f64],
    sink: &mut dyn Sink,
) -> Ended {
    let start = Instant::now();
    let mut stepper = match method.init(problem, t0, y0) {
        Ok(s) => s,
        Err(e) => return e.into(),
    };
    stepper.set_horizon(t_out.last().copied().unwrap_or(t0));
    let breaks = stepper.problem().model().breaks();
    let schedule = Schedule {
        times: increasing(t0, t_out),
        record_every: 1,
    };
    drive(
        &mut StructureStep::new(stepper),
        &schedule,
        &breaks,
        sink,
        start,
    )
}

/// The times of `t` after `t0` that are later than all before them.
fn increasing(t0: f64, t: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(t.len());
    for &ti in t {
        if ti > out.last().copied().unwrap_or(t0) {
            out.push(ti);
        }
    }
    out
}

/// A structure loaded by the UVLM: a step per aero step.
struct WithAir<'a> {
    plan: &'a StructurePlan,
    aero: &'a CoupledAeroPlan,
    config: &'a CouplingConfig,
    sink: &'a mut dyn Sink,
}

impl ProblemJob for WithAir<'_> {
    fn with<P: Structural, M: Method>(self, method: &M, problem: P, y0: Vec<f64>) -> Ended {
        let t_end = self.plan.case.solver.t_end;
        run_coupled_problem(
            method,
            problem,
            &y0,
            (self.aero, self.config, t_end),
            self.sink,
        )
    }
}

/// Integrate `problem` with `method` from `y0` at t = 0 coupled to the UVLM of
/// `aero` with the options `config`, to `t_end` (a whole number of aero steps),
/// through the run loop: a record at t = 0 and every `aero.output_every` aero steps.
pub fn run_coupled_problem<P: Structural, M: Method>(
    method: &M,
    problem: P,
    y0: &[f64],
    (aero, config, t_end): (&CoupledAeroPlan, &CouplingConfig, f64),
    sink: &mut dyn Sink,
) -> Ended {
    let start = Instant::now();
    let mut stepper = match method.init(problem, 0.0, y0) {
        Ok(s) => s,
        Err(e) => return e.into(),
    };
    stepper.set_horizon(t_end);
    let breaks = stepper.problem().model().breaks();
    let schedule = Schedule {
        times: (1..=aero.steps)
            .map(|k| {
                if k == aero.steps {
                    t_end
                } else {
                    k as f64 * aero.dt
                }
            })
            .collect(),
        record_every: aero.output_every,
    };
    let mut spin = |done, total| {
        sink.spin_up(done, total);
        !sink.stop_requested()
    };
    match CoupledStep::new(
        stepper,
        aero.uvlm.clone(),
        (&aero.map, config),
        aero.nyquist.clone(),
        &mut spin,
    ) {
        Ok(Some(mut step)) => drive(&mut step, &schedule, &breaks, sink, start),
        Ok(None) => Ended::interrupted_at_start(start),
        Err(error) => Ended::failed_at_start(error),
    }
}

/// Run an aerodynamics-only plan, handing a record per step to `sink`; also
/// returns the UVLM's work counters.
pub fn run_prescribed(
    plan: &PrescribedPlan,
    sink: &mut dyn Sink<PrescribedRecord>,
) -> (Ended, wingdyn_aero::SolverStats) {
    let start = Instant::now();
    let schedule = Schedule {
        times: (1..plan.steps).map(|n| n as f64 * plan.dt).collect(),
        record_every: 1,
    };
    match PrescribedStep::new(plan) {
        Ok(mut step) => {
            let ended = drive(&mut step, &schedule, &[], sink, start);
            (ended, step.aero_stats())
        }
        Err(error) => (
            Ended::failed_at_start(error),
            wingdyn_aero::SolverStats::default(),
        ),
    }
}

/// A structural or coupled case that could not run to its end.
#[derive(Debug, thiserror::Error)]
pub enum RunCaseError {
    /// The case is invalid (nothing was run).
    #[error(transparent)]
    Case(#[from] CaseError),
    /// The run stopped early (records up to the stop were delivered).
    #[error("{}", .0.describe())]
    Stopped(StopReason),
}

/// Plan and run a structural or coupled case already parsed, to its end.
pub fn run_case(case: &Case, sink: &mut dyn Sink) -> Result<Summary, RunCaseError> {
    let plan = Plan::from_case(case)?;
    run(&plan, sink)
        .into_result()
        .map_err(RunCaseError::Stopped)
}
