//! The wake model (prescribed or free, truncation, freezing, shedding position) and
//! the vortex core applied to every segment.

use serde::{Deserialize, Serialize};

/// Wake model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum WakeConfig {
    /// Wake nodes convect with the free stream only.
    Prescribed {
        /// Keep at most this many wake rows (oldest dropped), >= 1. Default unlimited.
        #[serde(default)]
        max_rows: Option<usize>,
        /// Newest wake line placed at this fraction of the trailing edge's travel in the
        /// step, in [0, 1]. Default 0.25 (Katz & Plotkin 13.12 suggest 0.2-0.3).
        #[serde(default = "default_shed_fraction")]
        shed_fraction: f64,
    },
    /// Every wake node moves with the local velocity (Adams-Bashforth 2).
    Free {
        /// Keep at most this many wake rows, >= 1. Default unlimited.
        #[serde(default)]
        max_rows: Option<usize>,
        /// Rows older than this many steps convect with the free stream only (frozen far
        /// wake), >= 1. Default: never frozen.
        #[serde(default)]
        freeze_after: Option<usize>,
        /// See the prescribed variant. Default 0.25.
        #[serde(default = "default_shed_fraction")]
        shed_fraction: f64,
    },
}

fn default_shed_fraction() -> f64 {
    0.25
}

impl Default for WakeConfig {
    fn default() -> Self {
        WakeConfig::Free {
            max_rows: None,
            freeze_after: None,
            shed_fraction: 0.25,
        }
    }
}

impl WakeConfig {
    /// Maximum number of wake rows kept.
    pub fn max_rows(&self) -> Option<usize> {
        match self {
            WakeConfig::Prescribed { max_rows, .. } | WakeConfig::Free { max_rows, .. } => {
                *max_rows
            }
        }
    }
    /// Fraction of the trailing edge's travel at which the newest wake line sits.
    pub fn shed_fraction(&self) -> f64 {
        match self {
            WakeConfig::Prescribed { shed_fraction, .. }
            | WakeConfig::Free { shed_fraction, .. } => *shed_fraction,
        }
    }
    /// True for the free wake.
    pub fn is_free(&self) -> bool {
        matches!(self, WakeConfig::Free { .. })
    }
    /// Age in steps beyond which free-wake rows convect with the free stream only.
    pub fn freeze_after(&self) -> Option<usize> {
        match self {
            WakeConfig::Free { freeze_after, .. } => *freeze_after,
            WakeConfig::Prescribed { .. } => None,
        }
    }
}

/// Vortex core model (applied to every segment: wing, wake and images).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CoreConfig {
    /// Vatistas n = 2: v = Gamma h / (2 pi sqrt(r_c^4 + h^4)).
    Vatistas {
        /// Core radius r_c, m (> 0).
        radius: f64,
    },
    /// Lamb-Oseen: v = Gamma / (2 pi h) (1 - exp(-1.25643 h^2 / r_c^2)).
    LambOseen {
        /// Core radius r_c, m (> 0).
        radius: f64,
    },
    /// Rankine-type cut-off: no induced velocity within distance r_c of the segment line.
    CutOff {
        /// Cut-off radius r_c, m (> 0).
        radius: f64,
    },
}

impl Default for CoreConfig {
    fn default() -> Self {
        CoreConfig::Vatistas { radius: 0.02 }
    }
}

impl CoreConfig {
    /// The core radius, m.
    pub fn radius(&self) -> f64 {
        match *self {
            CoreConfig::Vatistas { radius }
            | CoreConfig::LambOseen { radius }
            | CoreConfig::CutOff { radius } => radius,
        }
    }
}
