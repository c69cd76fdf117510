//! The `wingdyn` command line.
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

/// `println!` that ignores a closed stdout (`wingdyn modes --json | head`).
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}
use wingdyn::aero_case::{is_aero_only, AeroCase};
use wingdyn::case::{BackendConfig, Case};
#[cfg(not(feature = "hdf5"))]
use wingdyn::driver::run_case;
use wingdyn::driver::DriverError;
use wingdyn::formulation::{FormulationKind, JointCoordinates};
use wingdyn::modes::modes;
#[cfg(not(feature = "hdf5"))]
use wingdyn::sim::{Record, Sink};

/// Set when a run stopped on SIGINT: the process exits with 130.
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[derive(Clone, Copy, ValueEnum)]
enum CouplingArg {
    Loose,
    Strong,
}

#[derive(Parser)]
#[command(
    name = "wingdyn",
    version,
    about = "Time-domain simulation of flexible aircraft wings"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Formulation {
    JointCoordinates,
    /// Spelled as in case files and output (`index-1`); `index1` also accepted.
    #[value(name = "index-1", alias = "index1")]
    Index1,
    Ggl,
    /// Spelled as in case files and output (`index-3`); `index3` also accepted.
    #[value(name = "index-3", alias = "index3")]
    Index3,
}

#[derive(Clone, Copy, ValueEnum)]
enum Backend {
    Rk4,
    Dopri5,
    Ida,
    DiffsolBdf,
    DiffsolSdirk,
}

#[derive(Subcommand)]
enum Command {
    /// Run a transient and write it to HDF5.
    Run {
        /// Case file (TOML).
        case: String,
        /// Output file (overrides output.path).
        #[arg(short, long)]
        output: Option<String>,
        /// Formulation (overrides solver.formulation).
        #[arg(long, value_enum)]
        formulation: Option<Formulation>,
        /// Backend (overrides solver.backend; tolerances kept where they apply).
        #[arg(long, value_enum)]
        backend: Option<Backend>,
        /// End time in s (overrides solver.t_end).
        #[arg(long)]
        t_end: Option<f64>,
        /// No summary on stdout and no progress bar.
        #[arg(long)]
        quiet: bool,
        /// Coupled cases: remove the ground plane (the same case in free air).
        #[arg(long)]
        free_air: bool,
        /// Coupled cases: the coupling scheme (overrides coupling.scheme).
        #[arg(long, value_enum)]
        coupling: Option<CouplingArg>,
    },
    /// Natural frequencies and mode shapes about the static equilibrium.
    Modes {
        /// Case file (TOML).
        case: String,
        /// Number of modes.
        #[arg(long, default_value_t = 6)]
        count: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Also write the modes to this HDF5 file.
        #[arg(short, long)]
        output: Option<String>,
    },
    /// Run every sensible formulation x backend pair on a case and tabulate work,
    /// constraint violation, energy error and difference from a tight reference.
    Compare {
        /// Case file (TOML).
        case: String,
        /// Relative tolerance of the adaptive backends.
        #[arg(long, default_value_t = 1e-6)]
        rtol: f64,
        /// Step of the fixed-step backend (s).
        #[arg(long, default_value_t = 1e-4)]
        rk4_dt: f64,
        /// Relative tolerance of the reference run (Dopri5; joint coordinates, or
        /// index-1 for closed loops and driven points).
        #[arg(long, default_value_t = 1e-11)]
        ref_rtol: f64,
        /// End time in s (overrides solver.t_end).
        #[arg(long)]
        t_end: Option<f64>,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
        /// Also write the table to this HDF5 file (group /compare).
        #[arg(short, long)]
        output: Option<String>,
    },
    /// Plot lift, tip displacement and modal amplitudes of one or two output files
    /// (PNG; datasets a file lacks are skipped with a note).
    Plot {
        /// Output file (HDF5).
        file: String,
        /// A second output file, drawn on the same plots.
        other: Option<String>,
        /// Directory for the PNGs (default: the first file's directory).
        #[arg(short, long)]
        output: Option<String>,
    },
    /// Parse, validate and summarize a case without running it.
    Check {
        /// Case file (TOML).
        case: String,
    },
}

fn apply_overrides(
    case: &mut Case,
    f: Option<Formulation>,
    b: Option<Backend>,
    t_end: Option<f64>,
) -> Result<(), DriverError> {
    if let Some(f) = f {
        case.solver.formulation = match f {
            Formulation::JointCoordinates => FormulationKind::JointCoordinates,
            Formulation::Index1 => FormulationKind::Index1 {
                alpha: 0.0,
                beta: 0.0,
                projection: true,
            },
            Formulation::Ggl => FormulationKind::Ggl,
            Formulation::Index3 => FormulationKind::Index3,
        };
    }
    if let Some(b) = b {
        let b0 = case.solver.backend;
        let (rtol, atol) = (b0.rtol().unwrap_or(1e-8), b0.atol().unwrap_or(1e-10));
        case.solver.backend = match b {
            Backend::Rk4 => BackendConfig::Rk4 { dt: 1e-4 },
            Backend::Dopri5 => BackendConfig::Dopri5 { rtol, atol },
            Backend::Ida => BackendConfig::Ida {
                rtol,
                atol,
                max_order: 5,
            },
            Backend::DiffsolBdf => BackendConfig::DiffsolBdf { rtol, atol },
            Backend::DiffsolSdirk => BackendConfig::DiffsolSdirk { rtol, atol },
        };
    }
    if let Some(t) = t_end {
        case.solver.t_end = t;
    }
    case.validate().map_err(DriverError::Model)?;
    Ok(())
}

/// Keeps the last record; used when HDF5 is compiled out.
#[cfg(not(feature = "hdf5"))]
struct Tail(Option<Record>, usize);
#[cfg(not(feature = "hdf5"))]
impl Sink for Tail {
    fn record(&mut self, r: &Record) -> Result<(), String> {
        self.0 = Some(r.clone());
        self.1 += 1;
        Ok(())
    }
}

fn read_text(path: &str) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("cannot read {path}: {e}"))
}

/// The file name without directory and extension: the default case name.
fn stem(path: &str) -> String {
    std::path::Path::new(path)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

fn cmd_run_aero(
    text: &str,
    default_name: String,
    output: Option<String>,
    quiet: bool,
) -> Result<(), String> {
    let mut case = AeroCase::from_toml(text).map_err(|e| e.to_string())?;
    if case.name.is_empty() {
        case.name = default_name;
    }
    let path = output.unwrap_or_else(|| case.output.path.clone());
    let start = std::time::Instant::now();
    let h = case.run().map_err(|e| e.to_string())?;
    let wall = start.elapsed().as_secs_f64();
    #[cfg(feature = "hdf5")]
    let xdmf = {
        wingdyn::aero_case::write_history(&path, text, &case.name, &h)
            .map_err(|e| format!("cannot write {path}: {e}"))?;
        let xdmf = std::path::Path::new(&path).with_extension("xdmf");
        wingdyn::xdmf::write_xdmf(std::path::Path::new(&path), &xdmf).map_err(|e| e.to_string())?;
        format!(" (+ {})", xdmf.display())
    };
    #[cfg(not(feature = "hdf5"))]
    let xdmf = String::from(" (built without HDF5: nothing written)");
    if !quiet {
        let (lo, hi) =
            h.cl.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &c| {
                    (a.min(c), b.max(c))
                });
        out!(
            "{}: aero only, {} steps of {:.4e} s, CL final {:.5} (min {:.5}, max {:.5}), wall {:.3} s -> {path}{xdmf}",
            case.name,
            h.cl.len(),
            h.dt,
            h.cl.last().copied().unwrap_or(f64::NAN),
            lo,
            hi,
            wall
        );
    }
    Ok(())
}

/// Command-line overrides of `run`.
struct RunOverrides {
    formulation: Option<Formulation>,
    backend: Option<Backend>,
    t_end: Option<f64>,
    free_air: bool,
    coupling: Option<CouplingArg>,
}

fn cmd_run(
    case_path: &str,
    output: Option<String>,
    o: RunOverrides,
    quiet: bool,
) -> Result<(), String> {
    let (f, b, t_end) = (o.formulation, o.backend, o.t_end);
    let text = read_text(case_path)?;
    if is_aero_only(&text) {
        return cmd_run_aero(&text, stem(case_path), output, quiet);
    }
    let mut case = Case::from_toml(&text).map_err(|e| e.to_string())?;
    if o.free_air {
        if let Some(a) = &mut case.aero {
            if a.ground.take().is_some() {
                case.name.push_str(" (free air)");
            }
        }
    }
    if let Some(c) = o.coupling {
        case.coupling.scheme = match c {
            CouplingArg::Loose => wingdyn::coupling::Scheme::Loose,
            CouplingArg::Strong => wingdyn::coupling::Scheme::Strong,
        };
    }
    apply_overrides(&mut case, f, b, t_end).map_err(|e| e.to_string())?;
    let path = output.unwrap_or_else(|| case.output.path.clone());
    #[cfg(feature = "hdf5")]
    {
        use std::sync::atomic::{AtomicBool, Ordering};
        use std::sync::Arc;
        use wingdyn::runfile::{run_to_hdf5, RunOptions};
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        // A second SIGINT while the step finishes kills the process as usual.
        let _ = ctrlc::set_handler(move || {
            if flag.swap(true, Ordering::Relaxed) {
                std::process::exit(130);
            }
        });
        let opts = RunOptions {
            progress: !quiet,
            stop: Some(stop),
        };
        let s = match run_to_hdf5(&case, &text, &path, &opts) {
            Ok(s) => s,
            Err(e) if e.interrupted() => {
                INTERRUPTED.store(true, Ordering::Relaxed);
                return Err(e.to_string());
            }
            Err(e) => return Err(e.to_string()),
        };
        if !quiet {
            out!(
                "{}: {} / {}{}, t_end = {} s, {} records -> {path}; {} steps ({} rejected), {} f evals, wall {:.3} s (real-time factor {:.2})",
                case.name,
                case.solver.formulation.name(),
                case.solver.backend.name(),
                if case.aero.is_some() {
                    format!(" + UVLM ({:?} coupling)", case.coupling.scheme).to_lowercase()
                } else {
                    String::new()
                },
                case.solver.t_end,
                s.records,
                s.stats.steps,
                s.stats.rejected_steps,
                s.stats.rhs_evals,
                s.wall,
                case.solver.t_end / s.wall.max(1e-12)
            );
        }
        Ok(())
    }
    #[cfg(not(feature = "hdf5"))]
    {
        let _ = (text, path);
        let mut tail = Tail(None, 0);
        let s = run_case(&case, &mut tail).map_err(|e| e.to_string())?;
        if !quiet {
            out!(
                "{} records, {} steps, wall {:.3} s (built without HDF5: nothing written)",
                tail.1,
                s.stats.steps,
                s.wall
            );
        }
        Ok(())
    }
}

fn cmd_modes(
    case_path: &str,
    count: usize,
    json: bool,
    output: Option<String>,
) -> Result<(), String> {
    let (case, _text) = Case::read(case_path).map_err(|e| e.to_string())?;
    let (model, _) = case.model().map_err(|e| e.to_string())?;
    // At most one mode per joint coordinate (a double pendulum has two).
    let count = count.min(model.ndof());
    let mut jc = JointCoordinates::new(model).map_err(|e| e.to_string())?;
    let md = modes(&mut jc, count).map_err(|e| e.to_string())?;
    if json {
        let v = serde_json::json!({
            "frequencies_hz": md.frequencies_hz,
            "labels": md.labels,
            "bending_fraction": md.bending_fraction,
            "shapes": md.shapes,
        });
        out!("{v}");
    } else {
        out!(
            "{}: {} modes about the static equilibrium",
            case.name,
            count
        );
        out!(
            "{:>4} {:>12} {:>9} {:>10}",
            "mode",
            "f (Hz)",
            "type",
            "bending %"
        );
        for (i, ((f, l), b)) in md
            .frequencies_hz
            .iter()
            .zip(&md.labels)
            .zip(&md.bending_fraction)
            .enumerate()
        {
            out!("{:>4} {:>12.4} {:>9} {:>10.1}", i + 1, f, l, 100.0 * b);
        }
    }
    if let Some(path) = output {
        #[cfg(feature = "hdf5")]
        {
            let (_, text) = Case::read(case_path).map_err(|e| e.to_string())?;
            let mut w = wingdyn::output::H5Writer::create(
                &path,
                &text,
                &[("name", case.name.clone())],
                jc_dims(&case).0,
                jc_dims(&case).1,
                1,
            )
            .map_err(|e| e.to_string())?;
            w.write_modes(&md).map_err(|e| e.to_string())?;
            w.finish("completed", "modes only", None)
                .map_err(|e| e.to_string())?;
        }
        #[cfg(not(feature = "hdf5"))]
        return Err(format!(
            "cannot write {path}: built without the hdf5 feature"
        ));
    }
    Ok(())
}

#[cfg(feature = "hdf5")]
fn jc_dims(case: &Case) -> (usize, usize) {
    case.model()
        .map(|(m, _)| (m.nq(), m.ndof()))
        .unwrap_or((0, 0))
}

#[allow(clippy::too_many_arguments)]
fn cmd_compare(
    case_path: &str,
    rtol: f64,
    rk4_dt: f64,
    ref_rtol: f64,
    t_end: Option<f64>,
    json: bool,
    output: Option<String>,
) -> Result<(), String> {
    use wingdyn::compare::{all_backends, all_formulations, compare, format_table, sensible};
    let text = read_text(case_path)?;
    let mut case = Case::from_toml(&text).map_err(|e| e.to_string())?;
    apply_overrides(&mut case, None, None, t_end).map_err(|e| e.to_string())?;
    for (field, v) in [
        ("--rtol", rtol),
        ("--rk4-dt", rk4_dt),
        ("--ref-rtol", ref_rtol),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(format!(
                "invalid {field} = {v}: allowed a finite number > 0"
            ));
        }
    }
    let pairs: Vec<_> = all_formulations()
        .into_iter()
        .flat_map(|f| all_backends(rtol, rk4_dt).into_iter().map(move |b| (f, b)))
        .filter(|(f, b)| sensible(f, b))
        .collect();
    let rows = compare(&case, &pairs, ref_rtol)?;
    if json {
        out!(
            "{}",
            serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?
        );
    } else {
        out!(
            "{}: t_end = {} s, reference: {} / dopri5 at rtol {ref_rtol:e}",
            case.name,
            case.solver.t_end,
            wingdyn::compare::reference_formulation(&case)?.name()
        );
        out!("{}", format_table(&rows));
    }
    if let Some(path) = output {
        #[cfg(feature = "hdf5")]
        wingdyn::output::write_compare(&path, &text, &rows)
            .map_err(|e| format!("cannot write {path}: {e}"))?;
        #[cfg(not(feature = "hdf5"))]
        return Err(format!(
            "cannot write {path}: built without the hdf5 feature"
        ));
    }
    Ok(())
}

#[cfg(feature = "plot")]
fn cmd_plot(file: &str, other: Option<String>, output: Option<String>) -> Result<(), String> {
    use std::path::{Path, PathBuf};
    let mut paths = vec![PathBuf::from(file)];
    paths.extend(other.map(PathBuf::from));
    let dir = match output {
        Some(d) => PathBuf::from(d),
        None => Path::new(file)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default(),
    };
    let dir = if dir.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        dir
    };
    let r = wingdyn::plot::plot_files(&paths, &dir).map_err(|e| e.to_string())?;
    for n in &r.notes {
        out!("note: {n}");
    }
    for p in &r.written {
        out!("wrote {}", p.display());
    }
    Ok(())
}

#[cfg(not(feature = "plot"))]
fn cmd_plot(_file: &str, _other: Option<String>, _output: Option<String>) -> Result<(), String> {
    Err("built without the plot feature".into())
}

fn cmd_check(case_path: &str) -> Result<(), String> {
    let text = read_text(case_path)?;
    if is_aero_only(&text) {
        let c = AeroCase::from_toml(&text).map_err(|e| e.to_string())?;
        out!(
            "{}: valid aerodynamics-only case ({} x {} panels)",
            c.name,
            c.aero.surface.nc,
            c.aero.surface.ns
        );
        return Ok(());
    }
    let case = Case::from_toml(&text).map_err(|e| e.to_string())?;
    let (model, _) = case.model().map_err(|e| e.to_string())?;
    let mass: f64 = model.bodies.iter().map(|b| b.mass).sum();
    out!("{}: valid", case.name);
    out!(
        "  bodies {}, joints {}, natural coordinates {}, constraints {}, degrees of freedom {}{}",
        model.bodies.len(),
        model.joints.len(),
        model.nq(),
        model.nc(),
        model.ndof(),
        if model.drives.is_empty() {
            String::new()
        } else {
            format!(
                " of the joints, {} driven coordinates (run with index-1, ggl or index-3)",
                model.drives.len()
            )
        }
    );
    out!(
        "  total mass {mass:.1} kg; formulation {}, backend {}, t_end {} s, output every {} s",
        case.solver.formulation.name(),
        case.solver.backend.name(),
        case.solver.t_end,
        case.solver.output_dt
    );
    if !case.motion.is_fixed() {
        out!("  root motion: {}", case.motion.describe());
    }
    for d in &model.drives {
        out!(
            "  drive {}: {} {}",
            d.name,
            ["x", "y", "z"][d.axis],
            d.signal.describe()
        );
    }
    for j in &model.joints {
        match j.stiffness[..] {
            [kb, kt] if case.wing.is_some() => out!(
                "  {}: bending k = {kb:.4e} N m/rad, torsion k = {kt:.4e} N m/rad",
                j.name
            ),
            _ => out!(
                "  {}: {} joint, stiffness {:?}, damping {:?}",
                j.name,
                j.kind.name(),
                j.stiffness,
                j.damping
            ),
        }
    }
    if let Some(a) = case.coupled_aero().map_err(|e| e.to_string())? {
        let dt = wingdyn_aero::time_grid(&a).1;
        let steps = (case.solver.t_end / dt).round();
        out!(
            "  coupled: UVLM {} x {} panels{}, {} wake, {} m/s, aero step {dt} s ({steps} steps), {:?} coupling{}, ground {}",
            a.surface.nc,
            a.surface.ns,
            if a.surface.symmetry { " (half, mirrored)" } else { "" },
            match a.wake {
                wingdyn_aero::WakeConfig::Free { .. } => "free",
                wingdyn_aero::WakeConfig::Prescribed { .. } => "prescribed",
            },
            a.flow.speed,
            case.coupling.scheme,
            if case.coupling.spin_up > 0 {
                format!(", {} spin-up steps", case.coupling.spin_up)
            } else {
                String::new()
            },
            a.ground
                .as_ref()
                .map_or_else(|| "none".to_string(), |g| format!("{} m below", g.height))
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // The structural matrices are small (tens to a few hundred rows): threading
    // inside faer costs more than it gains there.
    faer::set_global_parallelism(faer::Par::Seq);
    let r = match cli.command {
        Command::Run {
            case,
            output,
            formulation,
            backend,
            t_end,
            quiet,
            free_air,
            coupling,
        } => cmd_run(
            &case,
            output,
            RunOverrides {
                formulation,
                backend,
                t_end,
                free_air,
                coupling,
            },
            quiet,
        ),
        Command::Modes {
            case,
            count,
            json,
            output,
        } => cmd_modes(&case, count, json, output),
        Command::Compare {
            case,
            rtol,
            rk4_dt,
            ref_rtol,
            t_end,
            json,
            output,
        } => cmd_compare(&case, rtol, rk4_dt, ref_rtol, t_end, json, output),
        Command::Plot {
            file,
            other,
            output,
        } => cmd_plot(&file, other, output),
        Command::Check { case } => cmd_check(&case),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            if INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed) {
                ExitCode::from(130)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
