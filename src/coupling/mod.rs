//! Aeroelastic coupling: the vortex lattice rides on the bodies ([`LatticeMap`]),
//! and the options of the coupled step ([`CouplingConfig`]); the step itself is a
//! strategy of the run loop (`run::coupled`).
mod config;
mod map;

pub use config::{aero_steps, CouplingConfig, Scheme};
pub use map::LatticeMap;
