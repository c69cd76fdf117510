//! Typed errors of the aerodynamic model.

use thiserror::Error;

/// Everything that can go wrong when configuring or running the UVLM.
///
/// Configuration faults name the offending field, its value and the allowed range;
/// run-time faults carry the simulation time at which they occurred.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AeroError {
    /// A configuration value lies outside its allowed range.
    #[error("invalid value for `{field}`: {value} (allowed: {allowed})")]
    InvalidField {
        /// Dotted path of the field, e.g. `surface.root_chord`.
        field: String,
        /// The rejected value, printed.
        value: String,
        /// The allowed range or set, in words.
        allowed: String,
    },
    /// The case text could not be parsed.
    #[error("could not parse the aero configuration: {message}")]
    Parse {
        /// Parser message (includes the location in the text).
        message: String,
    },
    /// An input array given to the step-driven solver has the wrong length.
    #[error("`{field}` has {found} entries, {expected} expected")]
    WrongLength {
        /// Name of the argument.
        field: String,
        /// Length required by the lattice.
        expected: usize,
        /// Length received.
        found: usize,
    },
    /// A non-finite number (NaN or infinity) was received or produced.
    #[error("non-finite value in `{field}` at t = {time} s")]
    NonFinite {
        /// Where the value was found.
        field: String,
        /// Simulation time, s.
        time: f64,
    },
    /// A wing or wake node reached or crossed the ground plane z = 0.
    #[error("{what} node {index} crossed the ground plane (z = {z} m) at t = {time} s")]
    GroundCrossing {
        /// `"wing"` or `"wake"`.
        what: &'static str,
        /// Index of the node in its array.
        index: usize,
        /// Its height above the ground, m (<= 0).
        z: f64,
        /// Simulation time, s.
        time: f64,
    },
    /// The influence matrix is singular (e.g. coincident panels) to working precision.
    #[error("singular influence matrix at t = {time} s (pivot ratio {pivot_ratio:e})")]
    SingularMatrix {
        /// Simulation time, s.
        time: f64,
        /// Smallest over largest absolute LU pivot.
        pivot_ratio: f64,
    },
    /// A lattice panel is degenerate (zero area or zero length edge).
    #[error("degenerate panel {panel} (area {area} m^2) at t = {time} s")]
    DegeneratePanel {
        /// Global panel index.
        panel: usize,
        /// Its area, m^2.
        area: f64,
        /// Simulation time, s.
        time: f64,
    },
    /// The linear model's steady reference is not where the solve settles (a lattice
    /// the discrete steady state cannot be found for).
    #[error("the steady reference does not hold: panel {panel}'s circulation {found} m^2/s against {expected} m^2/s")]
    NotSteady {
        /// Panel index.
        panel: usize,
        /// The solve's circulation there.
        found: f64,
        /// The reference's.
        expected: f64,
    },
    /// Time must increase from step to step by the solver's time step.
    #[error("step time {time} s does not follow the previous step {previous} s by dt = {dt} s")]
    TimeOrder {
        /// The time received, s.
        time: f64,
        /// The previous step's time, s.
        previous: f64,
        /// The solver's fixed time step, s.
        dt: f64,
    },
}

impl AeroError {
    /// Shorthand for [`AeroError::InvalidField`].
    pub fn invalid(field: &str, value: impl std::fmt::Display, allowed: &str) -> Self {
        AeroError::InvalidField {
            field: field.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }
}
