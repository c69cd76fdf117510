//! `wingdyn sweep` and `wingdyn merge`: prepare a sweep's folder (every point
//! validated first), run its points here or write (and submit) a Slurm job array,
//! run one point (`--point K`, what each child and each array task runs), and merge
//! the points' files into one.
use std::path::{Path, PathBuf};

use wingdyn::case::Overrides;
use wingdyn::sweep::folder::SweepInput;
use wingdyn::sweep::local::{run_points, LocalOptions, LocalReport};
use wingdyn::sweep::merge::{merge, MergeReport};
use wingdyn::sweep::slurm::{submit, write_scripts, SlurmOptions};
use wingdyn::sweep::{Parameter, PointState, SweepError, SweepFolder};

use super::signals::Interrupt;
use super::{stem, Failure};

/// What `wingdyn sweep` was given.
pub(crate) struct SweepArgs {
    pub case: String,
    pub set: Vec<String>,
    pub zip: bool,
    pub output: Option<String>,
    pub jobs: Option<usize>,
    pub point: Option<usize>,
    pub force: bool,
    pub quiet: bool,
    pub slurm: Option<SlurmOptions>,
    pub submit: bool,
}

pub(crate) fn sweep(args: SweepArgs, interrupt: &Interrupt) -> Result<(), Failure> {
    if let Some(k) = args.point {
        return run_point(Path::new(&args.case), k, interrupt);
    }
    let folder = if Path::new(&args.case).is_dir() {
        if !args.set.is_empty() || args.zip || args.output.is_some() {
            return Err(
                "a sweep folder is resumed as it is: --set, --zip and -o go with a case \
                        file"
                    .into(),
            );
        }
        SweepFolder::open(Path::new(&args.case))?
    } else {
        prepare(&args)?
    };
    let complete = (0..folder.len())
        .filter(|&k| folder.state(k) == PointState::Completed)
        .count();
    if !args.quiet {
        out!(
            "{}: {} points ({complete} complete) in {}",
            folder.manifest.name,
            folder.len(),
            folder.dir.display()
        );
    }
    match args.slurm {
        Some(opts) => slurm(&folder, &opts, args.submit, complete),
        None => local(&folder, args.jobs, args.quiet, interrupt),
    }
}

fn prepare(args: &SweepArgs) -> Result<SweepFolder, Failure> {
    let text = std::fs::read_to_string(&args.case)
        .map_err(|e| format!("cannot read {}: {e}", args.case))?;
    let parameters = args
        .set
        .iter()
        .map(|s| Parameter::from_arg(s))
        .collect::<Result<Vec<_>, _>>()?;
    let dir = args
        .output
        .clone()
        .unwrap_or_else(|| format!("{}-sweep", stem(&args.case)));
    let input = SweepInput {
        case_path: &args.case,
        case_text: &text,
        parameters,
        zip: args.zip,
        many: args.force,
    };
    Ok(SweepFolder::prepare(Path::new(&dir), &input)?.0)
}

fn local(
    folder: &SweepFolder,
    jobs: Option<usize>,
    quiet: bool,
    interrupt: &Interrupt,
) -> Result<(), Failure> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = jobs.unwrap_or(cores);
    if jobs == 0 {
        return Err(SweepError::parameter("--jobs", 0, "at least 1").into());
    }
    let opts = LocalOptions {
        exe: std::env::current_exe().map_err(|e| format!("cannot find this program: {e}"))?,
        jobs,
        stop: interrupt.stop.clone(),
        progress: !quiet,
    };
    let report = run_points(folder, &opts)?;
    let merged = merge(folder, &folder.merged_path())?;
    if !quiet {
        say_how_it_went(folder, &report, &merged, jobs);
    }
    if report.interrupted > 0 {
        return Err(Failure {
            code: interrupt.exit_code(130),
            message: format!(
                "interrupted: {} points not run or stopped; rerun `wingdyn sweep {}` to resume",
                report.interrupted,
                folder.dir.display()
            ),
        });
    }
    if !merged.incomplete.is_empty() {
        let list: Vec<String> = merged
            .incomplete
            .iter()
            .map(|(k, word, why)| {
                format!(
                    "point {k} {word}{}",
                    if why.is_empty() {
                        String::new()
                    } else {
                        format!(": {why}")
                    }
                )
            })
            .collect();
        return Err(format!(
            "{} of {} points did not complete ({}); their logs are in {}/points",
            merged.incomplete.len(),
            folder.len(),
            list.join("; "),
            folder.dir.display()
        )
        .into());
    }
    Ok(())
}

fn say_how_it_went(folder: &SweepFolder, r: &LocalReport, m: &MergeReport, jobs: usize) {
    let rate = if r.wall > 0.0 {
        format!(", {:.1} points per minute", r.ran as f64 * 60.0 / r.wall)
    } else {
        String::new()
    };
    out!(
        "ran {} points ({} already complete) on {jobs} at once in {:.1} s{rate}; {} of {} complete -> {}",
        r.ran,
        r.skipped,
        r.wall,
        m.completed,
        folder.len(),
        folder.merged_path().display()
    );
}

fn slurm(
    folder: &SweepFolder,
    opts: &SlurmOptions,
    submit_now: bool,
    complete: usize,
) -> Result<(), Failure> {
    if complete == folder.len() {
        return Err(format!(
            "every point of {} is complete: nothing to submit (`wingdyn merge {}` merges them)",
            folder.dir.display(),
            folder.dir.display()
        )
        .into());
    }
    let scripts = write_scripts(folder, opts)?;
    out!(
        "{} points as a job array: {} (merge: {}); submit with {}",
        scripts.points,
        scripts.array.display(),
        scripts.merge.display(),
        scripts.submit.display()
    );
    if submit_now {
        let (array, merge) = submit(&scripts)?;
        out!("submitted: array job {array}, merge job {merge} (after the array)");
    }
    Ok(())
}

/// Run point `k` of the sweep in `dir` into its file (a complete file is kept).
fn run_point(dir: &Path, k: usize, interrupt: &Interrupt) -> Result<(), Failure> {
    let folder = SweepFolder::open(dir)?;
    folder.check_point(k)?;
    let file = folder.file_path(k);
    if folder.state(k) == PointState::Completed {
        out!("point {k} is complete: {}", file.display());
        return Ok(());
    }
    let case = folder.case_path(k).to_string_lossy().into_owned();
    out!(
        "point {k} of {}: {}",
        folder.len(),
        folder.manifest.points[k].label
    );
    // A failed or interrupted point's file, or a killed one's `.partial`, is
    // replaced: the point reruns from its start.
    super::run::run(
        &case,
        Some(file.to_string_lossy().into_owned()),
        &Overrides::default(),
        (false, true),
        interrupt,
    )
}

/// `wingdyn merge DIR [-o FILE]`.
pub(crate) fn merge_command(dir: &str, output: Option<String>) -> Result<(), Failure> {
    let folder = SweepFolder::open(Path::new(dir))?;
    let target = output.map_or_else(|| folder.merged_path(), PathBuf::from);
    let report = merge(&folder, &target)?;
    out!(
        "{} of {} points complete -> {}",
        report.completed,
        folder.len(),
        target.display()
    );
    for (k, word, why) in &report.incomplete {
        out!("  point {k}: {word} {why}");
    }
    Ok(())
}
