//! Unsteady vortex-lattice aerodynamics (UVLM) for wingdyn: vortex-ring lattices with a
//! free or prescribed wake, ground effect by images, vortex cores, gusts and unsteady
//! Bernoulli loads (Katz & Plotkin, Low-Speed Aerodynamics, ch. 12-13).
//!
//! Conventions: inertial frame x downstream (aft), y spanwise to the right, z up;
//! free stream V_inf = (U, 0, 0); ground plane z = 0; SI units.
//!
//! Entry points: [`AeroConfig`] (the `[aero]` table, with [`AeroConfig::validate`]),
//! [`UvlmSolver::step`] (lattice nodes driven from outside, for the structural coupling)
//! and [`run_prescribed`] (prescribed rigid motion, giving an [`AeroHistory`]).
//!
//! Modules, each depending only on those listed before it:
//! - [`error`], [`theory`] (closed-form references), [`wake`] (wake storage) and the
//!   private `table` (linear interpolation);
//! - [`config`] (the serde tables), [`geometry`] (meshing of the configured planform),
//!   the private `validate` ([`AeroConfig::validate`], which needs the mesh);
//! - [`gust`] and [`motion`] (prescribed fields and rigid motion);
//! - [`kernels`] (Biot-Savart), [`summation`] (direct or treecode sums of them), [`lattice`] (rings, segments, images), [`loads`]
//!   (unsteady Bernoulli loads);
//! - [`solver`] ([`UvlmSolver`]) and [`runner`] ([`run_prescribed`]).
#![warn(missing_docs)]
// Index loops mirror the equations (panel i, j; component k) and stay as they are.
#![allow(clippy::needless_range_loop)]

pub mod config;
pub mod error;
pub mod geometry;
pub mod gust;
pub mod kernels;
pub mod lattice;
pub mod loads;
pub mod motion;
pub mod runner;
pub mod solver;
pub mod summation;
mod table;
pub mod theory;
pub mod validate;
pub mod wake;

pub use config::{
    AeroConfig, CamberConfig, ChordConfig, CoreConfig, FlightProfile, FlowConfig, GroundConfig,
    GustConfig, LoadsConfig, MotionConfig, OutputConfig, Spacing, SummationConfig, SurfaceConfig,
    TimeConfig, WakeConfig,
};
pub use error::AeroError;
pub use geometry::{build_mesh, Mesh};
pub use lattice::SurfaceDims;
pub use loads::{StepLoads, StripLoads};
pub use runner::{run_prescribed, time_grid, AeroHistory};
pub use solver::{LinearState, LinearUvlm, ModalAero, SolverSettings, SolverStats, UvlmSolver};
pub use wake::WakeSnapshot;
