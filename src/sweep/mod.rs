//! Sweeps: one case run at many points of its parameters (docs/sweeps.md).
//!
//! * [`spec`]: the parameters (dotted paths, lists and ranges, product or zip);
//! * [`points`]: each point's case, with the quantities that follow a parameter
//!   recomputed, validated before anything runs;
//! * [`folder`]: the sweep folder (its manifest, the points' cases, files and logs)
//!   and what state each point is in, for resuming;
//! * [`local`]: the points run as child processes, as many at once as asked;
//! * [`merge`]: the per-point summaries and the merged file;
//! * [`slurm`]: the job-array scripts for a Slurm cluster.
pub mod folder;
pub mod local;
pub mod merge;
pub mod points;
pub mod slurm;
pub mod spec;

pub use folder::{PointState, SweepFolder};
pub use spec::{Parameter, SweepConfig, MAX_POINTS};

/// A sweep that cannot start or whose folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A parameter, its values or an option of the sweep.
    #[error("sweep parameter {name}: {value}; allowed: {allowed}")]
    Parameter {
        /// The parameter's dotted path (or the option).
        name: String,
        /// What was given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// One point's case is not valid: nothing was run.
    #[error("sweep point [{label}] is not a valid case, so nothing was run: {message}")]
    Point {
        /// The point's values.
        label: String,
        /// Why.
        message: String,
    },
    /// The sweep folder.
    #[error("sweep folder {path}: {message}")]
    Folder {
        /// The folder or a file in it.
        path: String,
        /// What is wrong.
        message: String,
    },
}

impl SweepError {
    /// A parameter error.
    pub fn parameter(
        name: impl std::fmt::Display,
        value: impl std::fmt::Display,
        allowed: impl std::fmt::Display,
    ) -> Self {
        Self::Parameter {
            name: name.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }

    /// A folder error.
    pub fn folder(path: &std::path::Path, message: impl std::fmt::Display) -> Self {
        Self::Folder {
            path: path.display().to_string(),
            message: message.to_string(),
        }
    }
}
