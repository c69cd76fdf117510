//! The command line: arguments (clap), one module per command, and the mapping of
//! how a command ended to the process exit code.
use std::process::ExitCode;

use clap::builder::{PossibleValue, PossibleValuesParser};
use clap::{Parser, Subcommand, ValueEnum};
use wingdyn::case::{BackendConfig, Overrides, BACKEND_NAMES, DEFAULT_RK4_DT, DEFAULT_TOLERANCES};
use wingdyn::coupling::Scheme;
use wingdyn::formulation::{FormulationKind, FORMULATION_NAMES};

/// `println!` that ignores a closed stdout (`wingdyn modes --json | head`).
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

mod check;
mod compare;
mod identify;
mod modes;
mod plot;
mod run;
mod signals;
mod stability;
#[cfg(feature = "hdf5")]
mod sweep;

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
enum CouplingArg {
    Loose,
    Strong,
    Auto,
    Linearized,
}

/// The formulation names of case files and output (`index1` / `index3` also
/// accepted).
fn formulation_values() -> PossibleValuesParser {
    PossibleValuesParser::new(FORMULATION_NAMES.map(|n| match n {
        "index-1" => PossibleValue::new(n).alias("index1"),
        "index-3" => PossibleValue::new(n).alias("index3"),
        _ => PossibleValue::new(n),
    }))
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
        /// Formulation (overrides solver.formulation; cases with a structure).
        #[arg(long, value_parser = formulation_values())]
        formulation: Option<String>,
        /// Backend (overrides solver.backend, tolerances kept where they apply;
        /// cases with a structure).
        #[arg(long, value_parser = PossibleValuesParser::new(BACKEND_NAMES))]
        backend: Option<String>,
        /// End time in s (overrides solver.t_end, or aero.time.t_end).
        #[arg(long)]
        t_end: Option<f64>,
        /// No summary on stdout and no progress bar.
        #[arg(long)]
        quiet: bool,
        /// Remove the ground plane (cases with [aero]).
        #[arg(long)]
        free_air: bool,
        /// The coupling scheme (overrides coupling.scheme; coupled cases).
        #[arg(long, value_enum)]
        coupling: Option<CouplingArg>,
        /// Flight speed in m/s (overrides aero.flow.speed; coupled cases). The aero
        /// step and the output interval scale with 1 / speed.
        #[arg(long)]
        speed: Option<f64>,
        /// Overwrite the output file if it exists.
        #[arg(long)]
        force: bool,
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
        /// Overwrite the output file if it exists.
        #[arg(long)]
        force: bool,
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
        #[arg(long, default_value_t = DEFAULT_RK4_DT)]
        rk4_dt: f64,
        /// Relative tolerance of the reference run (Dopri5; joint coordinates, or
        /// index-1 for closed loops and driven points).
        #[arg(long, default_value_t = 1e-11)]
        ref_rtol: f64,
        /// End time in s (overrides solver.t_end).
        #[arg(long)]
        t_end: Option<f64>,
        /// Work at matched accuracy: for each pair, the loosest tolerance (rtol 1e-3 to
        /// 1e-10; fixed steps halved from --rk4-dt) whose run stays within this max
        /// |q - q_ref| of the reference (replaces --rtol).
        #[arg(long)]
        accuracy: Option<f64>,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
        /// Also write the table to this HDF5 file (group /compare).
        #[arg(short, long)]
        output: Option<String>,
        /// Overwrite the output file if it exists.
        #[arg(long)]
        force: bool,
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
    /// Damping and frequency of the modes in an output file's time histories (matrix
    /// pencil over one or more channels sharing their poles).
    Identify {
        /// Output file (HDF5).
        file: String,
        /// A channel, DATASET[:COLUMN] (repeat for several; default every modal
        /// amplitude, or every joint coordinate).
        #[arg(long = "channel")]
        channels: Vec<String>,
        /// Start of the window (s; default the first record).
        #[arg(long)]
        from: Option<f64>,
        /// End of the window (s; default the last record).
        #[arg(long)]
        to: Option<f64>,
        /// Use every this many records.
        #[arg(long, default_value_t = 1)]
        every: usize,
        /// Model order (poles, two per oscillating mode; default from the singular
        /// values).
        #[arg(long)]
        order: Option<usize>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Linear aeroelastic stability over a speed sweep: the structure's modes on the
    /// linearized UVLM about the static aeroelastic equilibrium; damping and
    /// frequency of every branch, flutter and divergence speeds.
    Stability {
        /// Case file (TOML; a coupled case).
        case: String,
        /// Speeds in m/s: FIRST:LAST:STEP or a comma-separated list (default 0.5 to
        /// 1.5 times the case's speed in 21 steps). The aero step scales with 1 /
        /// speed (the wake panels keep their length).
        #[arg(long)]
        speed: Option<String>,
        /// Number of structural modes (default 6, or all the structure has).
        #[arg(long)]
        modes: Option<usize>,
        /// Air densities in kg/m^3, comma-separated: one sweep each (default the
        /// case's).
        #[arg(long)]
        density: Option<String>,
        /// Wake rows of the linear model (default the case's aero.wake.max_rows, else
        /// 10 chords).
        #[arg(long)]
        wake_rows: Option<usize>,
        /// Heights above the ground in m, comma-separated, "free" for free air: one
        /// sweep each ([wing] cases; default the case as written).
        #[arg(long)]
        height: Option<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Write the sweep to this HDF5 file (group /stability).
        #[arg(short, long)]
        output: Option<String>,
        /// Draw the V-g and V-f plots into this PNG.
        #[arg(long)]
        plot: Option<String>,
        /// Overwrite the output file if it exists.
        #[arg(long)]
        force: bool,
        /// No table and no progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Run a case at many points of its parameters (dotted paths of case fields),
    /// on this machine's cores or as a Slurm job array, into one folder and one
    /// merged file (docs/sweeps.md).
    #[cfg(feature = "hdf5")]
    Sweep {
        /// Case file (TOML), or the folder of a sweep to resume.
        case: String,
        /// A parameter, PATH=FIRST:LAST:STEP or PATH=V1,V2,... (repeat; replaces the
        /// case's [[sweep.parameter]] tables).
        #[arg(long = "set", value_name = "PATH=VALUES")]
        set: Vec<String>,
        /// Pair the parameters' values instead of taking their product.
        #[arg(long)]
        zip: bool,
        /// The sweep folder (default CASE-sweep).
        #[arg(short, long)]
        output: Option<String>,
        /// Points at once (default: the cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Run this one point of the sweep folder CASE (what each local child and
        /// each Slurm array task runs).
        #[arg(long)]
        point: Option<usize>,
        /// Allow more than 1000 points.
        #[arg(long)]
        force: bool,
        /// No summary and no progress bar.
        #[arg(long)]
        quiet: bool,
        /// Write a Slurm job array (one point per task) and a merge job into
        /// DIR/slurm instead of running here.
        #[arg(long)]
        slurm: bool,
        /// With --slurm: submit them with sbatch.
        #[arg(long, requires = "slurm")]
        submit: bool,
        /// With --slurm: the partition.
        #[arg(long, requires = "slurm")]
        partition: Option<String>,
        /// With --slurm: the account.
        #[arg(long, requires = "slurm")]
        account: Option<String>,
        /// With --slurm: the time limit per point (Slurm's format).
        #[arg(long, requires = "slurm", default_value = "01:00:00")]
        time: String,
        /// With --slurm: memory per point in MB (default: the case's estimate).
        #[arg(long, requires = "slurm")]
        mem: Option<u64>,
        /// With --slurm: at most this many points running at once.
        #[arg(long, requires = "slurm")]
        max_running: Option<usize>,
    },
    /// Merge the points of a sweep folder into one file (/sweep: parameters, status,
    /// summaries, links to the points' files).
    #[cfg(feature = "hdf5")]
    Merge {
        /// The sweep folder.
        dir: String,
        /// The merged file (default DIR/sweep.h5).
        #[arg(short, long)]
        output: Option<String>,
    },
    /// Parse, validate and build a case's plan, and summarize it, without running.
    Check {
        /// Case file (TOML).
        case: String,
    },
}

/// How a command ended: its exit code, and a message for stderr.
pub(crate) struct Failure {
    code: u8,
    message: String,
}

impl<E: std::fmt::Display> From<E> for Failure {
    fn from(e: E) -> Self {
        Self {
            code: 1,
            message: e.to_string(),
        }
    }
}

/// The overrides `wingdyn run` was given.
fn overrides(
    formulation: Option<String>,
    backend: Option<String>,
    t_end: Option<f64>,
    free_air: bool,
    coupling: Option<CouplingArg>,
    speed: Option<f64>,
) -> Result<Overrides, Failure> {
    let backend = match backend {
        Some(b) => Some(BackendConfig::from_name(
            &b,
            DEFAULT_TOLERANCES,
            DEFAULT_RK4_DT,
        )?),
        None => None,
    };
    Ok(Overrides {
        formulation: formulation.as_deref().and_then(FormulationKind::from_name),
        backend,
        t_end,
        free_air,
        coupling: coupling.map(|c| match c {
            CouplingArg::Loose => Scheme::Loose,
            CouplingArg::Strong => Scheme::Strong,
            CouplingArg::Auto => Scheme::Auto,
            CouplingArg::Linearized => Scheme::Linearized,
        }),
        speed,
        height: None,
    })
}

/// Parse the command line and run the command.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    // The structural matrices are small (tens to a few hundred rows): threading
    // inside faer costs more than it gains there.
    faer::set_global_parallelism(faer::Par::Seq);
    // `run` and `compare` stop themselves on a signal, keeping what they wrote.
    let graceful = match &cli.command {
        Command::Run { .. } | Command::Compare { .. } => true,
        #[cfg(feature = "hdf5")]
        Command::Sweep { .. } => true,
        _ => false,
    };
    let interrupt = signals::Interrupt::install(graceful);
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
            speed,
            force,
        } => overrides(formulation, backend, t_end, free_air, coupling, speed)
            .and_then(|o| run::run(&case, output, &o, (quiet, force), &interrupt)),
        Command::Modes {
            case,
            count,
            json,
            output,
            force,
        } => modes::modes(&case, count, json, output.map(|o| (o, force))),
        Command::Compare {
            case,
            rtol,
            rk4_dt,
            ref_rtol,
            t_end,
            accuracy,
            json,
            output,
            force,
        } => compare::compare(
            &case,
            (rtol, rk4_dt, ref_rtol, accuracy),
            t_end,
            json,
            output.map(|o| (o, force)),
            &interrupt,
        ),
        Command::Plot {
            file,
            other,
            output,
        } => plot::plot(&file, other, output),
        Command::Check { case } => check::check(&case),
        #[cfg(feature = "hdf5")]
        Command::Sweep {
            case,
            set,
            zip,
            output,
            jobs,
            point,
            force,
            quiet,
            slurm,
            submit,
            partition,
            account,
            time,
            mem,
            max_running,
        } => {
            let slurm = slurm.then(|| wingdyn::sweep::slurm::SlurmOptions {
                exe: std::env::current_exe().unwrap_or_else(|_| "wingdyn".into()),
                partition,
                account,
                time,
                mem_mb: mem,
                max_running,
            });
            sweep::sweep(
                sweep::SweepArgs {
                    case,
                    set,
                    zip,
                    output,
                    jobs,
                    point,
                    force,
                    quiet,
                    slurm,
                    submit,
                },
                &interrupt,
            )
        }
        #[cfg(feature = "hdf5")]
        Command::Merge { dir, output } => sweep::merge_command(&dir, output),
        Command::Stability {
            case,
            speed,
            modes,
            density,
            wake_rows,
            height,
            json,
            output,
            plot,
            force,
            quiet,
        } => stability::stability(
            &case,
            &stability::StabilityArgs {
                speed,
                modes,
                density,
                wake_rows,
                heights: height,
                json,
                output,
                plot,
                force,
                quiet,
            },
        ),
        Command::Identify {
            file,
            channels,
            from,
            to,
            every,
            order,
            json,
        } => identify::identify(
            &file,
            &identify::IdentifyArgs {
                channels,
                from,
                to,
                every,
                order,
                json,
            },
        ),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

/// Refuse to write the output `path` onto the case file `case`, or onto an existing
/// file without `force`.
pub(crate) fn check_output(path: &str, case: &str, force: bool) -> Result<(), Failure> {
    let (p, c) = (std::path::Path::new(path), std::path::Path::new(case));
    let same = match (p.canonicalize(), c.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(format!(
            "refusing to write the output onto the case file {case}: give another -o"
        )
        .into());
    }
    if p.exists() && !force {
        return Err(format!(
            "the output file {path} exists: give --force to overwrite it, or another -o"
        )
        .into());
    }
    Ok(())
}

/// The file name without directory and extension: the default case name.
pub(crate) fn stem(path: &str) -> String {
    std::path::Path::new(path)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}
