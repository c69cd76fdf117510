//! `wingdyn plot`: PNG time histories of one or two HDF5 output files (lift, tip
//! displacement, modal amplitudes), drawn with plotters' bitmap backend.
//!
//! Text needs a TrueType font: `WINGDYN_FONT` if set, else the first of a few usual
//! system paths (DejaVu Sans, Liberation Sans, FreeSans, Arial).
use std::path::{Path, PathBuf};

use plotters::prelude::*;

/// Why plotting failed.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// An input file could not be opened or a dataset read.
    #[error("cannot read {path}: {msg}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What failed.
        msg: String,
    },
    /// No font for the labels.
    #[error("no TrueType font found for the plot labels (tried {tried}); set WINGDYN_FONT=/path/to/font.ttf or install fonts-dejavu-core")]
    NoFont {
        /// The paths tried.
        tried: String,
    },
    /// Drawing or writing a PNG failed.
    #[error("cannot write {path}: {msg}")]
    Draw {
        /// The PNG.
        path: PathBuf,
        /// What failed.
        msg: String,
    },
}

/// What [`plot_files`] did.
#[derive(Debug, Default)]
pub struct PlotReport {
    /// PNGs written.
    pub written: Vec<PathBuf>,
    /// Datasets skipped, and why.
    pub notes: Vec<String>,
}

/// The time histories of one file that can be plotted.
struct Histories {
    label: String,
    time: Vec<f64>,
    lift: Option<Vec<f64>>,
    /// Columns x, y, z.
    tip: Option<[Vec<f64>; 3]>,
    /// One column per mode, with its frequency (Hz) if known.
    modal: Option<Vec<(Option<f64>, Vec<f64>)>>,
}

const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/freefont/FreeSans.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
    "C:\\Windows\\Fonts\\arial.ttf",
];

/// Register a font as "sans-serif" once per process.
pub(super) fn register_font() -> Result<(), PlotError> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    let r = DONE.get_or_init(|| {
        let mut tried: Vec<String> = Vec::new();
        let env = std::env::var("WINGDYN_FONT").ok();
        for p in env
            .iter()
            .map(String::as_str)
            .chain(FONT_PATHS.iter().copied())
        {
            tried.push(p.to_string());
            if let Ok(bytes) = std::fs::read(p) {
                // plotters keeps a 'static reference: the font lives for the process.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err(tried.join(", "))
    });
    r.clone().map_err(|tried| PlotError::NoFont { tried })
}

fn read_file(path: &Path, notes: &mut Vec<String>) -> Result<Histories, PlotError> {
    let err = |msg: String| PlotError::Read {
        path: path.to_path_buf(),
        msg,
    };
    let f = hdf5::File::open(path).map_err(|e| err(e.to_string()))?;
    let time: Vec<f64> = f
        .dataset("time")
        .and_then(|d| d.read_raw())
        .map_err(|e| err(format!("no readable /time: {e}")))?;
    let n = time.len();
    let p = path.display();
    let label = f
        .group("case")
        .and_then(|g| g.attr("name"))
        .and_then(|a| a.read_scalar::<hdf5::types::VarLenUnicode>())
        .map(|s| s.as_str().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        });
    // A dataset of n rows, or a note why it is skipped.
    let mut rows = |name: &str, cols: Option<usize>| -> Option<(Vec<f64>, usize)> {
        let d = match f.dataset(name) {
            Ok(d) => d,
            Err(_) => {
                notes.push(format!("{p}: no /{name}, skipped"));
                return None;
            }
        };
        let s = d.shape();
        let ok = match (s.as_slice(), cols) {
            ([r], None) => *r == n,
            ([r, c], Some(want)) => *r == n && (want == 0 || *c == want),
            _ => false,
        };
        if !ok {
            notes.push(format!(
                "{p}: /{name} has shape {s:?}, expected {n} rows like /time; skipped"
            ));
            return None;
        }
        match d.read_raw::<f64>() {
            Ok(v) => Some((v, s.get(1).copied().unwrap_or(1))),
            Err(e) => {
                notes.push(format!("{p}: cannot read /{name} ({e}); skipped"));
                None
            }
        }
    };
    let column = |v: &[f64], m: usize, j: usize| -> Vec<f64> {
        v.iter().skip(j).step_by(m.max(1)).copied().collect()
    };
    let lift = rows("aero/lift", None).map(|(v, _)| v);
    // Displacement of the tip from its position at t = 0.
    let tip = rows("structure/tip", Some(3)).map(|(v, _)| {
        [0, 1, 2].map(|j| {
            let c = column(&v, 3, j);
            let c0 = c.first().copied().unwrap_or(0.0);
            c.iter().map(|x| x - c0).collect::<Vec<f64>>()
        })
    });
    let modal = rows("modal/amplitudes", Some(0)).map(|(v, m)| {
        let freq: Vec<f64> = f
            .dataset("modal/frequencies_hz")
            .and_then(|d| d.read_raw())
            .unwrap_or_default();
        (0..m)
            .map(|j| (freq.get(j).copied(), column(&v, m, j)))
            .collect()
    });
    Ok(Histories {
        label,
        time,
        lift,
        tip,
        modal,
    })
}

/// One line: legend label, x, y.
pub(super) type Line<'a> = (String, &'a [f64], &'a [f64]);

fn range(lines: &[Line], x: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, xs, ys) in lines {
        for &v in if x { *xs } else { *ys } {
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if x {
        if hi <= lo {
            hi = lo + 1.0;
        }
        return (lo, hi);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1e-12)
    };
    (lo - pad, hi + pad)
}

/// Draw `lines` on `area` with a caption and axis descriptions.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    x_desc: &str,
    y_desc: &str,
    lines: &[Line],
) -> Result<(), String> {
    let (x0, x1) = range(lines, true);
    let (y0, y1) = range(lines, false);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    // Tick labels with enough digits for the range (plotters' default prints tiny
    // ranges as "0.0").
    let span = (y1 - y0).abs().max(f64::MIN_POSITIVE);
    let y_fmt = move |v: &f64| {
        if span < 1e-2 || v.abs() >= 1e5 {
            format!("{v:.2e}")
        } else {
            let digits = (2.0 - span.log10().floor()).clamp(0.0, 6.0) as usize;
            format!("{v:.digits$}")
        }
    };
    chart
        .configure_mesh()
        .y_label_formatter(&y_fmt)
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, (label, xs, ys)) in lines.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                xs.iter().zip(ys.iter()).map(|(&x, &y)| (x, y)),
                color.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

/// A PNG of one or more stacked panels: (caption, y description, lines) each.
pub(super) fn png(
    path: &Path,
    x_desc: &str,
    panels: &[(String, String, Vec<Line>)],
) -> Result<(), PlotError> {
    let err = |msg: String| PlotError::Draw {
        path: path.to_path_buf(),
        msg,
    };
    let h = 120 + 380 * panels.len() as u32;
    let root = BitMapBackend::new(path, (1100, h)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, (caption, y_desc, lines)) in areas.iter().zip(panels) {
        draw_panel(area, caption, x_desc, y_desc, lines).map_err(err)?;
    }
    root.present().map_err(|e| err(e.to_string()))
}

/// The stem of the PNGs of `paths`: the file's stem (`heave.h5` -> `heave`), or
/// `A-vs-B` for two files, so that plots of different files never overwrite
/// each other in one folder.
pub fn plot_stem(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .map(|p| {
            p.file_stem()
                .map_or_else(|| "wingdyn".into(), |s| s.to_string_lossy().into_owned())
        })
        .collect::<Vec<_>>()
        .join("-vs-")
}

/// Plot one or two output files into `out_dir` (created if needed), named after
/// them ([`plot_stem`]): `STEM-lift.png` (`/aero/lift`), `STEM-tip.png`
/// (`/structure/tip`, x, y, z panels), `STEM-modal.png` (`/modal/amplitudes`, legend
/// from `/modal/frequencies_hz`). A dataset missing from every file is skipped with
/// a note.
pub fn plot_files(paths: &[PathBuf], out_dir: &Path) -> Result<PlotReport, PlotError> {
    let stem = plot_stem(paths);
    let png_path = |what: &str| out_dir.join(format!("{stem}-{what}.png"));
    let mut report = PlotReport::default();
    let mut files = Vec::new();
    for p in paths {
        files.push(read_file(p, &mut report.notes)?);
    }
    // Two runs of one case (say with and without --free-air) share its name: tell
    // them apart by their file names.
    if files.len() > 1 && files.iter().all(|h| h.label == files[0].label) {
        for (h, p) in files.iter_mut().zip(paths) {
            if let Some(stem) = p.file_stem() {
                h.label = format!("{} ({})", h.label, stem.to_string_lossy());
            }
        }
    }
    std::fs::create_dir_all(out_dir).map_err(|e| PlotError::Draw {
        path: out_dir.to_path_buf(),
        msg: e.to_string(),
    })?;
    let two = files.len() > 1;
    let name = |h: &Histories, s: &str| {
        if two {
            format!("{}: {s}", h.label)
        } else {
            s.to_string()
        }
    };
    // The title names the files that have the dataset.
    let title = |has: &dyn Fn(&Histories) -> bool| {
        files
            .iter()
            .filter(|h| has(h))
            .map(|h| h.label.as_str())
            .collect::<Vec<_>>()
            .join(" vs ")
    };

    let lift: Vec<Line> = files
        .iter()
        .filter_map(|h| {
            h.lift
                .as_ref()
                .map(|l| (h.label.clone(), h.time.as_slice(), l.as_slice()))
        })
        .collect();
    let tip: Vec<[Line; 3]> = files
        .iter()
        .filter_map(|h| {
            h.tip
                .as_ref()
                .map(|c| [0, 1, 2].map(|j| (h.label.clone(), h.time.as_slice(), c[j].as_slice())))
        })
        .collect();
    let modal: Vec<Line> = files
        .iter()
        .filter_map(|h| h.modal.as_ref().map(|m| (h, m)))
        .flat_map(|(h, m)| {
            m.iter().enumerate().map(move |(j, (f, v))| {
                let s = match f {
                    Some(f) => format!("mode {} ({f:.3} Hz)", j + 1),
                    None => format!("mode {}", j + 1),
                };
                (name(h, &s), h.time.as_slice(), v.as_slice())
            })
        })
        .collect();
    if lift.is_empty() && tip.is_empty() && modal.is_empty() {
        report
            .notes
            .push("nothing to plot: no /aero/lift, /structure/tip or /modal/amplitudes".into());
        return Ok(report);
    }
    register_font()?;
    if !lift.is_empty() {
        let p = png_path("lift");
        let t = title(&|h| h.lift.is_some());
        png(
            &p,
            "time t (s)",
            &[(format!("Lift, {t}"), "lift L (N)".into(), lift)],
        )?;
        report.written.push(p);
    }
    if !tip.is_empty() {
        let p = png_path("tip");
        let t = title(&|h| h.tip.is_some());
        let panels: Vec<(String, String, Vec<Line>)> = ["x", "y", "z"]
            .iter()
            .enumerate()
            .map(|(j, c)| {
                (
                    format!("Tip displacement {c}, {t}"),
                    format!("tip {c}(t) - {c}(0) (m)"),
                    tip.iter().map(|t| t[j].clone()).collect(),
                )
            })
            .collect();
        png(&p, "time t (s)", &panels)?;
        report.written.push(p);
    }
    if !modal.is_empty() {
        let p = png_path("modal");
        let t = title(&|h| h.modal.is_some());
        png(
            &p,
            "time t (s)",
            &[(
                format!("Modal amplitudes, {t}"),
                "modal amplitude q_i".into(),
                modal,
            )],
        )?;
        report.written.push(p);
    }
    Ok(report)
}

/// The V-g and V-f plots of stability sweeps: damping ratio and frequency of every
/// branch against speed, one PNG with two panels; `sweeps` are (label, sweep), the
/// label prefixed to each branch's legend where there are several.
pub fn plot_stability(
    path: &Path,
    sweeps: &[(String, &crate::analysis::stability::Sweep)],
) -> Result<(), PlotError> {
    register_font()?;
    let mut speeds: Vec<Vec<f64>> = Vec::new();
    let mut damping: Vec<(String, Vec<f64>)> = Vec::new();
    let mut frequency: Vec<Vec<f64>> = Vec::new();
    for (label, sw) in sweeps {
        for b in 0..sw.structural_hz.len() {
            speeds.push(sw.points.iter().map(|p| p.speed).collect());
            let name = format!(
                "mode {} ({})",
                b + 1,
                sw.labels.get(b).copied().unwrap_or("")
            );
            let name = if sweeps.len() > 1 {
                format!("{label}: {name}")
            } else {
                name
            };
            damping.push((
                name,
                sw.points
                    .iter()
                    .map(|p| p.roots[b].damping_ratio())
                    .collect(),
            ));
            frequency.push(
                sw.points
                    .iter()
                    .map(|p| p.roots[b].frequency_hz())
                    .collect(),
            );
        }
    }
    let zeta: Vec<Line> = (0..speeds.len())
        .map(|k| {
            (
                damping[k].0.clone(),
                speeds[k].as_slice(),
                damping[k].1.as_slice(),
            )
        })
        .collect();
    let freq: Vec<Line> = (0..speeds.len())
        .map(|k| {
            (
                damping[k].0.clone(),
                speeds[k].as_slice(),
                frequency[k].as_slice(),
            )
        })
        .collect();
    let panels = [
        (
            "V-g: damping ratio of each branch".to_string(),
            "damping ratio zeta".to_string(),
            zeta,
        ),
        (
            "V-f: frequency of each branch".to_string(),
            "frequency (Hz)".to_string(),
            freq,
        ),
    ];
    png(path, "speed U (m/s)", &panels)
}
