//! Analyses over runs and models: the comparison of every formulation x backend pair
//! on a case, the identification of modal damping and frequency from time histories,
//! and the linear aeroelastic stability of a coupled case over speeds.
pub mod compare;
pub mod identify;
pub mod stability;
