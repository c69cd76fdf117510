//! Analyses over runs: the comparison of every formulation x backend pair on a case.
pub mod compare;
