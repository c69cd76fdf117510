//! The sweep folder (docs/sweeps.md, "The folder"):
//!
//! ```text
//! DIR/case.toml           the base case, as given
//! DIR/sweep.toml          the manifest: parameters, options, every point's values
//! DIR/points/007.toml     point 7's whole case (runs by itself with `wingdyn run`)
//! DIR/points/007.h5       its run file (written as 007.h5.partial, renamed at the end)
//! DIR/points/007.log      what its run printed
//! DIR/sweep.h5            the merged file
//! DIR/slurm/              the job-array scripts (`--slurm`)
//! ```
//!
//! A folder holds one sweep: preparing the same sweep again resumes it (points whose
//! files are complete are kept), another sweep is refused.
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use toml::Value;

use super::points::{point_case, PointCase};
use super::spec::{combine, Parameter, ParameterConfig, SweepConfig, MAX_POINTS};
use super::SweepError;

/// The manifest, `DIR/sweep.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The base case's path as given.
    pub case: String,
    /// The base case's name.
    pub name: String,
    /// The options and the parameters with their resolved values.
    pub sweep: SweepConfig,
    /// Each point's values, in point order.
    #[serde(rename = "point")]
    pub points: Vec<PointEntry>,
}

/// One point of the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointEntry {
    /// `path = value, ...`.
    pub label: String,
    /// One value per parameter.
    pub values: Vec<Value>,
    /// The point's end time (s).
    pub t_end: f64,
}

/// What state a point's run is in, from its files.
#[derive(Debug, Clone, PartialEq)]
pub enum PointState {
    /// Not run yet.
    Pending,
    /// Its file is complete: `status = completed`.
    Completed,
    /// Its run ended with an error (the stop reason).
    Failed(String),
    /// Its run was interrupted (SIGINT, SIGTERM).
    Interrupted,
    /// A `.partial` file is left: the run was killed, or is running now.
    Partial,
    /// Its file cannot be read (the reason).
    Unreadable(String),
}

impl PointState {
    /// The word `/sweep/status` records.
    pub fn word(&self) -> &'static str {
        match self {
            Self::Pending => "pending",
            Self::Completed => "completed",
            Self::Failed(_) => "failed",
            Self::Interrupted => "interrupted",
            Self::Partial => "running or killed",
            Self::Unreadable(_) => "unreadable",
        }
    }
}

/// An open sweep folder.
#[derive(Debug, Clone)]
pub struct SweepFolder {
    /// The folder.
    pub dir: PathBuf,
    /// Its manifest.
    pub manifest: Manifest,
}

/// What a new sweep is made of.
pub struct SweepInput<'a> {
    /// The base case's path as given, and its text.
    pub case_path: &'a str,
    /// Its text.
    pub case_text: &'a str,
    /// `--set` parameters (replacing the case's `[[sweep.parameter]]` when given).
    pub parameters: Vec<Parameter>,
    /// `--zip`.
    pub zip: bool,
    /// `--force`: more than [`MAX_POINTS`] points.
    pub many: bool,
}

impl SweepFolder {
    /// Resolve and validate every point of the sweep, then write the folder (or
    /// check that `dir` holds this same sweep, to resume it).
    pub fn prepare(dir: &Path, input: &SweepInput) -> Result<(Self, Vec<PointCase>), SweepError> {
        let base: toml::Table = input.case_text.parse().map_err(|e: toml::de::Error| {
            SweepError::folder(Path::new(input.case_path), e.message())
        })?;
        let mut config = case_sweep_table(&base)?;
        let params = if input.parameters.is_empty() {
            config
                .parameters
                .iter()
                .map(Parameter::from_config)
                .collect::<Result<Vec<_>, _>>()?
        } else {
            input.parameters.clone()
        };
        config.zip |= input.zip;
        config.parameters = params
            .iter()
            .map(|p| ParameterConfig {
                path: p.path.clone(),
                values: Value::Array(p.values.clone()),
            })
            .collect();
        let combos = combine(&params, config.zip)?;
        if combos.len() > MAX_POINTS && !input.many {
            return Err(SweepError::parameter(
                "sweep",
                format!("{} points", combos.len()),
                format!("at most {MAX_POINTS} without --force"),
            ));
        }
        let name = match base.get("name").and_then(Value::as_str) {
            Some(n) if !n.is_empty() => n.to_string(),
            _ => Path::new(input.case_path)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
        };
        // Each point's plan is built to validate it, on every core; the first
        // invalid point in point order is the one reported.
        let built: Vec<Result<PointCase, SweepError>> = combos
            .par_iter()
            .map(|v| point_case(&base, &params, v, &config, &name))
            .collect();
        let cases = built.into_iter().collect::<Result<Vec<_>, _>>()?;
        let manifest = Manifest {
            case: input.case_path.to_string(),
            name,
            sweep: config,
            points: cases
                .iter()
                .zip(&combos)
                .map(|(c, v)| PointEntry {
                    label: c.label.clone(),
                    values: v.clone(),
                    t_end: c.t_end,
                })
                .collect(),
        };
        let folder = Self {
            dir: dir.to_path_buf(),
            manifest,
        };
        folder.write(input.case_text, &cases)?;
        Ok((folder, cases))
    }

    /// Open the sweep in `dir`.
    pub fn open(dir: &Path) -> Result<Self, SweepError> {
        let path = dir.join("sweep.toml");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            SweepError::folder(dir, format!("holds no sweep ({}: {e})", path.display()))
        })?;
        let manifest = toml::from_str(&text)
            .map_err(|e: toml::de::Error| SweepError::folder(&path, e.message()))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            manifest,
        })
    }

    fn write(&self, case_text: &str, cases: &[PointCase]) -> Result<(), SweepError> {
        let manifest_path = self.dir.join("sweep.toml");
        let text =
            toml::to_string(&self.manifest).map_err(|e| SweepError::folder(&manifest_path, e))?;
        let header = "# The manifest of a wingdyn sweep (docs/sweeps.md). Written by `wingdyn \
                      sweep`; rerunning the same sweep resumes it.\n";
        let text = format!("{header}{text}");
        if manifest_path.exists() {
            let old = Self::open(&self.dir)?;
            let same_case =
                std::fs::read_to_string(self.dir.join("case.toml")).is_ok_and(|t| t == case_text);
            if old.manifest != self.manifest || !same_case {
                return Err(SweepError::folder(
                    &self.dir,
                    format!(
                        "holds another sweep (of {}, {} points): give another -o, or \
                         remove the folder",
                        old.manifest.case,
                        old.manifest.points.len()
                    ),
                ));
            }
        } else if std::fs::read_dir(&self.dir).is_ok_and(|mut d| d.next().is_some()) {
            return Err(SweepError::folder(
                &self.dir,
                "exists, is not empty and holds no sweep: give another -o",
            ));
        }
        let io = |p: &Path, e: std::io::Error| SweepError::folder(p, e);
        let points = self.dir.join("points");
        std::fs::create_dir_all(&points).map_err(|e| io(&points, e))?;
        let case_path = self.dir.join("case.toml");
        std::fs::write(&case_path, case_text).map_err(|e| io(&case_path, e))?;
        for (k, c) in cases.iter().enumerate() {
            let p = self.case_path(k);
            std::fs::write(&p, &c.text).map_err(|e| io(&p, e))?;
        }
        std::fs::write(&manifest_path, text).map_err(|e| io(&manifest_path, e))
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.manifest.points.len()
    }

    /// Whether the sweep has no points (never: a sweep needs one).
    pub fn is_empty(&self) -> bool {
        self.manifest.points.is_empty()
    }

    /// Digits of the point numbers in file names: three, more for larger sweeps.
    pub fn index_width(&self) -> usize {
        self.len().saturating_sub(1).to_string().len().max(3)
    }

    /// Point `k`'s file stem, `points/007`.
    fn stem(&self, k: usize) -> PathBuf {
        let width = self.index_width();
        self.dir.join("points").join(format!("{k:0width$}"))
    }

    /// Point `k`'s case file.
    pub fn case_path(&self, k: usize) -> PathBuf {
        self.stem(k).with_extension("toml")
    }

    /// Point `k`'s run file.
    pub fn file_path(&self, k: usize) -> PathBuf {
        self.stem(k).with_extension("h5")
    }

    /// Point `k`'s log.
    pub fn log_path(&self, k: usize) -> PathBuf {
        self.stem(k).with_extension("log")
    }

    /// The merged file.
    pub fn merged_path(&self) -> PathBuf {
        self.dir.join("sweep.h5")
    }

    /// What state point `k` is in.
    pub fn state(&self, k: usize) -> PointState {
        let file = self.file_path(k);
        if crate::io::partial::partial_path(&file).exists() {
            return PointState::Partial;
        }
        if !file.exists() {
            return PointState::Pending;
        }
        match super::merge::read_status(&file) {
            Ok((status, reason)) => match status.as_str() {
                "completed" => PointState::Completed,
                "interrupted" => PointState::Interrupted,
                "failed" => PointState::Failed(reason),
                other => PointState::Unreadable(format!("status {other:?}")),
            },
            Err(e) => PointState::Unreadable(e),
        }
    }

    /// Check that `k` names a point.
    pub fn check_point(&self, k: usize) -> Result<(), SweepError> {
        if k >= self.len() {
            return Err(SweepError::parameter(
                "--point",
                k,
                format!("0 to {} (the sweep's points)", self.len().saturating_sub(1)),
            ));
        }
        Ok(())
    }
}

/// The case's own `[sweep]` table (empty when it has none).
fn case_sweep_table(base: &toml::Table) -> Result<SweepConfig, SweepError> {
    match base.get("sweep") {
        None => Ok(SweepConfig::default()),
        Some(v) => v.clone().try_into().map_err(|e: toml::de::Error| {
            SweepError::parameter("[sweep]", e.message(), "docs/sweeps.md")
        }),
    }
}
