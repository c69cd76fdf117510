//! wingdyn: time-domain simulation of flexible aircraft wings.
#![warn(missing_docs)]

pub use wingdyn_rk as rk;
pub use wingdyn_solver as solver;
