//! Aeroelastic coupling: the vortex lattice rides on the bodies.
mod map;

pub use map::LatticeMap;
