//! The merged file of a sweep (docs/sweeps.md, "The merged file"): the table of
//! points, their status, the per-point summaries loads engineers read an envelope
//! from, and external links to the points' own files for the full histories.
use std::path::Path;

use hdf5::types::VarLenUnicode;
use hdf5::{File, Group};
use ndarray::Array2;
use toml::Value;

use super::folder::{PointState, SweepFolder};
use super::spec::show;
use crate::io::writer::{set_num_attr, set_text_attr, text};

/// The summarized quantities: name in `/sweep/summary`, unit, and what it is.
pub const QUANTITIES: [(&str, &str, &str); 4] = [
    ("lift", "N", "/aero/lift: the whole wing's lift"),
    (
        "root_bending_moment",
        "N m",
        "/structure/joint_loads column 0 of a [wing] case: the root joint's bending moment",
    ),
    (
        "root_torsion",
        "N m",
        "/structure/joint_loads column 1 of a [wing] case: the root joint's torsion",
    ),
    (
        "tip_displacement",
        "m",
        "/structure/tip z minus its value at t = 0",
    ),
];

/// The largest and smallest value of one history, when they occur, and its first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremes {
    /// Largest value.
    pub max: f64,
    /// Its time (s).
    pub max_time: f64,
    /// Smallest value.
    pub min: f64,
    /// Its time (s).
    pub min_time: f64,
    /// The value at t = 0.
    pub start: f64,
}

impl Extremes {
    const MISSING: Self = Self {
        max: f64::NAN,
        max_time: f64::NAN,
        min: f64::NAN,
        min_time: f64::NAN,
        start: f64::NAN,
    };

    /// Of `values` at `times` (None when empty or not finite throughout).
    pub fn of(times: &[f64], values: &[f64]) -> Option<Self> {
        if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mut e = Self {
            max: values[0],
            max_time: times[0],
            min: values[0],
            min_time: times[0],
            start: values[0],
        };
        for (&t, &v) in times.iter().zip(values) {
            if v > e.max {
                (e.max, e.max_time) = (v, t);
            }
            if v < e.min {
                (e.min, e.min_time) = (v, t);
            }
        }
        Some(e)
    }
}

/// What a completed point's file gives the merged file.
#[derive(Debug, Clone, PartialEq)]
pub struct PointSummary {
    /// One per [`QUANTITIES`] entry (None where the run has no such history).
    pub quantities: Vec<Option<Extremes>>,
    /// Largest |modal amplitude| of each mode, and its time.
    pub modal_peaks: Vec<(f64, f64)>,
    /// The run's wall time (s).
    pub wall: f64,
}

fn open_read(path: &Path) -> hdf5::Result<File> {
    File::with_options()
        .with_fapl(|p| p.file_locking(false))
        .open(path)
}

/// A run file's root `status` and `stop_reason`.
pub fn read_status(path: &Path) -> Result<(String, String), String> {
    let read = || -> hdf5::Result<(String, String)> {
        let f = open_read(path)?;
        let text = |name: &str| -> hdf5::Result<String> {
            Ok(f.attr(name)?
                .read_scalar::<VarLenUnicode>()?
                .as_str()
                .to_string())
        };
        Ok((text("status")?, text("stop_reason").unwrap_or_default()))
    };
    read().map_err(|e| crate::io::writer::h5_message(&e))
}

/// The summary of the run file at `path`; `wing`: a `[wing]` case, whose first
/// joint is the root.
pub fn summarize(path: &Path, wing: bool) -> hdf5::Result<PointSummary> {
    let f = open_read(path)?;
    let times = f.dataset("time")?.read_raw::<f64>()?;
    let table = |name: &str| f.dataset(name).ok()?.read_2d::<f64>().ok();
    let column = |a: &Array2<f64>, col: usize| (col < a.ncols()).then(|| a.column(col).to_vec());
    let lift = f
        .dataset("aero/lift")
        .and_then(|d| d.read_raw::<f64>())
        .ok();
    let joint_loads = if wing {
        table("structure/joint_loads")
    } else {
        None
    };
    let root = |col| joint_loads.as_ref().and_then(|a| column(a, col));
    let tip = table("structure/tip").and_then(|a| column(&a, 2)).map(|z| {
        let z0 = z.first().copied().unwrap_or(0.0);
        z.iter().map(|v| v - z0).collect::<Vec<_>>()
    });
    let quantities = [lift, root(0), root(1), tip]
        .iter()
        .map(|h| h.as_ref().and_then(|v| Extremes::of(&times, v)))
        .collect();
    let modal_peaks = match f
        .dataset("modal/amplitudes")
        .and_then(|d| d.read_2d::<f64>())
    {
        Ok(a) => (0..a.ncols())
            .map(|m| {
                let c = a.column(m);
                let (k, peak) =
                    c.iter()
                        .map(|v| v.abs())
                        .enumerate()
                        .fold((0, f64::NAN), |best, (k, v)| {
                            // NaN never wins over a number; the first of equal peaks stays.
                            if best.1.is_nan() || v > best.1 {
                                (k, v)
                            } else {
                                best
                            }
                        });
                (peak, times.get(k).copied().unwrap_or(f64::NAN))
            })
            .collect(),
        Err(_) => Vec::new(),
    };
    let wall = f
        .dataset("diagnostics/wall_time")
        .and_then(|d| d.read_raw::<f64>())
        .ok()
        .and_then(|w| w.last().copied())
        .unwrap_or(f64::NAN);
    Ok(PointSummary {
        quantities,
        modal_peaks,
        wall,
    })
}

/// What the merge found: points by state.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MergeReport {
    /// Points whose run completed.
    pub completed: usize,
    /// The others: (point, its state's word, the reason if any).
    pub incomplete: Vec<(usize, String, String)>,
}

/// Write the merged file of the sweep in `folder` to `target` (through its
/// `.partial`, so a reader never sees half of it).
pub fn merge(
    folder: &SweepFolder,
    target: &Path,
) -> Result<MergeReport, crate::io::runfile::OutputError> {
    let states: Vec<PointState> = (0..folder.len()).map(|k| folder.state(k)).collect();
    let base = std::fs::read_to_string(folder.dir.join("case.toml")).unwrap_or_default();
    let wing = toml::from_str::<toml::Table>(&base).is_ok_and(|t| t.contains_key("wing"));
    let mut report = MergeReport::default();
    let summaries: Vec<Option<PointSummary>> = states
        .iter()
        .enumerate()
        .map(|(k, s)| match s {
            PointState::Completed => match summarize(&folder.file_path(k), wing) {
                Ok(sum) => {
                    report.completed += 1;
                    Some(sum)
                }
                Err(e) => {
                    report.incomplete.push((
                        k,
                        "unreadable".into(),
                        crate::io::writer::h5_message(&e),
                    ));
                    None
                }
            },
            other => {
                let reason = match other {
                    PointState::Failed(r) | PointState::Unreadable(r) => r.clone(),
                    _ => String::new(),
                };
                report.incomplete.push((k, other.word().into(), reason));
                None
            }
        })
        .collect();
    crate::io::partial::write_whole(target, true, |path| {
        write_merged(path, (folder, &base), &states, &summaries)
    })?;
    Ok(report)
}

fn strings(g: &Group, name: &str, values: impl Iterator<Item = String>) -> hdf5::Result<()> {
    let v: Vec<VarLenUnicode> = values.map(|s| text(&s)).collect::<hdf5::Result<_>>()?;
    g.new_dataset_builder().with_data(&v).create(name)?;
    Ok(())
}

fn numbers(g: &Group, name: &str, values: &[f64]) -> hdf5::Result<()> {
    g.new_dataset_builder().with_data(values).create(name)?;
    Ok(())
}

fn write_merged(
    path: &str,
    (folder, base): (&SweepFolder, &str),
    states: &[PointState],
    summaries: &[Option<PointSummary>],
) -> hdf5::Result<()> {
    let m = &folder.manifest;
    let file = crate::io::writer::create_file(path)?;
    let case = file.create_group("case")?;
    set_text_attr(&case, "toml", base)?;
    set_text_attr(&case, "name", &m.name)?;
    set_text_attr(&case, "wingdyn_version", env!("CARGO_PKG_VERSION"))?;
    let sweep = file.create_group("sweep")?;
    set_text_attr(&sweep, "case", &m.case)?;
    set_num_attr(&sweep, "points", m.points.len() as f64)?;
    let done = states
        .iter()
        .filter(|s| **s == PointState::Completed)
        .count();
    set_num_attr(&sweep, "completed", done as f64)?;
    set_text_attr(
        &sweep,
        "combination",
        if m.sweep.zip { "zip" } else { "product" },
    )?;
    let paths: Vec<&str> = m.sweep.parameters.iter().map(|p| p.path.as_str()).collect();
    set_text_attr(&sweep, "parameters", &paths.join(","))?;
    write_parameters(&sweep.create_group("parameters")?, folder)?;
    strings(&sweep, "label", m.points.iter().map(|p| p.label.clone()))?;
    strings(
        &sweep,
        "status",
        states.iter().map(|s| s.word().to_string()),
    )?;
    let reasons = (0..folder.len()).map(|k| match &states[k] {
        PointState::Failed(r) | PointState::Unreadable(r) => r.clone(),
        _ => String::new(),
    });
    strings(&sweep, "stop_reason", reasons)?;
    numbers(
        &sweep,
        "t_end",
        &m.points.iter().map(|p| p.t_end).collect::<Vec<_>>(),
    )?;
    write_summaries(&sweep.create_group("summary")?, summaries)?;
    let links = sweep.create_group("points")?;
    for k in 0..folder.len() {
        let file_path = folder.file_path(k);
        if file_path.exists() {
            let rel = file_path.strip_prefix(&folder.dir).unwrap_or(&file_path);
            let name = rel
                .file_stem()
                .map(|s| s.to_string_lossy())
                .unwrap_or_default();
            links.link_external(&rel.to_string_lossy(), "/", &name)?;
        }
    }
    file.flush()
}

/// One dataset per parameter, named by its path: numbers as f64, any other value
/// (`free`) as strings.
fn write_parameters(g: &Group, folder: &SweepFolder) -> hdf5::Result<()> {
    let m = &folder.manifest;
    for (i, p) in m.sweep.parameters.iter().enumerate() {
        let column: Vec<&Value> = m.points.iter().map(|pt| &pt.values[i]).collect();
        let nums: Option<Vec<f64>> = column
            .iter()
            .map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
            .collect();
        match nums {
            Some(n) => numbers(g, &p.path, &n)?,
            None => strings(g, &p.path, column.iter().map(|v| show(v)))?,
        }
    }
    set_text_attr(
        g,
        "order",
        &m.sweep
            .parameters
            .iter()
            .map(|p| p.path.clone())
            .collect::<Vec<_>>()
            .join(","),
    )
}

fn write_summaries(g: &Group, summaries: &[Option<PointSummary>]) -> hdf5::Result<()> {
    for (q, (name, unit, what)) in QUANTITIES.iter().enumerate() {
        let e: Vec<Extremes> = summaries
            .iter()
            .map(|s| {
                s.as_ref()
                    .and_then(|s| s.quantities[q])
                    .unwrap_or(Extremes::MISSING)
            })
            .collect();
        if e.iter().all(|x| x.max.is_nan()) {
            continue;
        }
        let qg = g.create_group(name)?;
        set_text_attr(&qg, "unit", unit)?;
        set_text_attr(&qg, "source", what)?;
        type Field = fn(&Extremes) -> f64;
        let fields: [(&str, Field); 5] = [
            ("max", |x| x.max),
            ("max_time", |x| x.max_time),
            ("min", |x| x.min),
            ("min_time", |x| x.min_time),
            ("start", |x| x.start),
        ];
        for (field, f) in fields {
            numbers(&qg, field, &e.iter().map(f).collect::<Vec<_>>())?;
        }
    }
    let modes = summaries
        .iter()
        .flatten()
        .map(|s| s.modal_peaks.len())
        .max()
        .unwrap_or(0);
    if modes > 0 {
        let n = summaries.len();
        let mut peak = Array2::from_elem((n, modes), f64::NAN);
        let mut time = Array2::from_elem((n, modes), f64::NAN);
        for (k, s) in summaries.iter().enumerate() {
            for (m, (p, t)) in s.iter().flat_map(|s| s.modal_peaks.iter()).enumerate() {
                peak[[k, m]] = *p;
                time[[k, m]] = *t;
            }
        }
        g.new_dataset_builder()
            .with_data(&peak)
            .create("modal_peak")?;
        g.new_dataset_builder()
            .with_data(&time)
            .create("modal_peak_time")?;
    }
    let wall: Vec<f64> = summaries
        .iter()
        .map(|s| s.as_ref().map_or(f64::NAN, |s| s.wall))
        .collect();
    numbers(g, "wall_time", &wall)
}
