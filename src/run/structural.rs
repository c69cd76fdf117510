//! The step strategy of a structure alone, and the structural advance every strategy
//! with a structure shares: stop on the breaks, restart there, project.
use wingdyn_solver::{Stats, Stepper};

use super::energy::{structural_record, Dissipation, EnergyGuard, PrescribedWork};
use super::run_loop::{Horizon, Strategy};
use super::{Record, RunError};
use crate::formulation::Structural;

/// Gap before a break where the integration stops (relative to max(1, |t|)): every
/// evaluation of the step that ends there sees the inputs from before the break.
const BREAK_GAP: f64 = 1e-12;

/// Stop just before the break `tb` and restart at `tb` itself with the same state:
/// the steps up to it see only the inputs from before (a step load is
/// right-continuous, so a step ending exactly at `tb` would see its new value in its
/// last stages), the restart's first evaluation those from after, and no step
/// straddles the jump. Skipping the gap changes the state by about
/// `1e-12 |q'|`, below any tolerance.
fn break_at<P: Structural, S: Stepper<P>>(stepper: &mut S, tb: f64) -> Result<(), RunError> {
    let before = before_break(tb);
    // A stepper already within the gap of `before` (a step that ended on it up to
    // round-off) restarts from where it is: the difference is below the gap itself.
    if before - stepper.t() > BREAK_GAP * tb.abs().max(1.0) {
        stepper.advance_to(before)?;
    }
    let y = stepper.y().to_vec();
    stepper.reset(tb, &y)?;
    Ok(())
}

/// Where the integration stops before a break at `tb` (see [`break_at`]).
fn before_break(tb: f64) -> f64 {
    tb - BREAK_GAP * tb.abs().max(1.0)
}

/// Stop on and restart at each of `breaks` after the stepper's time.
fn cross_breaks<P: Structural, S: Stepper<P>>(
    stepper: &mut S,
    breaks: &[f64],
) -> Result<(), RunError> {
    for &tb in breaks {
        if tb > stepper.t() {
            break_at(stepper, tb)?;
        }
    }
    Ok(())
}

/// Project the stepper's state onto the constraints if the formulation asks, and
/// go on from there; returns the largest violation removed (0 if it did not act).
fn project_state<P: Structural, S: Stepper<P>>(stepper: &mut S) -> Result<f64, RunError> {
    let t = stepper.t();
    let mut y = stepper.y().to_vec();
    let Some(removed) = stepper.problem_mut().project(t, &mut y) else {
        return Ok(0.0);
    };
    // The projection moves the state by its drift, far inside what the step-size
    // control tolerates: the integrator goes on with its step size (a method that
    // cannot keep it restarts) instead of starting from a first-step guess.
    stepper.rewind(t, &y)?;
    Ok(removed)
}

/// Advance `stepper` to `t_next` through `breaks` (each after the stepper's time is
/// stopped on and restarted at), then project the state onto the constraints if the
/// formulation asks; returns the largest violation the projection removed (0 if it
/// did not act).
pub(crate) fn advance_structure<P: Structural, S: Stepper<P>>(
    stepper: &mut S,
    t_next: f64,
    breaks: &[f64],
) -> Result<f64, RunError> {
    cross_breaks(stepper, breaks)?;
    // A break may have brought the stepper onto t_next already.
    if t_next > stepper.t() {
        stepper.advance_to(t_next)?;
    }
    project_state(stepper)
}

/// The state at an output time (from the integrator's interpolant, or where it
/// landed).
#[derive(Debug, Clone)]
pub(crate) struct Sample {
    /// Time (s).
    pub t: f64,
    /// The stepper's state vector at `t`.
    pub y: Vec<f64>,
    /// Its `y'`, where the integrator gives it at `t`.
    pub yp: Option<Vec<f64>>,
}

impl Sample {
    /// The stepper's own state, at a step's end.
    fn landed<P, S: Stepper<P>>(&mut self, stepper: &S, t: f64) {
        self.t = t;
        self.y.clear();
        self.y.extend_from_slice(stepper.y());
        let mut yp = self.yp.take().unwrap_or_default();
        yp.clear();
        yp.extend_from_slice(stepper.yp());
        self.yp = Some(yp);
    }
}

/// Whether the structure's outputs come from the integrator's interpolant: for a
/// method that asks for it (`Stepper::interpolates_outputs`) on an ODE or index-1
/// form, or on a DAE form that puts its samples back onto the constraints
/// (`Structural::corrects_samples`: GGL). Uncorrected, the interpolated positions
/// of those forms are off the constraints by the interpolation error (GGL on a
/// pendulum at rtol 1e-7: 9e-8, against under 1e-8 at the steps). Index-3 lands:
/// its velocities are outside IDA's error test, and without the stops its steps grow
/// and its answers worsen (the six-body chain at rtol 1e-4 then ran to 10 s with a
/// tip error of 13 % of the amplitude, where landing stops it at 2.39 s for the
/// energy it creates).
fn samples_from_interpolant<P: Structural, S: Stepper<P>>(stepper: &S) -> bool {
    let problem = stepper.problem();
    stepper.interpolates_outputs() && (problem.form().index() <= 1 || problem.corrects_samples())
}

/// Advance `stepper` through `breaks` and on past `t_next` with its own steps, never
/// past `horizon` (stopping short of a break as [`break_at`] does), and take the
/// state at `t_next` from the last step's interpolant into `sample`: an output time
/// is not a reason to shorten a step (an implicit method would also refresh its
/// Jacobian there). A step may pass several
/// outputs. The projection, where the formulation asks for it, acts on every step's
/// end before the integration goes on from it (for a step that passed an output, at
/// the start of the next call), so the interpolant of a step stays valid for every
/// output inside it and the steps do not depend on the outputs. Returns the largest
/// violation projected away.
pub(crate) fn advance_sampled<P: Structural, S: Stepper<P>>(
    stepper: &mut S,
    t_next: f64,
    breaks: &[f64],
    horizon: Horizon,
    sample: &mut Sample,
) -> Result<f64, RunError> {
    let limit = match horizon {
        Horizon::Break(tb) => before_break(tb),
        Horizon::End(t_end) => t_end,
    };
    if !samples_from_interpolant(stepper) || limit < t_next {
        // The method lands on t_next, or the next break (or the end) is at t_next
        // itself: stop there.
        let removed = advance_structure(stepper, t_next, breaks)?;
        sample.landed(stepper, t_next);
        return Ok(removed);
    }
    let mut removed = 0.0f64;
    if t_next > stepper.t() {
        // The integration goes on from the last step's end: project it first.
        removed = project_state(stepper)?;
        cross_breaks(stepper, breaks)?;
        while stepper.t() < t_next {
            let t0 = stepper.t();
            if stepper.step(limit)? <= t0 {
                // No progress possible short of the limit: land on t_next.
                stepper.advance_to(t_next)?;
            }
            if stepper.t() < t_next {
                removed = removed.max(project_state(stepper)?);
            }
        }
    }
    if stepper.t() > t_next {
        sample.t = t_next;
        sample.y.resize(stepper.y().len(), 0.0);
        stepper.interpolate(t_next, &mut sample.y)?;
        let corrected = stepper.problem_mut().correct_sample(t_next, &mut sample.y);
        removed = removed.max(corrected);
        let mut yp = sample.yp.take().unwrap_or_default();
        yp.resize(sample.y.len(), 0.0);
        sample.yp = stepper.interpolate_rate(t_next, &mut yp)?.then_some(yp);
    } else {
        sample.landed(stepper, t_next);
    }
    Ok(removed)
}

/// The natural coordinates of a structural state and the integrals over the run:
/// what every record of a run with a structure starts from.
pub(crate) struct StructureProbe {
    /// Natural coordinates at the last sample.
    pub q: Vec<f64>,
    /// Natural velocities at the last sample.
    pub qd: Vec<f64>,
    /// Natural accelerations at the last sample, where the formulation has them
    /// ([`Structural::natural_accelerations`]).
    qdd: Option<Vec<f64>>,
    dissipation: Dissipation,
    prescribed: PrescribedWork,
    dissipated: f64,
    work: (f64, Vec<f64>),
    /// The largest violation projected away since the last record.
    projected: f64,
}

impl StructureProbe {
    pub(crate) fn new<P: Structural>(problem: &P) -> Self {
        let n = problem.model().nq();
        Self {
            q: vec![0.0; n],
            qd: vec![0.0; n],
            qdd: None,
            dissipation: Dissipation::default(),
            prescribed: PrescribedWork::new(problem.model()),
            dissipated: 0.0,
            work: (0.0, Vec::new()),
            projected: 0.0,
        }
    }

    /// Take note of a violation the projection removed (from [`advance_structure`]).
    pub(crate) fn projected(&mut self, removed: f64) {
        self.projected = self.projected.max(removed);
    }

    /// Natural coordinates of the stepper's state.
    pub(crate) fn pose<P: Structural, S: Stepper<P>>(&mut self, stepper: &mut S) {
        let t = stepper.t();
        let (y, yp) = (stepper.y().to_vec(), stepper.yp().to_vec());
        self.pose_of(stepper.problem_mut(), t, &y, Some(&yp));
    }

    /// Natural coordinates of the state `y` at `t`, with its `y'` where known.
    pub(crate) fn pose_of<P: Structural>(
        &mut self,
        problem: &mut P,
        t: f64,
        y: &[f64],
        yp: Option<&[f64]>,
    ) {
        problem.natural(t, y, &mut self.q, &mut self.qd);
        let mut qdd = self.qdd.take().unwrap_or_else(|| vec![0.0; self.q.len()]);
        self.qdd = problem
            .natural_accelerations(t, y, yp, &mut qdd)
            .then_some(qdd);
    }

    /// Sample the dissipation and the prescribed work at the last pose.
    pub(crate) fn sample<P: Structural>(&mut self, problem: &P, t: f64) {
        let model = problem.model();
        self.dissipated = self.dissipation.sample(model, t, &self.q, &self.qd);
        self.work = self.prescribed.sample(model, t, &self.q, &self.qd);
    }

    /// The structural record of the last sample (and the projections since the
    /// last record).
    pub(crate) fn record<P: Structural>(&mut self, problem: &P, t: f64, wall: f64) -> Record {
        let mut r = structural_record(
            problem.model(),
            t,
            (&self.q, &self.qd, self.qdd.as_deref()),
            self.dissipated,
            self.work.clone(),
            wall,
        );
        r.projected = std::mem::take(&mut self.projected);
        r
    }
}

/// A structure alone: integrate past each output time and sample it from the
/// continuous extension.
pub(crate) struct StructureStep<P: Structural, S: Stepper<P>> {
    stepper: S,
    /// The state at the last output time.
    sample: Sample,
    probe: StructureProbe,
    energy: EnergyGuard,
    warnings: Vec<String>,
    _problem: std::marker::PhantomData<P>,
}

impl<P: Structural, S: Stepper<P>> StructureStep<P, S> {
    pub(crate) fn new(stepper: S) -> Self {
        let probe = StructureProbe::new(stepper.problem());
        let energy = EnergyGuard::new(stepper.problem().model(), stepper.problem().form());
        let sample = Sample {
            t: stepper.t(),
            y: stepper.y().to_vec(),
            yp: Some(stepper.yp().to_vec()),
        };
        Self {
            stepper,
            sample,
            probe,
            energy,
            warnings: Vec::new(),
            _problem: std::marker::PhantomData,
        }
    }
}

impl<P: Structural, S: Stepper<P>> Strategy for StructureStep<P, S> {
    type Record = Record;

    fn t(&self) -> f64 {
        self.sample.t
    }

    fn advance(&mut self, t_next: f64, breaks: &[f64], horizon: Horizon) -> Result<(), RunError> {
        if let Some(created) = self.energy.failure() {
            return Err(created);
        }
        let removed =
            advance_sampled(&mut self.stepper, t_next, breaks, horizon, &mut self.sample)?;
        self.probe.projected(removed);
        Ok(())
    }

    fn sample(&mut self) {
        let Sample { t, y, yp } = &self.sample;
        self.probe
            .pose_of(self.stepper.problem_mut(), *t, y, yp.as_deref());
        self.probe.sample(self.stepper.problem(), *t);
    }

    fn record(&mut self, wall: f64) -> Record {
        let r = self
            .probe
            .record(self.stepper.problem(), self.sample.t, wall);
        self.warnings.extend(self.energy.observe(&r));
        r
    }

    fn stats(&self) -> Stats {
        self.stepper.stats()
    }

    fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }
}
