//! Time histories read back from an output file for `wingdyn identify`: channels
//! named `DATASET[:COLUMN]` (`modal/amplitudes:0`, `structure/joint_angles:1`,
//! `aero/lift`), each a column of a dataset with one row per entry of `/time`.
use std::path::{Path, PathBuf};

/// Why channels could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ChannelError {
    /// The file, or its `/time`, cannot be read.
    #[error("{path}: {msg}")]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        msg: String,
    },
    /// A channel that is not in the file, or not a time history.
    #[error("invalid channel {spec}: {msg}; allowed DATASET[:COLUMN] of a dataset with one row per time (e.g. modal/amplitudes:0, structure/joint_angles:1, aero/lift)")]
    Channel {
        /// The channel as given.
        spec: String,
        /// What went wrong.
        msg: String,
    },
}

/// Time and the channels' values at each time.
pub struct Channels {
    /// `/time` (s).
    pub time: Vec<f64>,
    /// Channel names, as `DATASET:COLUMN`.
    pub names: Vec<String>,
    /// One history per channel.
    pub values: Vec<Vec<f64>>,
}

/// Read `specs` from the output file at `path`; with no specs, every modal
/// amplitude (or, without `/modal`, every joint coordinate).
pub fn read_channels(path: &Path, specs: &[String]) -> Result<Channels, ChannelError> {
    let file_err = |msg: String| ChannelError::File {
        path: path.to_path_buf(),
        msg,
    };
    let f = hdf5::File::open(path).map_err(|e| file_err(e.to_string()))?;
    let time: Vec<f64> = f
        .dataset("time")
        .and_then(|d| d.read_raw())
        .map_err(|e| file_err(format!("no readable /time ({e})")))?;
    let specs: Vec<String> = if specs.is_empty() {
        default_specs(&f, time.len()).map_err(file_err)?
    } else {
        specs.to_vec()
    };
    let mut names = Vec::with_capacity(specs.len());
    let mut values = Vec::with_capacity(specs.len());
    for spec in &specs {
        let (name, col) = read_one(&f, spec, time.len())?;
        names.push(name);
        values.push(col);
    }
    Ok(Channels {
        time,
        names,
        values,
    })
}

fn default_specs(f: &hdf5::File, n: usize) -> Result<Vec<String>, String> {
    for name in ["modal/amplitudes", "structure/joint_angles"] {
        if let Ok(d) = f.dataset(name) {
            if let [rows, cols] = d.shape()[..] {
                if rows == n && cols > 0 {
                    return Ok((0..cols).map(|c| format!("{name}:{c}")).collect());
                }
            }
        }
    }
    Err("neither /modal/amplitudes nor /structure/joint_angles: name the channels".into())
}

fn read_one(f: &hdf5::File, spec: &str, n: usize) -> Result<(String, Vec<f64>), ChannelError> {
    let bad = |msg: String| ChannelError::Channel {
        spec: spec.to_string(),
        msg,
    };
    let (name, col) = match spec.rsplit_once(':') {
        Some((d, c)) => {
            let c: usize = c
                .parse()
                .map_err(|_| bad(format!("column `{c}` is not a whole number")))?;
            (d.trim_start_matches('/'), Some(c))
        }
        None => (spec.trim_start_matches('/'), None),
    };
    let d = f
        .dataset(name)
        .map_err(|_| bad(format!("no dataset /{name}")))?;
    let shape = d.shape();
    let raw: Vec<f64> = d
        .read_raw()
        .map_err(|e| bad(format!("/{name} is not numeric ({e})")))?;
    match (shape.as_slice(), col) {
        ([rows], None | Some(0)) if *rows == n => Ok((format!("{name}:0"), raw)),
        ([rows, cols], Some(c)) if *rows == n && c < *cols => Ok((
            format!("{name}:{c}"),
            (0..n).map(|r| raw[r * cols + c]).collect(),
        )),
        ([rows, cols], None) if *rows == n => Err(bad(format!(
            "/{name} has {cols} columns: give one, 0 ..= {}",
            cols.saturating_sub(1)
        ))),
        ([rows, cols], Some(c)) if *rows == n => {
            Err(bad(format!("column {c} of /{name}, which has {cols}")))
        }
        _ => Err(bad(format!(
            "/{name} has shape {shape:?}, not one row per time ({n})"
        ))),
    }
}
