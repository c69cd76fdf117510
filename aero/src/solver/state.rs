//! The solver's state ([`UvlmSolver`]: settings, lattice sizes, wakes, previous
//! circulations and caches), its constructors, accessors and input checks.

use crate::error::AeroError;
use crate::kernels::Core;
use crate::lattice::{Mirrors, PanelGeometry, SurfaceDims};
use crate::loads::{LoadRefs, StepLoads};
use crate::summation::Summation;
use crate::validate::check_pos;
use crate::wake::{Wake, WakeSnapshot};

use super::caches::{AgeCache, LuCache};
use super::settings::{SolverSettings, SolverStats};

/// Unsteady vortex-lattice solver holding the wake and the previous circulations.
///
/// Lattice nodes of surface s are `(nc + 1)(ns + 1)` entries, node (i, j) at
/// `i * (ns + 1) + j` (i chordwise from the leading edge, j spanwise with increasing y),
/// the surfaces one after another. Panels are numbered `i * ns + j` likewise.
///
/// # Example
/// ```
/// use wingdyn_aero::{AeroConfig, UvlmSolver, build_mesh};
/// let mut cfg = AeroConfig::default();
/// cfg.surface.incidence_deg = 5.0;
/// cfg.surface.ns = 8;
/// let mesh = build_mesh(&cfg).unwrap();
/// let mut solver = UvlmSolver::from_config(&cfg).unwrap();
/// let vel = vec![[0.0; 3]; mesh.nodes.len()];
/// let dt = solver.dt();
/// for n in 0..5 {
///     let loads = solver.step(n as f64 * dt, &mesh.nodes, &vel).unwrap();
///     assert!(loads.lift > 0.0);
/// }
/// ```
#[derive(Debug, Clone)]
pub struct UvlmSolver {
    pub(super) settings: SolverSettings,
    pub(super) dims: Vec<SurfaceDims>,
    pub(super) core: Core,
    pub(super) mirrors: Mirrors,
    pub(super) n_panels: usize,
    pub(super) n_nodes: usize,
    pub(super) wakes: Vec<Wake>,
    pub(super) gamma_prev: Option<Vec<f64>>,
    pub(super) gamma_prev2: Option<Vec<f64>>,
    pub(super) t_prev: Option<f64>,
    pub(super) lu: Option<LuCache>,
    pub(super) age: AgeCache,
    pub(super) stats: SolverStats,
    /// The last trial solve, which `step` takes over when called with the same
    /// inputs (the converged iterate of a strongly coupled step).
    pub(super) last_trial: Option<Trial>,
}

/// A solve at `t` for a lattice, kept for `step`.
#[derive(Debug, Clone)]
pub(super) struct Trial {
    pub(super) t: f64,
    pub(super) nodes: Vec<[f64; 3]>,
    pub(super) node_vel: Vec<[f64; 3]>,
    pub(super) geom: PanelGeometry,
    pub(super) gamma: Vec<f64>,
    pub(super) loads: StepLoads,
}

impl UvlmSolver {
    /// A solver for surfaces of the given sizes.
    pub fn new(settings: SolverSettings, dims: Vec<SurfaceDims>) -> Result<Self, AeroError> {
        check_pos("flow.speed", settings.speed)?;
        check_pos("flow.density", settings.density)?;
        check_pos("time.dt", settings.dt)?;
        let radius = settings.core.radius().ok_or_else(|| {
            AeroError::invalid(
                "core.radius",
                "not resolved",
                "a radius (SolverSettings::from_config resolves the default from the lattice)",
            )
        })?;
        check_pos("core.radius", radius)?;
        check_pos("loads.ref_area", settings.ref_area)?;
        check_pos("loads.ref_chord", settings.ref_chord)?;
        if dims.is_empty() {
            return Err(AeroError::invalid("surfaces", 0, ">= 1 surface"));
        }
        for d in &dims {
            if d.nc < 1 {
                return Err(AeroError::invalid("surface.nc", d.nc, ">= 1"));
            }
            if d.ns < 1 {
                return Err(AeroError::invalid("surface.ns", d.ns, ">= 1"));
            }
        }
        let n_panels = dims.iter().map(|d| d.panels()).sum();
        let n_nodes = dims.iter().map(|d| d.nodes()).sum();
        Ok(UvlmSolver {
            core: Core::new(settings.core, radius),
            mirrors: Mirrors::new(settings.ground, settings.symmetry),
            wakes: dims.iter().map(|d| Wake::new(d.ns)).collect(),
            age: AgeCache {
                rows: vec![Vec::new(); dims.len()],
                ..Default::default()
            },
            settings,
            dims,
            n_panels,
            n_nodes,
            gamma_prev: None,
            gamma_prev2: None,
            t_prev: None,
            lu: None,
            stats: SolverStats::default(),
            last_trial: None,
        })
    }

    /// A one-surface solver from a configuration (validated here).
    pub fn from_config(cfg: &crate::config::AeroConfig) -> Result<Self, AeroError> {
        UvlmSolver::new(
            SolverSettings::from_config(cfg)?,
            vec![SurfaceDims {
                nc: cfg.surface.nc,
                ns: cfg.surface.ns,
            }],
        )
    }

    /// Time step, s.
    pub fn dt(&self) -> f64 {
        self.settings.dt
    }
    /// Settings.
    pub fn settings(&self) -> &SolverSettings {
        &self.settings
    }
    /// Sum the wake convection and the wash on the lattice as given from now on.
    /// Finite differences of the load map (a linearization) need
    /// [`Summation::Direct`]: a treecode's choice between expansions and kernels
    /// switches with the geometry, which makes the map rough at the scale of a
    /// difference step.
    pub fn set_summation(&mut self, convection: Summation, wash: Summation) {
        self.settings.convection_summation = convection;
        self.settings.wash_summation = wash;
    }
    /// Surface sizes.
    pub fn dims(&self) -> &[SurfaceDims] {
        &self.dims
    }
    /// Work counters.
    pub fn stats(&self) -> SolverStats {
        self.stats
    }
    /// Number of wake rows of surface `s` (0 if no such surface).
    pub fn wake_rows(&self, s: usize) -> usize {
        self.wakes.get(s).map_or(0, |w| w.rows())
    }

    /// Wake of surface `s` after the last step (see [`WakeSnapshot`]).
    pub fn wake_snapshot(&self, s: usize) -> Option<WakeSnapshot> {
        let w = self.wakes.get(s)?;
        Some(WakeSnapshot {
            time: self.t_prev.unwrap_or(0.0),
            surface: s,
            ns: w.ns,
            rows: w.rows(),
            nodes: w.grid_with(&w.last_te_line),
            gamma: w.gamma.clone(),
        })
    }

    pub(super) fn v_inf(&self) -> [f64; 3] {
        [self.settings.speed, 0.0, 0.0]
    }

    pub(super) fn load_refs(&self) -> LoadRefs {
        LoadRefs {
            density: self.settings.density,
            speed: self.settings.speed,
            area: self.settings.ref_area,
            chord: self.settings.ref_chord,
            moment_ref: self.settings.moment_ref,
            symmetry: self.settings.symmetry,
        }
    }

    pub(super) fn check_inputs(
        &self,
        t: f64,
        nodes: &[[f64; 3]],
        node_vel: &[[f64; 3]],
    ) -> Result<(), AeroError> {
        if nodes.len() != self.n_nodes {
            return Err(AeroError::WrongLength {
                field: "nodes".into(),
                expected: self.n_nodes,
                found: nodes.len(),
            });
        }
        if node_vel.len() != self.n_nodes {
            return Err(AeroError::WrongLength {
                field: "node_vel".into(),
                expected: self.n_nodes,
                found: node_vel.len(),
            });
        }
        if !t.is_finite() {
            return Err(AeroError::NonFinite {
                field: "t".into(),
                time: t,
            });
        }
        if nodes.iter().flatten().any(|v| !v.is_finite()) {
            return Err(AeroError::NonFinite {
                field: "nodes".into(),
                time: t,
            });
        }
        if node_vel.iter().flatten().any(|v| !v.is_finite()) {
            return Err(AeroError::NonFinite {
                field: "node_vel".into(),
                time: t,
            });
        }
        if self.settings.ground {
            if let Some((index, p)) = nodes.iter().enumerate().find(|(_, p)| p[2] <= 0.0) {
                return Err(AeroError::GroundCrossing {
                    what: "wing",
                    index,
                    z: p[2],
                    time: t,
                });
            }
        }
        Ok(())
    }
}
