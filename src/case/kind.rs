//! What a case file describes, decided from its tables by one rule (docs/cases.md,
//! "Case kinds"):
//!
//! | tables | kind |
//! | --- | --- |
//! | `[wing]` or `[system]`, no `[aero]` | structural |
//! | `[wing]` (or `[system]`) and `[aero]` | coupled |
//! | `[aero]` alone (with `name`, `description`, `[output]`) | aerodynamics-only |
//!
//! Every other combination is an error of its own that says which tables it found
//! and what each kind takes.
use super::{AeroCase, Case, CaseError};
use crate::model::ModelError;

/// The kind of a case file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CaseKind {
    /// A structure alone: `[wing]` or `[system]`.
    Structural,
    /// A structure loaded by the UVLM: `[wing]` and `[aero]`.
    Coupled,
    /// A rigid lifting surface on a prescribed motion: `[aero]` alone.
    Aerodynamic,
}

/// Tables that only a case with a structure takes.
const STRUCTURE_ONLY: [&str; 5] = ["solver", "motion", "initial", "gravity", "coupling"];

impl CaseKind {
    /// The kind of the case whose top-level tables are `table`.
    pub fn of(table: &toml::Table) -> Result<Self, CaseError> {
        let has = |k: &str| table.contains_key(k);
        let kind = match (has("wing"), has("system"), has("aero")) {
            (true, true, _) => {
                return Err(ModelError::invalid(
                    "wing / system",
                    "both",
                    "exactly one of [wing] (the chain generator) and [system] (general bodies \
                     and joints)",
                )
                .into())
            }
            (true, false, aero) | (false, true, aero) => {
                if aero {
                    Self::Coupled
                } else {
                    Self::Structural
                }
            }
            (false, false, true) => {
                let found: Vec<String> = STRUCTURE_ONLY
                    .iter()
                    .filter(|k| has(k))
                    .map(|k| format!("[{k}]"))
                    .collect();
                if !found.is_empty() {
                    return Err(ModelError::invalid(
                        "wing",
                        format!("missing (the file has [aero] and {})", found.join(", ")),
                        "a [wing] or [system] table for a coupled case (the lattice rides on \
                         its bodies); an aerodynamics-only case has only name, description, [aero] \
                         and [output]",
                    )
                    .into());
                }
                Self::Aerodynamic
            }
            (false, false, false) => {
                return Err(ModelError::invalid(
                    "wing / system / aero",
                    "none of them",
                    "[wing] or [system] for a structural case (with [aero] for a coupled \
                     one), or [aero] alone for an aerodynamics-only case",
                )
                .into())
            }
        };
        Ok(kind)
    }

    /// Name for messages.
    pub fn name(self) -> &'static str {
        match self {
            Self::Structural => "structural",
            Self::Coupled => "coupled",
            Self::Aerodynamic => "aerodynamics-only",
        }
    }
}

/// A case file parsed by the schema of its kind, not yet validated. One per command,
/// so the size of the structural variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum CaseFile {
    /// Structural or coupled.
    Structure(Case),
    /// Aerodynamics-only.
    Aerodynamic(AeroCase),
}

impl CaseFile {
    /// Decide the kind from the tables of `text`, then parse it with that kind's
    /// schema (unknown fields rejected).
    pub fn parse(text: &str) -> Result<Self, CaseError> {
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| CaseError::Parse(e.to_string()))?;
        let parse_err = |e: toml::de::Error| CaseError::Parse(e.to_string());
        let file = match CaseKind::of(&table)? {
            CaseKind::Structural | CaseKind::Coupled => {
                Self::Structure(toml::from_str(text).map_err(parse_err)?)
            }
            CaseKind::Aerodynamic => Self::Aerodynamic(toml::from_str(text).map_err(parse_err)?),
        };
        let read_back = match &file {
            Self::Structure(c) => toml::Table::try_from(c),
            Self::Aerodynamic(c) => toml::Table::try_from(c),
        };
        // A field the schema has no place for under the kind given (a unit kind
        // such as `static` or `ggl` takes none) is dropped by serde without a word;
        // what the parsed case does not write back was not read.
        if let Ok(back) = read_back {
            if let Some(path) = ignored_key(&table, &back, "") {
                return Err(ModelError::invalid(
                    path,
                    "given",
                    "only the fields of the kind given (docs/cases.md); this one would be ignored",
                )
                .into());
            }
        }
        Ok(file)
    }

    /// Read and parse a case file.
    pub fn read(path: &str) -> Result<(Self, String), CaseError> {
        let text = std::fs::read_to_string(path).map_err(|source| CaseError::Io {
            path: path.into(),
            source,
        })?;
        Ok((Self::parse(&text)?, text))
    }

    /// The case's kind.
    pub fn kind(&self) -> CaseKind {
        match self {
            Self::Structure(c) if c.aero.is_some() => CaseKind::Coupled,
            Self::Structure(_) => CaseKind::Structural,
            Self::Aerodynamic(_) => CaseKind::Aerodynamic,
        }
    }

    /// The case's name (empty if it gives none).
    pub fn name(&self) -> &str {
        match self {
            Self::Structure(c) => &c.name,
            Self::Aerodynamic(c) => &c.name,
        }
    }
}

/// The first key of `input` (dotted path under `at`) that `parsed` does not hold:
/// input the schema dropped. Empty arrays are skipped (the schema may leave out an
/// empty list when it writes the case back).
fn ignored_key(input: &toml::Table, parsed: &toml::Table, at: &str) -> Option<String> {
    use toml::Value;
    for (k, v) in input {
        let path = if at.is_empty() {
            k.clone()
        } else {
            format!("{at}.{k}")
        };
        match (v, parsed.get(k)) {
            (Value::Array(a), None) if a.is_empty() => {}
            (_, None) => return Some(path),
            (Value::Table(t), Some(Value::Table(p))) => {
                if let Some(found) = ignored_key(t, p, &path) {
                    return Some(found);
                }
            }
            (Value::Array(a), Some(Value::Array(p))) => {
                for (i, (x, y)) in a.iter().zip(p).enumerate() {
                    if let (Value::Table(t), Value::Table(q)) = (x, y) {
                        if let Some(found) = ignored_key(t, q, &format!("{path}[{i}]")) {
                            return Some(found);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}
