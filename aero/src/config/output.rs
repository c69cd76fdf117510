//! Reference quantities of the coefficients and moments, and what a run records.

use serde::{Deserialize, Serialize};

/// Reference quantities.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct LoadsConfig {
    /// Moment reference point, m. Default: the root pitch-axis point.
    pub moment_ref: Option<[f64; 3]>,
    /// Reference area, m^2 (> 0). Default: the planform area of the full wing.
    pub ref_area: Option<f64>,
    /// Reference chord, m (> 0). Default: the mean geometric chord S / b.
    pub ref_chord: Option<f64>,
}

/// What `run_prescribed` records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Keep a wake snapshot every this many steps (0: only the final wake). Default 1.
    pub wake_every: usize,
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig { wake_every: 1 }
    }
}
