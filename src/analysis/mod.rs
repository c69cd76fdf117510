//! Analyses over the model and over runs: linear modes about the static
//! equilibrium, and the comparison of every formulation x backend pair on a case.
pub mod compare;
pub mod modes;
