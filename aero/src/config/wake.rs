//! The wake model (prescribed or free, truncation, freezing, shedding position), the
//! vortex core applied to every segment, and how the wake's induced velocities are
//! summed.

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
        /// Core radius r_c, m, in (0, the smallest panel edge]. Default
        /// [`CoreConfig::PANEL_FRACTION`] of the smallest panel edge.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        radius: Option<f64>,
    },
    /// Lamb-Oseen: v = Gamma / (2 pi h) (1 - exp(-1.25643 h^2 / r_c^2)).
    LambOseen {
        /// Core radius r_c, m, as for `vatistas`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        radius: Option<f64>,
    },
    /// Rankine-type cut-off: no induced velocity within distance r_c of the segment line.
    CutOff {
        /// Cut-off radius r_c, m, as for `vatistas`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        radius: Option<f64>,
    },
}

impl Default for CoreConfig {
    fn default() -> Self {
        CoreConfig::Vatistas { radius: None }
    }
}

impl CoreConfig {
    /// The default core radius as a fraction of the lattice's smallest panel edge: it
    /// scales with the case (a wing ten times smaller gets a core ten times smaller)
    /// and with the mesh, and at the half-edge distance of a collocation point from
    /// its ring's segments changes a Vatistas segment's velocity by 0.08 %.
    pub const PANEL_FRACTION: f64 = 0.1;

    /// The core radius given (m), if any.
    pub fn radius(&self) -> Option<f64> {
        match *self {
            CoreConfig::Vatistas { radius }
            | CoreConfig::LambOseen { radius }
            | CoreConfig::CutOff { radius } => radius,
        }
    }

    /// The core radius given, else [`Self::PANEL_FRACTION`] of `panel` (m, the
    /// smallest panel edge).
    pub fn radius_for(&self, panel: f64) -> f64 {
        self.radius().unwrap_or(Self::PANEL_FRACTION * panel)
    }

    /// The same model with the radius `radius`.
    pub fn with_radius(self, radius: f64) -> Self {
        let radius = Some(radius);
        match self {
            CoreConfig::Vatistas { .. } => CoreConfig::Vatistas { radius },
            CoreConfig::LambOseen { .. } => CoreConfig::LambOseen { radius },
            CoreConfig::CutOff { .. } => CoreConfig::CutOff { radius },
        }
    }
}

/// How the wake's induced velocities (on the wake nodes and on the wing) are summed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum SummationConfig {
    /// Every vortex segment at every point (cost N^2 per step).
    Direct {},
    /// Treecode: far clusters by their multipole (Taylor) expansion (cost N log N).
    Tree {
        /// Relative 2-norm error of the velocities at the wake nodes against the direct
        /// sum, in [`SummationConfig::TOLERANCE_RANGE`]; the wake's velocities on the wing are summed
        /// [`SummationConfig::WASH_FACTOR`] times tighter (direct below the range).
        /// Default [`SummationConfig::DEFAULT_TOLERANCE`].
        #[serde(default = "default_tolerance")]
        tolerance: f64,
    },
}

fn default_tolerance() -> f64 {
    SummationConfig::DEFAULT_TOLERANCE
}

impl SummationConfig {
    /// The treecode's default tolerance.
    pub const DEFAULT_TOLERANCE: f64 = 1e-3;
    /// How much tighter than the wake's convection the wash on the wing is summed.
    pub const WASH_FACTOR: f64 = 100.0;
    /// Smallest and largest tolerance of the treecode. Below 1e-6 the far field's
    /// neglect of the vortex core (relative (r_c / distance)^4) is no longer
    /// negligible.
    pub const TOLERANCE_RANGE: (f64, f64) = (1e-6, 1e-2);
}

impl Default for SummationConfig {
    fn default() -> Self {
        SummationConfig::Tree {
            tolerance: SummationConfig::DEFAULT_TOLERANCE,
        }
    }
}
