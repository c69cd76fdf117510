//! The step-driven UVLM solver (Katz & Plotkin 13.12), with lattice nodes given from
//! outside at every step.
//!
//! Per step (PteraSoftware's order): move the lattice to the given nodes, rebuild the
//! influence matrix if the geometry changed (reuse its LU otherwise), compute the wake-
//! and gust-induced normal velocity, solve for the ring circulations, compute loads,
//! then shed the trailing-edge rings into the wake and convect the wake.
//!
//! Submodules, one stage each:
//! - `state`: [`UvlmSolver`] (wakes, previous circulations, caches), constructors,
//!   accessors and input checks;
//! - `settings`: [`SolverSettings`] and the work counters [`SolverStats`];
//! - `caches`: the LU of the influence matrix, the age cache and the wash type;
//! - `segments`: wing and wake vortex segments with their circulations;
//! - `influence`: the influence matrix, its factorization and when the LU is reused;
//! - `wash`: the wake's induced velocity on the wing (age-cached or direct);
//! - `step`: [`UvlmSolver::step`] and [`UvlmSolver::trial_step`] (circulations, loads);
//! - `convect`: shedding, wake convection and [`UvlmSolver::velocity_at`];
//! - `steady`: [`UvlmSolver::solve_steady`];
//! - `linear`: [`UvlmSolver::linearize`], the discrete-time linear model about a
//!   steady reference ([`LinearUvlm`]) and its modal transfer function ([`ModalAero`]).

mod caches;
mod convect;
mod influence;
mod linear;
mod segments;
mod settings;
mod state;
mod steady;
mod step;
mod wash;

pub use linear::{LinearState, LinearUvlm, ModalAero};
pub use settings::{SolverSettings, SolverStats};
pub use state::UvlmSolver;
