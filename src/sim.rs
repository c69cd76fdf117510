//! The run loop: drive any backend over a [`Structural`] formulation, stop exactly on
//! every output time, project where the formulation asks, and record the state,
//! constraint violation and energy.
use std::time::Instant;

use thiserror::Error;
use wingdyn_solver::{Method, SolverError, Stats, Stepper};

use crate::formulation::{Index1, Structural};
use crate::model::{Energy, Model};

/// One output record.
#[derive(Debug, Clone)]
pub struct Record {
    /// Time (s).
    pub t: f64,
    /// Natural coordinates.
    pub q: Vec<f64>,
    /// Natural velocities.
    pub qd: Vec<f64>,
    /// Joint angles (rad), two per joint.
    pub angles: Vec<f64>,
    /// Joint rates (rad/s).
    pub rates: Vec<f64>,
    /// Max |Phi| (position-level violation).
    pub phi_norm: f64,
    /// Max |Phi_q q' + Phi_t| (velocity-level violation).
    pub phid_norm: f64,
    /// Energy terms (J).
    pub energy: Energy,
    /// Energy dissipated by the dampers since the start (J, trapezoidal rule over
    /// output steps).
    pub dissipated: f64,
    /// Work done on the system by its prescribed motions, the root's `[motion]` and
    /// the drives, since the start (J): the power of the rheonomic constraints,
    /// `lambda^T Phi_t`, by the trapezoidal rule over the times it is sampled at.
    /// 0 when nothing is prescribed to move.
    pub prescribed_work: f64,
    /// Force of each drive row on its point along the row's axis (N), `-lambda`.
    pub drive_forces: Vec<f64>,
    /// Wall time since the start (s).
    pub wall: f64,
    /// Air loads, in coupled runs.
    pub aero: Option<Box<AeroRecord>>,
}

/// Air loads of one output step of a coupled run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AeroSample {
    /// Lift (N).
    pub lift: f64,
    /// Induced drag (N).
    pub induced_drag: f64,
    /// Pitching moment about the reference point (N m).
    pub pitching_moment: f64,
    /// Lift coefficient.
    pub cl: f64,
    /// Induced-drag coefficient.
    pub cdi: f64,
    /// Pitching-moment coefficient.
    pub cm: f64,
    /// Work done by the air loads on the structure since t = 0 (J).
    pub work: f64,
    /// Wake rings.
    pub wake_rings: usize,
    /// Coupling iterations of the step that ended here (1 for loose coupling).
    pub iterations: usize,
    /// Relative load residual of the last iteration (0 for loose coupling).
    pub residual: f64,
}

/// Everything the aerodynamics gives at one output step of a coupled run.
#[derive(Debug, Clone, Default)]
pub struct AeroRecord {
    /// Integral loads and bookkeeping.
    pub sample: AeroSample,
    /// Ring circulations (m^2/s), panel order of the UVLM.
    pub gamma: Vec<f64>,
    /// Pressure jump per panel (Pa).
    pub delta_p: Vec<f64>,
    /// Lattice node positions (m).
    pub nodes: Vec<[f64; 3]>,
    /// Resultant air force on each body (N).
    pub body_forces: Vec<[f64; 3]>,
    /// Air moment on each body about its first basic point (N m).
    pub body_moments: Vec<[f64; 3]>,
    /// Wake of each surface after the step's shedding.
    pub wake: Vec<wingdyn_aero::WakeSnapshot>,
}

/// A failed run: what went wrong and when. Records up to the failure were delivered.
#[derive(Debug, Error)]
pub enum RunError {
    /// The integrator failed.
    #[error("integration failed: {0}")]
    Solver(#[from] SolverError),
    /// The aerodynamics failed (coupled runs).
    #[error(transparent)]
    Aero(#[from] crate::coupling::AeroFailure),
    /// The strongly coupled iteration of a step did not converge.
    #[error(
        "coupling did not converge at t = {t}: load residual {residual:.3e} after \
         {iterations} iterations (coupling.tolerance = {tolerance:e}); reduce the aero \
         step, raise coupling.max_iterations or lower coupling.relaxation"
    )]
    Coupling {
        /// Start of the step that failed (last converged time).
        t: f64,
        /// Iterations made.
        iterations: usize,
        /// Relative residual of the last iterate.
        residual: f64,
        /// Tolerance asked.
        tolerance: f64,
    },
    /// The run was interrupted (SIGINT) after the step ending at `t`.
    #[error("interrupted at t = {t}")]
    Interrupted {
        /// Last time completed.
        t: f64,
    },
    /// The output sink failed.
    #[error("output failed at t = {t}: {message}")]
    Output {
        /// Time of the record.
        t: f64,
        /// Message.
        message: String,
    },
}

/// Receives records as they are made (an HDF5 writer, a vector, ...).
pub trait Sink {
    /// Take one record.
    fn record(&mut self, r: &Record) -> Result<(), String>;

    /// The run reached `t` (called at every output time, and at every aero step of a
    /// coupled run); for progress display. `steps` counts steps of the driving loop.
    fn progress(&mut self, _t: f64, _steps: usize) {}

    /// Whether the run should stop after the current step (an interrupt).
    fn stop_requested(&self) -> bool {
        false
    }
}

impl Sink for Vec<Record> {
    fn record(&mut self, r: &Record) -> Result<(), String> {
        self.push(r.clone());
        Ok(())
    }
}

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Integrator statistics.
    pub stats: Stats,
    /// Wall time (s).
    pub wall: f64,
    /// Number of records.
    pub records: usize,
}

pub(crate) fn constraint_norms(model: &Model, t: f64, q: &[f64], qd: &[f64]) -> (f64, f64) {
    let m = model.nc();
    let mut phi = vec![0.0; m];
    model.phi(q, t, &mut phi);
    let mut rate = vec![0.0; m];
    model.phi_t(t, &mut rate);
    model.for_phi_q(q, |r, j, v| rate[r] += v * qd[j]);
    let max = |v: &[f64]| v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    (max(&phi), max(&rate))
}

/// Damper dissipation since the start, by the trapezoidal rule over the times it is
/// sampled at.
#[derive(Debug, Default)]
pub(crate) struct Dissipation {
    last: Option<(f64, f64)>,
    total: f64,
}

impl Dissipation {
    /// Sample the damping power at `t`; returns the energy dissipated so far (J).
    pub(crate) fn sample(&mut self, model: &Model, t: f64, q: &[f64], qd: &[f64]) -> f64 {
        let power = model.damping_power(q, qd);
        if let Some((tp, pp)) = self.last {
            self.total += 0.5 * (power + pp) * (t - tp);
        }
        self.last = Some((t, power));
        self.total
    }
}

/// The multipliers of the rheonomic constraints (the prescribed root's rows and the
/// drives), from the index-1 system at the sampled state (the same equations every
/// formulation integrates, so their values agree to the integration tolerance), and
/// the work they do, `int lambda^T Phi_t dt` (the constraint force `-Phi_q^T lambda`
/// has power `-lambda^T Phi_q q' = lambda^T Phi_t` on the constraint manifold), by
/// the trapezoidal rule over the samples.
pub(crate) struct Prescribed {
    index1: Option<Index1>,
    phit: Vec<f64>,
    last: Option<(f64, f64)>,
    total: f64,
}

impl Prescribed {
    /// For `model`; nothing is computed if nothing moves by prescription.
    pub(crate) fn new(model: &Model) -> Self {
        let moving = !model.root.motion.is_fixed() || !model.drives.is_empty();
        Self {
            index1: moving.then(|| Index1::new(model.clone(), 0.0, 0.0, false)),
            phit: vec![0.0; model.nc()],
            last: None,
            total: 0.0,
        }
    }

    /// Sample at `(t, q, q')` with `model`'s current external loads: the work so
    /// far (J) and the drive forces (N). NaN if the augmented matrix is singular
    /// there (the integration itself would have failed first).
    pub(crate) fn sample(
        &mut self,
        model: &Model,
        t: f64,
        q: &[f64],
        qd: &[f64],
    ) -> (f64, Vec<f64>) {
        let Some(i1) = self.index1.as_mut() else {
            return (0.0, Vec::new());
        };
        i1.model_mut().external.copy_from_slice(&model.external);
        let (power, forces) = match i1.multipliers(t, q, qd) {
            Ok(lambda) => {
                model.phi_t(t, &mut self.phit);
                let p = lambda.iter().zip(&self.phit).map(|(l, p)| l * p).sum();
                (p, lambda[model.drive_row()..].iter().map(|l| -l).collect())
            }
            Err(_) => (f64::NAN, vec![f64::NAN; model.drives.len()]),
        };
        if let Some((tp, pp)) = self.last {
            self.total += 0.5 * (power + pp) * (t - tp);
        }
        self.last = Some((t, power));
        (self.total, forces)
    }
}

/// The structural part of a record at `(t, q, q')` (no air loads).
pub(crate) fn structural_record(
    model: &Model,
    t: f64,
    q: &[f64],
    qd: &[f64],
    dissipated: f64,
    prescribed: (f64, Vec<f64>),
    wall: f64,
) -> Record {
    let (phi_norm, phid_norm) = constraint_norms(model, t, q, qd);
    Record {
        prescribed_work: prescribed.0,
        drive_forces: prescribed.1,
        t,
        angles: model.joint_angles(q),
        rates: model.joint_rates(q, qd),
        energy: model.energy(q, qd),
        q: q.to_vec(),
        qd: qd.to_vec(),
        phi_norm,
        phid_norm,
        dissipated,
        wall,
        aero: None,
    }
}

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

/// Integrate `problem` with `method` from `(t0, y0)`, stopping exactly on each of
/// `t_out` and handing a record to `sink` at `t0` and every output time.
pub fn run<P: Structural, M: Method>(
    method: &M,
    problem: P,
    t0: f64,
    y0: &[f64],
    t_out: &[f64],
    sink: &mut dyn Sink,
) -> Result<Summary, RunError> {
    let start = Instant::now();
    let mut stepper = method.init(problem, t0, y0)?;
    let n = stepper.problem().model().nq();
    let mut q = vec![0.0; n];
    let mut qd = vec![0.0; n];
    let mut dissipation = Dissipation::default();
    let mut prescribed = Prescribed::new(stepper.problem().model());
    let mut records = 0;
    let mut emit = |stepper: &mut M::Stepper<P>, records: &mut usize| -> Result<(), RunError> {
        let t = stepper.t();
        let y = stepper.y().to_vec();
        let p = stepper.problem_mut();
        p.natural(t, &y, &mut q, &mut qd);
        let model = p.model();
        let dissipated = dissipation.sample(model, t, &q, &qd);
        let work = prescribed.sample(model, t, &q, &qd);
        let r = structural_record(
            model,
            t,
            &q,
            &qd,
            dissipated,
            work,
            start.elapsed().as_secs_f64(),
        );
        *records += 1;
        sink.record(&r)
            .map_err(|message| RunError::Output { t, message })?;
        sink.progress(t, *records);
        if sink.stop_requested() {
            return Err(RunError::Interrupted { t });
        }
        Ok(())
    };
    emit(&mut stepper, &mut records)?;
    let breaks = stepper.problem().model().breaks();
    let mut next_break = 0;
    let mut last_emitted = t0;
    for &t in t_out {
        // Restart at every break before (or at) this output time.
        while let Some(&tb) = breaks.get(next_break).filter(|&&tb| tb <= t) {
            next_break += 1;
            if tb > stepper.t() {
                break_at(&mut stepper, tb)?;
            }
        }
        if t <= last_emitted {
            continue;
        }
        // A break may have brought the stepper onto t already.
        if t > stepper.t() {
            stepper.advance_to(t)?;
        }
        let mut y = stepper.y().to_vec();
        if stepper.problem_mut().project(t, &mut y) {
            stepper.set_state(&y)?;
        }
        emit(&mut stepper, &mut records)?;
        last_emitted = t;
    }
    Ok(Summary {
        stats: stepper.stats(),
        wall: start.elapsed().as_secs_f64(),
        records,
    })
}
