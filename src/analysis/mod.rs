//! Analyses over runs: the comparison of every formulation x backend pair on a case,
//! and the identification of modal damping and frequency from time histories.
pub mod compare;
pub mod identify;
