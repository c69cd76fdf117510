//! wingdyn: time-domain simulation of flexible aircraft wings.
//!
//! The crate's rooms, in the order of one run's data flow (docs/architecture.md):
//!
//! * [`model`]: the multibody system in natural coordinates and the wing generator;
//!   [`system`]: the general multibody input (`[system]` in a case file);
//! * [`formulation`]: its equations of motion in four formulations, and the static
//!   equilibrium;
//! * [`coupling`]: the vortex lattice on the bodies and the coupling options;
//! * [`case`]: case files, their validation and the [`case::Plan`] built from them;
//! * [`run`]: the one run loop and its step strategies;
//! * [`analysis`]: modes, comparisons of formulations and backends, damping
//!   identification, and the linear aeroelastic stability over speeds;
//! * `io`: the HDF5 and XDMF files, runs into files, plots;
//! * `sweep`: one case at many parameter points, locally or as a Slurm job array,
//!   merged into one file.
#![warn(missing_docs)]

pub mod analysis;
pub mod case;
pub mod coupling;
pub mod formulation;
#[cfg(feature = "hdf5")]
pub mod io;
pub mod model;
pub mod run;
#[cfg(feature = "hdf5")]
pub mod sweep;
pub mod system;

pub use wingdyn_aero as aero;
pub use wingdyn_diffsol as diffsol;
#[cfg(feature = "ida")]
pub use wingdyn_ida as ida;
pub use wingdyn_rk as rk;
pub use wingdyn_solver as solver;
