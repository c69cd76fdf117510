//! The case file and the plan built from it: the schema of each kind, the rule that
//! decides the kind, the command's overrides, validation (once, with the rules the
//! solvers use), the model and the initial state, and the [`Plan`] that holds them.
mod aero_only;
mod backend;
mod kind;
mod memory;
mod model;
mod overrides;
pub mod plan;
mod schema;
mod start;
mod validate;

pub use aero_only::AeroCase;
pub use backend::{BackendConfig, MethodJob, BACKEND_NAMES, DEFAULT_RK4_DT, DEFAULT_TOLERANCES};
pub use kind::{CaseFile, CaseKind};
pub use memory::{memory_estimate_mb, MemoryEstimate};
pub use model::model_builds;
pub use overrides::Overrides;
pub use plan::{CoupledAeroPlan, Plan, PlanKind, PrescribedPlan, StructurePlan};
pub use schema::{
    Case, Initial, MassConfig, OutputFileConfig, SolverConfig, StiffnessConfig, WingConfig,
};
pub use start::{initial_rates, initial_theta, Start};
pub use validate::aero_validations;

use crate::model::ModelError;

/// A case file that could not be used: nothing was run.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// Could not read the file.
    #[error("cannot read {path}: {source}")]
    Io {
        /// Path.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// TOML syntax or schema error (unknown field, wrong type, missing field).
    #[error("{0}")]
    Parse(String),
    /// A value outside its allowed range, or a model that cannot be built.
    #[error(transparent)]
    Model(#[from] ModelError),
}

impl Case {
    /// Parse a structural or coupled case from TOML text and validate it.
    pub fn from_toml(text: &str) -> Result<Self, CaseError> {
        match CaseFile::parse(text)? {
            CaseFile::Structure(case) => {
                case.validate()?;
                Ok(case)
            }
            CaseFile::Aerodynamic(_) => Err(CaseError::Parse(
                "an aerodynamics-only case ([aero] without [wing] or [system]) where a \
                 structural or coupled one was expected"
                    .into(),
            )),
        }
    }

    /// Read, parse and validate a structural or coupled case file.
    pub fn read(path: &str) -> Result<(Self, String), CaseError> {
        let text = std::fs::read_to_string(path).map_err(|source| CaseError::Io {
            path: path.into(),
            source,
        })?;
        Ok((Self::from_toml(&text)?, text))
    }
}
