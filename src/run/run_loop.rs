//! The one run loop. Structural, coupled and aerodynamics-only runs all go through
//! [`drive`]: it walks the step schedule, hands the strategy the breaks inside each
//! step, takes a record at every output step, reports progress, stops on an
//! interrupt, and returns why it stopped. What a step does is the [`Strategy`]'s.
use std::time::Instant;

use wingdyn_solver::Stats;

use super::{Ended, RunError, Sink, StopReason, Summary};

/// What one kind of run does at each step of the loop.
pub(crate) trait Strategy {
    /// The record it makes.
    type Record;
    /// Time of the current state (s).
    fn t(&self) -> f64;
    /// Advance the state to `t_next`, stopping on each of `breaks` (the times in
    /// `(t, t_next]` where an input jumps) and restarting there. A strategy whose
    /// inputs do not change at `t_next` may integrate on towards `horizon` and take
    /// the state at `t_next` from its integrator's continuous extension.
    fn advance(&mut self, t_next: f64, breaks: &[f64], horizon: Horizon) -> Result<(), RunError>;
    /// Sample the quantities integrated over the run at the current state (once per
    /// step, whether or not the step is recorded).
    fn sample(&mut self);
    /// The record of the current state; `wall` is the wall time since the start (s).
    fn record(&mut self, wall: f64) -> Self::Record;
    /// Integrator statistics so far.
    fn stats(&self) -> Stats;
    /// Warnings raised since the last call (each is raised once per run).
    fn take_warnings(&mut self) -> Vec<String> {
        Vec::new()
    }
}

/// What follows an output time: the next input jump, or the run's end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Horizon {
    /// An input jumps at this time (s).
    Break(f64),
    /// The run ends at this time (s).
    End(f64),
}

/// The step times of a run after its start, and which of them are recorded.
#[derive(Debug, Clone)]
pub(crate) struct Schedule {
    /// Step times (s), increasing.
    pub times: Vec<f64>,
    /// A record every this many steps (counting the start as step 0), and always at
    /// the last step.
    pub record_every: usize,
}

impl Schedule {
    fn records(&self, k: usize) -> bool {
        k.is_multiple_of(self.record_every.max(1)) || k == self.times.len()
    }
}

/// Run `strategy` over `schedule`, handing records to `sink`; `breaks` are the
/// times where an input jumps (sorted), `start` the wall clock's start.
pub(crate) fn drive<S: Strategy>(
    strategy: &mut S,
    schedule: &Schedule,
    breaks: &[f64],
    sink: &mut dyn Sink<S::Record>,
    start: Instant,
) -> Ended {
    let mut records = 0;
    let mut warnings = Vec::new();
    let outcome = walk(
        strategy,
        schedule,
        breaks,
        sink,
        start,
        (&mut records, &mut warnings),
    );
    let t = strategy.t();
    let stop = match outcome {
        Ok(true) => StopReason::Completed {
            t_end: schedule.times.last().copied().unwrap_or(t),
        },
        Ok(false) => StopReason::Interrupted { t },
        Err(error) => StopReason::Failed { t, error },
    };
    Ended {
        stop,
        summary: Summary {
            stats: strategy.stats(),
            wall: start.elapsed().as_secs_f64(),
            records,
            warnings,
        },
    }
}

/// The loop itself: `Ok(true)` at the end, `Ok(false)` on an interrupt.
fn walk<S: Strategy>(
    strategy: &mut S,
    schedule: &Schedule,
    breaks: &[f64],
    sink: &mut dyn Sink<S::Record>,
    start: Instant,
    (records, warnings): (&mut usize, &mut Vec<String>),
) -> Result<bool, RunError> {
    let n = schedule.times.len();
    let mut next_break = 0;
    for k in 0..=n {
        if k > 0 {
            let t_next = schedule.times[k - 1];
            let first = next_break;
            while breaks.get(next_break).is_some_and(|&tb| tb <= t_next) {
                next_break += 1;
            }
            let t_end = schedule.times[n - 1];
            let horizon = match breaks.get(next_break) {
                Some(&tb) if tb < t_end => Horizon::Break(tb),
                _ => Horizon::End(t_end),
            };
            strategy.advance(t_next, &breaks[first..next_break], horizon)?;
        }
        for w in strategy.take_warnings() {
            sink.warn(&w);
            warnings.push(w);
        }
        strategy.sample();
        let t = strategy.t();
        if schedule.records(k) {
            let r = strategy.record(start.elapsed().as_secs_f64());
            sink.record(&r)
                .map_err(|message| RunError::Output { t, message })?;
            *records += 1;
        }
        sink.progress(t, k);
        if k < n && sink.stop_requested() {
            return Ok(false);
        }
    }
    // What the last record raised.
    for w in strategy.take_warnings() {
        sink.warn(&w);
        warnings.push(w);
    }
    Ok(true)
}
