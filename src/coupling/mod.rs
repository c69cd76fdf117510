//! Aeroelastic coupling: the vortex lattice rides on the bodies ([`LatticeMap`]),
//! the options of the coupled step ([`CouplingConfig`]), the accelerators of strong
//! coupling and the guard that watches the interface residual; the step itself is a
//! strategy of the run loop (`run::coupled`).
mod accelerate;
mod config;
mod guard;
mod map;

pub use accelerate::{Aitken, Iqn};
pub use config::{aero_steps, Accelerator, CouplingConfig, Scheme};
pub use guard::{Guard, Nyquist};
pub use map::{LatticeMap, SurfaceBodies};
