//! The solver's physical and numerical settings, and the counters of its work.

use crate::config::{AeroConfig, CoreConfig, GustConfig, WakeConfig};
use crate::error::AeroError;
use crate::geometry::{auto_dt, root_pitch_point};

/// Physical and numerical settings of the solver (everything but the geometry).
#[derive(Debug, Clone, PartialEq)]
pub struct SolverSettings {
    /// Free-stream speed U, m/s; V_inf = (U, 0, 0).
    pub speed: f64,
    /// Air density, kg/m^3.
    pub density: f64,
    /// Fixed time step, s.
    pub dt: f64,
    /// Wake model.
    pub wake: WakeConfig,
    /// Vortex core.
    pub core: CoreConfig,
    /// Ground plane z = 0 (image method).
    pub ground: bool,
    /// Symmetry plane y = 0 (image method; totals doubled).
    pub symmetry: bool,
    /// Gust field.
    pub gust: GustConfig,
    /// Moment reference point, m.
    pub moment_ref: [f64; 3],
    /// Reference area, m^2.
    pub ref_area: f64,
    /// Reference chord, m.
    pub ref_chord: f64,
    /// Cache prescribed-wake row influences by age while the lattice does not move
    /// (exact up to round-off; `false` only to check or benchmark the direct path).
    pub age_cache: bool,
}

impl SolverSettings {
    /// Settings of a configuration (validated here); dt resolved (`auto`: see
    /// [`crate::geometry::auto_dt`]).
    pub fn from_config(cfg: &AeroConfig) -> Result<Self, AeroError> {
        cfg.validate()?;
        let dt = cfg.time.dt.unwrap_or_else(|| auto_dt(cfg));
        let panel = crate::geometry::build_mesh(cfg)?.smallest_edge();
        let core = cfg.core.with_radius(cfg.core.radius_for(panel));
        Ok(SolverSettings {
            speed: cfg.flow.speed,
            density: cfg.flow.density,
            dt,
            wake: cfg.wake.clone(),
            core,
            ground: cfg.ground.is_some(),
            symmetry: cfg.surface.symmetry,
            gust: cfg.gust.clone(),
            moment_ref: cfg
                .loads
                .moment_ref
                .unwrap_or_else(|| root_pitch_point(cfg)),
            ref_area: cfg.ref_area(),
            ref_chord: cfg.ref_chord(),
            age_cache: true,
        })
    }
}

/// Counters of the work done, to pin the solver's behaviour in tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SolverStats {
    /// Steps taken.
    pub steps: usize,
    /// Influence matrices built and factored.
    pub matrix_builds: usize,
    /// Wake rows whose influence was taken from the age cache.
    pub cached_rows: usize,
    /// Wake rows whose influence was computed directly.
    pub direct_rows: usize,
    /// Segment-point kernel evaluations of the steps and trial steps (the cost of the
    /// induced velocities: lattice, wake and images).
    pub kernel_evaluations: u64,
}
