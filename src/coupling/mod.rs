//! Aeroelastic coupling: the vortex lattice rides on the bodies.
mod map;
mod run;

pub use map::LatticeMap;
pub use run::{aero_steps, run_coupled, AeroFailure, Coupled, CouplingConfig, Scheme};
