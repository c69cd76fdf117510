//! The step strategy of a structure alone, and the structural advance every strategy
//! with a structure shares: stop on the breaks, restart there, project.
use wingdyn_solver::{Stats, Stepper};

use super::energy::{structural_record, Dissipation, EnergyGuard, PrescribedWork};
use super::run_loop::Strategy;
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
    let before = tb - BREAK_GAP * tb.abs().max(1.0);
    if before > stepper.t() {
        stepper.advance_to(before)?;
    }
    let y = stepper.y().to_vec();
    stepper.reset(tb, &y)?;
    Ok(())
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
    for &tb in breaks {
        if tb > stepper.t() {
            break_at(stepper, tb)?;
        }
    }
    // A break may have brought the stepper onto t_next already.
    if t_next > stepper.t() {
        stepper.advance_to(t_next)?;
    }
    let mut y = stepper.y().to_vec();
    let Some(removed) = stepper.problem_mut().project(t_next, &mut y) else {
        return Ok(0.0);
    };
    // The projection moves the state by its drift, far inside what the step-size
    // control tolerates: the integrator goes on with its step size (a method that
    // cannot keep it restarts) instead of starting from a first-step guess at every
    // output.
    stepper.rewind(t_next, &y)?;
    Ok(removed)
}

/// The natural coordinates of a structural state and the integrals over the run:
/// what every record of a run with a structure starts from.
pub(crate) struct StructureProbe {
    /// Natural coordinates at the last sample.
    pub q: Vec<f64>,
    /// Natural velocities at the last sample.
    pub qd: Vec<f64>,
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
        let y = stepper.y().to_vec();
        stepper
            .problem_mut()
            .natural(t, &y, &mut self.q, &mut self.qd);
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
            &self.q,
            &self.qd,
            self.dissipated,
            self.work.clone(),
            wall,
        );
        r.projected = std::mem::take(&mut self.projected);
        r
    }
}

/// A structure alone: integrate to each output time.
pub(crate) struct StructureStep<P: Structural, S: Stepper<P>> {
    stepper: S,
    probe: StructureProbe,
    energy: EnergyGuard,
    warnings: Vec<String>,
    _problem: std::marker::PhantomData<P>,
}

impl<P: Structural, S: Stepper<P>> StructureStep<P, S> {
    pub(crate) fn new(stepper: S) -> Self {
        let probe = StructureProbe::new(stepper.problem());
        let energy = EnergyGuard::new(stepper.problem().model());
        Self {
            stepper,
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
        self.stepper.t()
    }

    fn advance(&mut self, t_next: f64, breaks: &[f64]) -> Result<(), RunError> {
        let removed = advance_structure(&mut self.stepper, t_next, breaks)?;
        self.probe.projected(removed);
        Ok(())
    }

    fn sample(&mut self) {
        self.probe.pose(&mut self.stepper);
        self.probe.sample(self.stepper.problem(), self.stepper.t());
    }

    fn record(&mut self, wall: f64) -> Record {
        let r = self
            .probe
            .record(self.stepper.problem(), self.stepper.t(), wall);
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
