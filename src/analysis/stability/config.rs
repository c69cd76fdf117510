//! The `[stability]` table of a coupled case: what `wingdyn stability` sweeps when
//! its flags do not say (speeds, densities, heights above the ground, modes, wake
//! rows), resolved and checked once.
use serde::{Deserialize, Serialize};

use super::parse_speeds;
use crate::model::ModelError;

/// Speeds: a `"FIRST:LAST:STEP"` range or a list (m/s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SpeedList {
    /// `"FIRST:LAST:STEP"`.
    Range(String),
    /// Speeds, increasing.
    List(Vec<f64>),
}

/// A height above the ground (m), or `"free"` for free air.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Height {
    /// Metres above the ground plane.
    Above(f64),
    /// `"free"`.
    Named(String),
}

/// The `[stability]` table (every field optional; the command's flags override).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilityConfig {
    /// Speeds of the sweep.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speeds: Option<SpeedList>,
    /// Densities (kg/m^3): one sweep each.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub densities: Option<Vec<f64>>,
    /// Heights above the ground: one sweep each (`[wing]` cases).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heights: Option<Vec<Height>>,
    /// Structural modes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modes: Option<usize>,
    /// Wake rows of the linear model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wake_rows: Option<usize>,
}

/// Where one sweep flies: as the case is written, in free air, or at a height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Place {
    /// The case as written.
    AsWritten,
    /// Without the ground plane.
    FreeAir,
    /// At this height above the ground (m).
    Height(f64),
}

impl Place {
    /// "as written", "free air" or "h = H m".
    pub fn label(self) -> String {
        match self {
            Place::AsWritten => "as written".into(),
            Place::FreeAir => "free air".into(),
            Place::Height(h) => format!("h = {h} m"),
        }
    }
}

impl StabilityConfig {
    /// The speeds (None where the table gives none).
    pub fn speeds(&self) -> Result<Option<Vec<f64>>, ModelError> {
        let speeds = match &self.speeds {
            None => return Ok(None),
            Some(SpeedList::Range(s)) => parse_speeds(s),
            Some(SpeedList::List(v)) => {
                parse_speeds(&v.iter().map(f64::to_string).collect::<Vec<_>>().join(","))
            }
        };
        speeds
            .map(Some)
            .map_err(|e| rename(e, "--speed", "stability.speeds"))
    }

    /// The places (as written where the table gives none).
    pub fn places(&self) -> Result<Vec<Place>, ModelError> {
        match &self.heights {
            None => Ok(vec![Place::AsWritten]),
            Some(v) => places(v, "stability.heights"),
        }
    }

    /// The densities (None where the table gives none).
    pub fn densities(&self) -> Result<Option<Vec<f64>>, ModelError> {
        match &self.densities {
            None => Ok(None),
            Some(v) => densities(v, "stability.densities").map(Some),
        }
    }

    /// Check every field (the modes against the structure's `dof`).
    pub fn validate(&self, dof: usize) -> Result<(), ModelError> {
        self.speeds()?;
        self.places()?;
        self.densities()?;
        if let Some(m) = self.modes {
            if m == 0 || m > dof {
                return Err(ModelError::invalid(
                    "stability.modes",
                    m,
                    format!("1 ..= {dof} (the structure's degrees of freedom)"),
                ));
            }
        }
        if self.wake_rows == Some(0) {
            return Err(ModelError::invalid("stability.wake_rows", 0, ">= 1"));
        }
        Ok(())
    }
}

fn places(heights: &[Height], field: &str) -> Result<Vec<Place>, ModelError> {
    let allowed = "heights > 0 m or \"free\"";
    if heights.is_empty() {
        return Err(ModelError::invalid(field, "an empty list", allowed));
    }
    heights
        .iter()
        .map(|h| match h {
            Height::Above(x) if x.is_finite() && *x > 0.0 => Ok(Place::Height(*x)),
            Height::Named(s) if s == "free" => Ok(Place::FreeAir),
            Height::Above(x) => Err(ModelError::invalid(field, x, allowed)),
            Height::Named(s) => Err(ModelError::invalid(field, format!("\"{s}\""), allowed)),
        })
        .collect()
}

fn densities(v: &[f64], field: &str) -> Result<Vec<f64>, ModelError> {
    let allowed = "densities > 0 kg/m^3";
    if v.is_empty() {
        return Err(ModelError::invalid(field, "an empty list", allowed));
    }
    match v.iter().find(|d| !(d.is_finite() && **d > 0.0)) {
        Some(d) => Err(ModelError::invalid(field, d, allowed)),
        None => Ok(v.to_vec()),
    }
}

/// Comma-separated items of a flag, each a number or a word.
fn items(spec: &str) -> Vec<Height> {
    spec.split(',')
        .map(|s| match s.trim().parse::<f64>() {
            Ok(x) => Height::Above(x),
            Err(_) => Height::Named(s.trim().to_string()),
        })
        .collect()
}

/// The places of `--height H1,H2,...` (metres, or "free").
pub fn parse_heights(spec: &str) -> Result<Vec<Place>, ModelError> {
    places(&items(spec), "--height")
}

/// The densities of `--density RHO1,RHO2,...` (kg/m^3).
pub fn parse_densities(spec: &str) -> Result<Vec<f64>, ModelError> {
    let v: Vec<f64> = items(spec)
        .into_iter()
        .map(|h| match h {
            Height::Above(x) => Ok(x),
            Height::Named(s) => Err(ModelError::invalid("--density", s, "densities > 0 kg/m^3")),
        })
        .collect::<Result<_, _>>()?;
    densities(&v, "--density")
}

/// The same error under the case file's field name.
fn rename(e: ModelError, from: &str, to: &str) -> ModelError {
    match e {
        ModelError::Invalid {
            field,
            value,
            allowed,
        } if field == from => ModelError::Invalid {
            field: to.into(),
            value,
            allowed: allowed.replace(from, to),
        },
        other => other,
    }
}
