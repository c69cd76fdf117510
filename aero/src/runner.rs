//! Prescribed-motion runner built on [`UvlmSolver`].

use crate::config::AeroConfig;
use crate::error::AeroError;
use crate::geometry::{auto_dt, build_mesh, root_pitch_point};
use crate::lattice::SurfaceDims;
use crate::loads::StripLoads;
use crate::motion::RigidMotion;
use crate::solver::{SolverStats, UvlmSolver};
use crate::wake::WakeSnapshot;

/// Time histories of a prescribed-motion run (one entry per step unless noted).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AeroHistory {
    /// Time step used, s.
    pub dt: f64,
    /// Times, s.
    pub time: Vec<f64>,
    /// Heave of the surface, m.
    pub heave: Vec<f64>,
    /// Pitch of the surface, rad.
    pub pitch: Vec<f64>,
    /// Lift coefficient.
    pub cl: Vec<f64>,
    /// Induced-drag coefficient.
    pub cdi: Vec<f64>,
    /// Side-force coefficient.
    pub cy: Vec<f64>,
    /// Pitching-moment coefficient.
    pub cm: Vec<f64>,
    /// Lift, N.
    pub lift: Vec<f64>,
    /// Induced drag, N.
    pub induced_drag: Vec<f64>,
    /// Side force, N.
    pub side_force: Vec<f64>,
    /// Pitching moment, N m.
    pub pitching_moment: Vec<f64>,
    /// Per-strip loads of each step.
    pub strips: Vec<Vec<StripLoads>>,
    /// Ring circulations of each step, m^2/s.
    pub gamma: Vec<Vec<f64>>,
    /// Kernel evaluations since the start, after each step ([`crate::SolverStats`]).
    pub kernel_evaluations: Vec<u64>,
    /// Treecode expansion evaluations since the start, after each step.
    pub expansion_evaluations: Vec<u64>,
    /// Wake snapshots (every `output.wake_every` steps, and always the last step); at
    /// each such step one snapshot per surface, in surface order.
    pub wake: Vec<WakeSnapshot>,
    /// Lattice size of each surface.
    pub dims: Vec<SurfaceDims>,
    /// Lattice nodes of each step (the positions passed to [`UvlmSolver::step`]),
    /// surfaces concatenated, node (i, j) of a surface at i (ns + 1) + j, m.
    pub nodes: Vec<Vec<[f64; 3]>>,
    /// Lattice nodes at the last step, m.
    pub final_nodes: Vec<[f64; 3]>,
    /// Solver work counters.
    pub stats: SolverStats,
}

/// Number of steps and the time step of a configuration.
pub fn time_grid(cfg: &AeroConfig) -> (usize, f64) {
    let dt = cfg.time.dt.unwrap_or_else(|| auto_dt(cfg));
    let steps = match (cfg.time.steps, cfg.time.t_end) {
        (Some(n), _) => n,
        (None, Some(te)) => ((te / dt) - 1e-9).ceil().max(1.0) as usize,
        (None, None) => 100,
    };
    (steps, dt)
}

/// Run the configured prescribed rigid motion from t = 0 (impulsive start).
///
/// # Example
/// ```
/// let mut cfg = wingdyn_aero::AeroConfig::default();
/// cfg.surface.incidence_deg = 4.0;
/// cfg.surface.ns = 8;
/// cfg.time.steps = Some(8);
/// let h = wingdyn_aero::run_prescribed(&cfg).unwrap();
/// assert_eq!(h.cl.len(), 8);
/// ```
pub fn run_prescribed(cfg: &AeroConfig) -> Result<AeroHistory, AeroError> {
    cfg.validate()?;
    let mesh = build_mesh(cfg)?;
    let mut solver = UvlmSolver::from_config(cfg)?;
    let (steps, dt) = time_grid(cfg);
    let motion = RigidMotion::new(
        &cfg.motion,
        cfg.flow.speed,
        cfg.ref_chord(),
        root_pitch_point(cfg),
    );
    let mut h = AeroHistory {
        dt,
        dims: solver.dims().to_vec(),
        ..Default::default()
    };
    let every = cfg.output.wake_every;
    for n in 0..steps {
        let t = n as f64 * dt;
        let (nodes, vel) = motion.apply(&mesh.nodes, t);
        let loads = solver.step(t, &nodes, &vel)?;
        let st = motion.state(t);
        h.time.push(t);
        h.heave.push(st.heave);
        h.pitch.push(st.pitch);
        h.cl.push(loads.cl);
        h.cdi.push(loads.cdi);
        h.cy.push(loads.cy);
        h.cm.push(loads.cm);
        h.lift.push(loads.lift);
        h.induced_drag.push(loads.induced_drag);
        h.side_force.push(loads.side_force);
        h.pitching_moment.push(loads.pitching_moment);
        h.strips.push(loads.strips);
        h.kernel_evaluations.push(solver.stats().kernel_evaluations);
        h.expansion_evaluations
            .push(solver.stats().expansion_evaluations);
        h.gamma.push(loads.gamma);
        let last = n + 1 == steps;
        if last || (every > 0 && n % every == 0) {
            for s in 0..solver.dims().len() {
                if let Some(w) = solver.wake_snapshot(s) {
                    h.wake.push(w);
                }
            }
        }
        if last {
            h.final_nodes.clone_from(&nodes);
        }
        h.nodes.push(nodes);
    }
    h.stats = solver.stats();
    Ok(h)
}
