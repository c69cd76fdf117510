//! wingdyn: time-domain simulation of flexible aircraft wings.
//!
//! * [`model`]: the multibody system in natural coordinates and the wing generator;
//! * [`system`]: the general multibody input (`[system]` in a case file);
//! * [`formulation`]: its equations of motion in four formulations;
//! * [`modes`]: linear modes about the static equilibrium;
//! * [`sim`]: the run loop that drives a backend and records a trajectory.
#![warn(missing_docs)]

pub mod aero_case;
pub mod case;
pub mod compare;
pub mod coupling;
pub mod driver;
pub mod formulation;
pub mod model;
pub mod modes;
#[cfg(feature = "hdf5")]
pub mod output;
#[cfg(feature = "plot")]
pub mod plot;
#[cfg(feature = "hdf5")]
pub mod runfile;
pub mod sim;
pub mod system;
#[cfg(feature = "hdf5")]
pub mod xdmf;

pub use wingdyn_aero as aero;
pub use wingdyn_diffsol as diffsol;
#[cfg(feature = "ida")]
pub use wingdyn_ida as ida;
pub use wingdyn_rk as rk;
pub use wingdyn_solver as solver;
