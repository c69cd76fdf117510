//! Unsteady vortex-lattice aerodynamics for wingdyn.
