//! What a run hands out as it goes: one [`Record`] per output time, to a [`Sink`];
//! and the [`Summary`] at the end.
use wingdyn_solver::Stats;

use crate::model::Energy;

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
    /// Max |Phi_q q'' - gamma| (acceleration-level violation) of the integrator's
    /// accelerations; 0 with joint coordinates and where the integrator has no
    /// `y'` at the record (docs/output.md).
    pub phidd_norm: f64,
    /// The largest violation (position or velocity level) the projection removed
    /// since the last record; 0 if it did not act.
    pub projected: f64,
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
    /// The UVLM's segment-point kernel evaluations since the start (steps and trial
    /// solves, spin-up included).
    pub kernel_evaluations: u64,
    /// The UVLM treecode's point-cluster expansion evaluations since the start.
    pub expansion_evaluations: u64,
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

/// Receives records as they are made (an HDF5 writer, a vector, ...): [`Record`]s
/// of runs with a structure, [`PrescribedRecord`]s of aerodynamics-only runs.
pub trait Sink<R = Record> {
    /// Take one record.
    fn record(&mut self, r: &R) -> Result<(), String>;

    /// The run reached `t` after `steps` steps of the run loop (output times of a
    /// structural run, aero steps otherwise); for progress display.
    fn progress(&mut self, _t: f64, _steps: usize) {}

    /// `done` of the `total` spin-up steps of a coupled run (the wake shed on the
    /// structure held still before t = 0) are taken; for progress display.
    fn spin_up(&mut self, _done: usize, _total: usize) {}

    /// A warning the run raised (once each): the figures and the remedy.
    fn warn(&mut self, _message: &str) {}

    /// Whether the run should stop after the current step (an interrupt).
    fn stop_requested(&self) -> bool {
        false
    }
}

impl<R: Clone> Sink<R> for Vec<R> {
    fn record(&mut self, r: &R) -> Result<(), String> {
        self.push(r.clone());
        Ok(())
    }
}

/// What a finished run reports.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    /// Integrator statistics.
    pub stats: Stats,
    /// Wall time (s).
    pub wall: f64,
    /// Number of records.
    pub records: usize,
    /// Warnings the run raised, in order.
    pub warnings: Vec<String>,
}

/// One step of an aerodynamics-only run: the loads of the rigid surface at `t`.
#[derive(Debug, Clone)]
pub struct PrescribedRecord {
    /// Time (s).
    pub t: f64,
    /// Heave of the surface (m).
    pub heave: f64,
    /// Pitch of the surface (rad).
    pub pitch: f64,
    /// Loads, circulations and strips of the step.
    pub loads: wingdyn_aero::StepLoads,
    /// Lattice nodes of the step (m).
    pub nodes: Vec<[f64; 3]>,
    /// Wake snapshots taken at this step (one per surface), if any.
    pub wake: Vec<wingdyn_aero::WakeSnapshot>,
    /// The UVLM's segment-point kernel evaluations since the start.
    pub kernel_evaluations: u64,
    /// The UVLM treecode's point-cluster expansion evaluations since the start.
    pub expansion_evaluations: u64,
}
