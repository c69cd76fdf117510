//! Aerodynamics-only cases: a rigid lifting surface on a prescribed motion, no
//! structure. The case file holds an `[aero]` table (docs/aero.md) and optionally
//! `name`, `description` and `[output]`.
use serde::{Deserialize, Serialize};
use wingdyn_aero::AeroConfig;

use super::OutputFileConfig;

/// An aerodynamics-only case.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroCase {
    /// Case name.
    #[serde(default)]
    pub name: String,
    /// Sources and assumptions.
    #[serde(default)]
    pub description: String,
    /// The UVLM configuration.
    pub aero: AeroConfig,
    /// What `wingdyn sweep` varies (docs/sweeps.md); read by the sweep, not by a run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<toml::Table>,
    /// Output file.
    #[serde(default)]
    pub output: OutputFileConfig,
}
