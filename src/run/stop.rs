//! Why a run ended: the run loop returns it, the output file records it (`status`
//! and `stop_reason`) and the command line maps it to an exit code.
use super::{RunError, Summary};

/// Why a run ended.
#[derive(Debug)]
pub enum StopReason {
    /// The run reached its end time.
    Completed {
        /// End time (s).
        t_end: f64,
    },
    /// An interrupt (SIGINT) stopped the run after the step that ended at `t`.
    Interrupted {
        /// Last time completed (s).
        t: f64,
    },
    /// The run failed after reaching `t`.
    Failed {
        /// Last time completed (s).
        t: f64,
        /// What failed.
        error: RunError,
    },
}

impl StopReason {
    /// `completed`, `interrupted` or `failed`: the file's `status` attribute.
    pub fn status(&self) -> &'static str {
        match self {
            Self::Completed { .. } => "completed",
            Self::Interrupted { .. } => "interrupted",
            Self::Failed { .. } => "failed",
        }
    }

    /// One line for the file's `stop_reason` attribute and the command line.
    pub fn describe(&self) -> String {
        match self {
            Self::Completed { t_end } => format!("reached t_end = {t_end}"),
            Self::Interrupted { t } => format!("interrupted (SIGINT or SIGTERM) at t = {t}"),
            Self::Failed { error, .. } => error.to_string(),
        }
    }

    /// The process exit code of a command whose run ended so: 0, 130 (as a shell
    /// reports SIGINT) or 1.
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::Completed { .. } => 0,
            Self::Interrupted { .. } => 130,
            Self::Failed { .. } => 1,
        }
    }

    /// The time the run reached (s).
    pub fn time(&self) -> f64 {
        match self {
            Self::Completed { t_end } => *t_end,
            Self::Interrupted { t } | Self::Failed { t, .. } => *t,
        }
    }

    /// Whether the run reached its end.
    pub fn completed(&self) -> bool {
        matches!(self, Self::Completed { .. })
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.describe())
    }
}

/// A run's end: why it stopped, and what it did until then.
#[derive(Debug)]
pub struct Ended {
    /// Why it stopped.
    pub stop: StopReason,
    /// Statistics, records and wall time up to the stop.
    pub summary: Summary,
}

impl Ended {
    /// A run that failed before its first step (at t = 0): nothing was recorded.
    pub fn failed_at_start(error: RunError) -> Self {
        Self {
            stop: StopReason::Failed { t: 0.0, error },
            summary: Summary::default(),
        }
    }

    /// A run interrupted before its first step (in the spin-up): nothing recorded.
    pub fn interrupted_at_start(start: std::time::Instant) -> Self {
        Self {
            stop: StopReason::Interrupted { t: 0.0 },
            summary: Summary {
                wall: start.elapsed().as_secs_f64(),
                ..Summary::default()
            },
        }
    }

    /// The summary of a completed run, or why it stopped early.
    pub fn into_result(self) -> Result<Summary, StopReason> {
        match self.stop {
            StopReason::Completed { .. } => Ok(self.summary),
            stop => Err(stop),
        }
    }
}
