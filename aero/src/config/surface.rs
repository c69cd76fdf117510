//! The lifting surface's table: planform (chord, span, sweep, dihedral, twist,
//! incidence, camber) and lattice (panel counts, spacing, symmetry).

use serde::{Deserialize, Serialize};

use crate::table::interp;

/// Spanwise chord distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ChordConfig {
    /// Linear taper from the root chord to the tip chord (m).
    Linear {
        /// Root chord, m (> 0).
        root: f64,
        /// Tip chord, m (> 0).
        tip: f64,
    },
    /// Table of chord against eta = |y| / (b/2), linearly interpolated.
    Table {
        /// Spanwise stations eta in [0, 1], strictly increasing, first 0 and last 1.
        eta: Vec<f64>,
        /// Chord at each station, m (> 0).
        chord: Vec<f64>,
    },
}

impl Default for ChordConfig {
    fn default() -> Self {
        ChordConfig::Linear {
            root: 1.0,
            tip: 1.0,
        }
    }
}

/// Mean-surface shape of the sections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CamberConfig {
    /// Flat plate.
    #[default]
    Flat,
    /// NACA 4-digit mean line, e.g. 2412: `max_camber = 0.02`, `position = 0.4`.
    Naca4 {
        /// Maximum camber as a fraction of chord, in [0, 0.1].
        max_camber: f64,
        /// Chordwise position of the maximum camber as a fraction of chord, in (0, 1).
        position: f64,
    },
}

/// Distribution of the lattice lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Spacing {
    /// Equal intervals.
    #[default]
    Uniform,
    /// Cosine clustering at both ends (chordwise: leading and trailing edge; spanwise: tips).
    Cosine,
}

/// Planform and lattice of the lifting surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SurfaceConfig {
    /// Chord distribution. Default linear 1 m to 1 m.
    pub chord: ChordConfig,
    /// Full span b tip to tip, m (> 0). Default 4.
    pub span: f64,
    /// Leading-edge sweep, degrees, in (-60, 60). Default 0.
    pub sweep_deg: f64,
    /// Dihedral, degrees, in (-30, 30). Default 0.
    pub dihedral_deg: f64,
    /// Geometric twist at the tip (linear from 0 at the root), degrees, nose up positive,
    /// in (-20, 20). Default 0.
    pub twist_tip_deg: f64,
    /// Incidence (geometric angle of attack), degrees, nose up positive, in (-30, 30). Default 0.
    pub incidence_deg: f64,
    /// Chordwise position of the spanwise pitch axis (incidence, twist, pitch motion) as
    /// a fraction of the local chord, in [0, 1]. Default 0.25.
    pub pitch_axis: f64,
    /// Position of the root leading edge before rotation, m. Default [0, 0, 0].
    pub origin: [f64; 3],
    /// Mean-surface shape. Default flat.
    pub camber: CamberConfig,
    /// Chordwise panels, >= 1. Default 4.
    pub nc: usize,
    /// Spanwise panels (of the modelled part), >= 1. Default 16.
    pub ns: usize,
    /// Chordwise spacing. Default uniform.
    pub chord_spacing: Spacing,
    /// Spanwise spacing. Default uniform.
    pub span_spacing: Spacing,
    /// Model only the right half (y >= 0) with a mirror image across y = 0. Default false.
    pub symmetry: bool,
}

impl Default for SurfaceConfig {
    fn default() -> Self {
        SurfaceConfig {
            chord: ChordConfig::default(),
            span: 4.0,
            sweep_deg: 0.0,
            dihedral_deg: 0.0,
            twist_tip_deg: 0.0,
            incidence_deg: 0.0,
            pitch_axis: 0.25,
            origin: [0.0; 3],
            camber: CamberConfig::Flat,
            nc: 4,
            ns: 16,
            chord_spacing: Spacing::Uniform,
            span_spacing: Spacing::Uniform,
            symmetry: false,
        }
    }
}

/// Chord at eta = |y| / (b/2) in [0, 1], m.
pub fn chord_at(chord: &ChordConfig, eta: f64) -> f64 {
    match chord {
        ChordConfig::Linear { root, tip } => root + (tip - root) * eta,
        ChordConfig::Table { eta: e, chord: c } => interp(e, c, eta),
    }
}
