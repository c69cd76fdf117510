//! The free stream, the prescribed rigid motion and the time stepping.

use serde::{Deserialize, Serialize};

/// Free stream V_inf = (speed, 0, 0) in the ground-fixed frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlowConfig {
    /// Free-stream speed U, m/s (> 0). Default 10.
    pub speed: f64,
    /// Air density rho, kg/m^3 (> 0). Default 1.225.
    pub density: f64,
}

impl Default for FlowConfig {
    fn default() -> Self {
        FlowConfig {
            speed: 10.0,
            density: 1.225,
        }
    }
}

/// Prescribed rigid motion of the surface: heave h(t) along +z and pitch theta(t)
/// (nose up positive) about a spanwise axis through `pivot`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MotionConfig {
    /// No motion: steady translation through the air.
    #[default]
    Fixed,
    /// h = h0 sin(omega t), theta = theta0 sin(omega t + phase).
    Harmonic {
        /// Heave amplitude h0, m (>= 0, z positive up).
        #[serde(default)]
        heave_amplitude: f64,
        /// Pitch amplitude theta0, degrees, in [0, 30).
        #[serde(default)]
        pitch_amplitude_deg: f64,
        /// Phase of pitch ahead of heave, degrees.
        #[serde(default)]
        pitch_phase_deg: f64,
        /// Circular frequency omega, rad/s (> 0). Give this or `reduced_frequency`.
        #[serde(default)]
        omega: Option<f64>,
        /// Reduced frequency k = omega c_ref / (2 U) (> 0); omega = 2 U k / c_ref.
        #[serde(default)]
        reduced_frequency: Option<f64>,
        /// Pitch axis point, m. Default: the root pitch-axis point.
        #[serde(default)]
        pivot: Option<[f64; 3]>,
    },
    /// Tables of heave (m) and pitch (degrees) against time (s), linearly interpolated
    /// (held constant outside the table); the rates are the linearly interpolated
    /// central-difference slopes at the table times (continuous).
    Table {
        /// Times, s, strictly increasing, at least 2.
        time: Vec<f64>,
        /// Heave at each time, m.
        heave: Vec<f64>,
        /// Pitch at each time, degrees (empty: no pitch).
        #[serde(default)]
        pitch_deg: Vec<f64>,
        /// Pitch axis point, m. Default: the root pitch-axis point.
        #[serde(default)]
        pivot: Option<[f64; 3]>,
    },
}

/// Time stepping: a fixed step dt, and either a number of steps or an end time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct TimeConfig {
    /// Time step, s (> 0). Default (`None`): the smallest chordwise panel length at the
    /// root divided by U.
    pub dt: Option<f64>,
    /// Number of steps (>= 1). Give this or `t_end`; default 100 when neither is given.
    pub steps: Option<usize>,
    /// End time, s (> 0): steps = ceil(t_end / dt).
    pub t_end: Option<f64>,
}
