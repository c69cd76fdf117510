//! The solver's physical and numerical settings, and the counters of its work.

use crate::config::{AeroConfig, CoreConfig, GustConfig, SummationConfig, WakeConfig};
use crate::error::AeroError;
use crate::geometry::{auto_dt, root_pitch_point};
use crate::summation::Summation;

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
    /// Summation of the velocities that move the free wake (at its nodes).
    pub convection_summation: Summation,
    /// Summation of the wake's velocities on the wing (its error enters the loads
    /// directly, hence [`SummationConfig::WASH_FACTOR`] tighter).
    pub wash_summation: Summation,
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
            convection_summation: convection_summation(&cfg.summation),
            wash_summation: wash_summation(&cfg.summation),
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

/// The summation of the velocities at the wake nodes.
fn convection_summation(cfg: &SummationConfig) -> Summation {
    match *cfg {
        SummationConfig::Direct {} => Summation::Direct,
        SummationConfig::Tree { tolerance } => Summation::tree(tolerance),
    }
}

/// The summation of the wake's velocities on the wing: [`SummationConfig::WASH_FACTOR`]
/// tighter than the convection, direct below the treecode's range.
fn wash_summation(cfg: &SummationConfig) -> Summation {
    match *cfg {
        SummationConfig::Tree { tolerance }
            if tolerance / SummationConfig::WASH_FACTOR >= SummationConfig::TOLERANCE_RANGE.0 =>
        {
            Summation::tree(tolerance / SummationConfig::WASH_FACTOR)
        }
        _ => Summation::Direct,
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
    /// induced velocities: lattice, wake and images; the treecode's near field).
    pub kernel_evaluations: u64,
    /// Point-cluster expansion evaluations of the treecode's far field.
    pub expansion_evaluations: u64,
}
