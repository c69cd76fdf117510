//! `wingdyn plot SWEEP.h5`: the envelope of a merged sweep file, each summarized
//! quantity's largest and smallest value against a swept parameter, one pair of
//! lines per combination of the other parameters (say, near and far from the
//! ground), one panel per quantity.
use std::path::{Path, PathBuf};

use hdf5::types::VarLenUnicode;

use super::plot::{png, register_font, Line, PlotError, PlotReport};
use crate::sweep::merge::QUANTITIES;

/// A line: its label, x and y.
type OwnedLine = (String, Vec<f64>, Vec<f64>);
/// A panel: its caption, unit and lines.
type Panel = (String, String, Vec<OwnedLine>);

/// One parameter's values over the points.
enum Column {
    Numbers(Vec<f64>),
    Words(Vec<String>),
}

impl Column {
    fn shown(&self, k: usize) -> String {
        match self {
            Self::Numbers(v) => v[k].to_string(),
            Self::Words(v) => v[k].clone(),
        }
    }

    fn distinct(&self) -> usize {
        let mut v: Vec<String> = (0..self.len()).map(|k| self.shown(k)).collect();
        v.sort();
        v.dedup();
        v.len()
    }

    fn len(&self) -> usize {
        match self {
            Self::Numbers(v) => v.len(),
            Self::Words(v) => v.len(),
        }
    }
}

/// Whether `path` is a merged sweep file.
pub fn is_sweep_file(path: &Path) -> bool {
    hdf5::File::open(path).is_ok_and(|f| f.group("sweep").is_ok())
}

/// Draw `STEM-envelope.png` from the merged sweep file `path` into `out_dir`.
pub fn plot_envelope(path: &Path, out_dir: &Path) -> Result<PlotReport, PlotError> {
    let err = |msg: String| PlotError::Read {
        path: path.to_path_buf(),
        msg,
    };
    let f = hdf5::File::open(path).map_err(|e| err(e.to_string()))?;
    let params = f
        .group("sweep/parameters")
        .map_err(|e| err(e.to_string()))?;
    let order = params
        .attr("order")
        .and_then(|a| a.read_scalar::<VarLenUnicode>())
        .map_err(|e| err(e.to_string()))?;
    let mut columns = Vec::new();
    for name in order.as_str().split(',').filter(|n| !n.is_empty()) {
        let d = params.dataset(name).map_err(|e| err(e.to_string()))?;
        let c = match d.read_raw::<f64>() {
            Ok(v) => Column::Numbers(v),
            Err(_) => Column::Words(
                d.read_raw::<VarLenUnicode>()
                    .map_err(|e| err(e.to_string()))?
                    .iter()
                    .map(|s| s.as_str().to_string())
                    .collect(),
            ),
        };
        columns.push((name.to_string(), c));
    }
    let n = f
        .dataset("sweep/status")
        .map_err(|e| err(e.to_string()))?
        .size();
    // The x axis: the first numeric parameter that varies; else the point number.
    let x_at = columns
        .iter()
        .position(|(_, c)| matches!(c, Column::Numbers(_)) && c.distinct() > 1);
    let x_column = x_at.and_then(|i| match &columns[i].1 {
        Column::Numbers(v) => Some((columns[i].0.clone(), v.clone())),
        Column::Words(_) => None,
    });
    let (x_name, xs) =
        x_column.unwrap_or_else(|| ("point".to_string(), (0..n).map(|k| k as f64).collect()));
    // The other varying parameters group the points into lines.
    let grouping: Vec<&(String, Column)> = columns
        .iter()
        .enumerate()
        .filter(|(i, (_, c))| Some(*i) != x_at && c.distinct() > 1)
        .map(|(_, c)| c)
        .collect();
    let group_of = |k: usize| -> String {
        grouping
            .iter()
            .map(|(name, c)| format!("{name} = {}", c.shown(k)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    for k in 0..n {
        let g = group_of(k);
        match groups.iter_mut().find(|(name, _)| *name == g) {
            Some((_, ks)) => ks.push(k),
            None => groups.push((g, vec![k])),
        }
    }
    for (_, ks) in &mut groups {
        ks.sort_by(|&a, &b| xs[a].total_cmp(&xs[b]));
    }
    let mut report = PlotReport::default();
    let mut series: Vec<Panel> = Vec::new();
    for (q, unit, _) in QUANTITIES {
        let Ok(g) = f.group(&format!("sweep/summary/{q}")) else {
            report
                .notes
                .push(format!("{}: no {q} summary", path.display()));
            continue;
        };
        let read = |field: &str| g.dataset(field).and_then(|d| d.read_raw::<f64>());
        let (Ok(hi), Ok(lo)) = (read("max"), read("min")) else {
            continue;
        };
        let mut lines = Vec::new();
        for (gname, ks) in &groups {
            let done: Vec<usize> = ks.iter().copied().filter(|&k| hi[k].is_finite()).collect();
            let x: Vec<f64> = done.iter().map(|&k| xs[k]).collect();
            for (which, v) in [("max", &hi), ("min", &lo)] {
                let label = if gname.is_empty() {
                    which.to_string()
                } else {
                    format!("{which}, {gname}")
                };
                lines.push((label, x.clone(), done.iter().map(|&k| v[k]).collect()));
            }
        }
        series.push((q.replace('_', " "), unit.to_string(), lines));
    }
    if series.is_empty() {
        return Err(err("no summaries to plot (no point completed?)".into()));
    }
    register_font()?;
    let panels: Vec<(String, String, Vec<Line>)> = series
        .iter()
        .map(|(caption, unit, lines)| {
            (
                format!("{caption}: largest and smallest over each run"),
                format!("{caption} ({unit})"),
                lines
                    .iter()
                    .map(|(l, x, y)| (l.clone(), x.as_slice(), y.as_slice()))
                    .collect(),
            )
        })
        .collect();
    std::fs::create_dir_all(out_dir).map_err(|e| PlotError::Draw {
        path: out_dir.to_path_buf(),
        msg: e.to_string(),
    })?;
    let stem = path
        .file_stem()
        .map_or_else(|| "sweep".into(), |s| s.to_string_lossy().into_owned());
    let png_path: PathBuf = out_dir.join(format!("{stem}-envelope.png"));
    png(&png_path, &x_name, &panels)?;
    report.written.push(png_path);
    Ok(report)
}
