//! A sweep on this machine: each point that is not complete runs as a child
//! process, `wingdyn sweep DIR --point K` (the command a Slurm task runs), its
//! output to the point's log, as many at once as asked.
//!
//! The children run in their own process group, so a terminal's Ctrl-C reaches the
//! sweep alone; it forwards one SIGINT to each running point (which stops after its
//! step with a valid file, as `wingdyn run` does) and starts no more. A second
//! signal ends the sweep at once; the points already told to stop still do.
use std::collections::VecDeque;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::folder::{PointState, SweepFolder};
use super::SweepError;

/// How to run the points.
pub struct LocalOptions {
    /// The wingdyn executable the points run with.
    pub exe: PathBuf,
    /// Points at once.
    pub jobs: usize,
    /// Set by the first SIGINT or SIGTERM.
    pub stop: Arc<AtomicBool>,
    /// Draw the progress bar (on a terminal).
    pub progress: bool,
}

/// How the points went.
#[derive(Debug, Clone, Default)]
pub struct LocalReport {
    /// Points run now.
    pub ran: usize,
    /// Points whose files were already complete.
    pub skipped: usize,
    /// Points whose run did not complete: (point, exit code).
    pub failed: Vec<(usize, i32)>,
    /// Points not started or stopped because of an interrupt.
    pub interrupted: usize,
    /// Wall time (s).
    pub wall: f64,
}

/// Threads each point's UVLM may use: the cores shared among the points running
/// at once (a user's own `RAYON_NUM_THREADS` wins).
fn threads_per_point(jobs: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    (cores / jobs.max(1)).max(1)
}

fn spawn(folder: &SweepFolder, k: usize, opts: &LocalOptions) -> Result<Child, SweepError> {
    let log_path = folder.log_path(k);
    let log = std::fs::File::create(&log_path).map_err(|e| SweepError::folder(&log_path, e))?;
    let err_log = log
        .try_clone()
        .map_err(|e| SweepError::folder(&log_path, e))?;
    let mut cmd = Command::new(&opts.exe);
    cmd.arg("sweep")
        .arg(&folder.dir)
        .arg("--point")
        .arg(k.to_string())
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(err_log)
        .process_group(0);
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        cmd.env(
            "RAYON_NUM_THREADS",
            threads_per_point(opts.jobs).to_string(),
        );
    }
    cmd.spawn()
        .map_err(|e| SweepError::folder(&opts.exe, format!("cannot start a point: {e}")))
}

fn progress_bar(total: usize, shown: bool) -> indicatif::ProgressBar {
    if !shown {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(total as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{bar:30} {pos}/{len} points {msg} [{elapsed_precise}, ~{eta_precise} left]",
    ) {
        bar.set_style(style);
    }
    bar
}

/// Run every point of `folder` that is not complete.
pub fn run_points(folder: &SweepFolder, opts: &LocalOptions) -> Result<LocalReport, SweepError> {
    let start = Instant::now();
    let mut report = LocalReport::default();
    let mut queue: VecDeque<usize> = VecDeque::new();
    for k in 0..folder.len() {
        match folder.state(k) {
            PointState::Completed => report.skipped += 1,
            _ => queue.push_back(k),
        }
    }
    let bar = progress_bar(queue.len(), opts.progress);
    let mut running: Vec<(usize, Child)> = Vec::new();
    let mut told_to_stop = false;
    loop {
        if opts.stop.load(Ordering::Relaxed) && !told_to_stop {
            told_to_stop = true;
            for (_, child) in &running {
                // SAFETY: kill(2) on a child we started and have not yet waited for.
                unsafe {
                    libc::kill(child.id() as libc::pid_t, libc::SIGINT);
                }
            }
            report.interrupted += queue.len();
            queue.clear();
        }
        while running.len() < opts.jobs.max(1) {
            let Some(k) = queue.pop_front() else { break };
            running.push((k, spawn(folder, k, opts)?));
        }
        let mut still = Vec::with_capacity(running.len());
        for (k, mut child) in running {
            match child.try_wait() {
                Ok(None) => still.push((k, child)),
                Ok(Some(status)) => {
                    report.ran += 1;
                    bar.inc(1);
                    let code = status.code().unwrap_or(-1);
                    if code == 130 || code == 143 {
                        report.interrupted += 1;
                    } else if code != 0 {
                        report.failed.push((k, code));
                        bar.println(format!(
                            "point {k} [{}] failed (exit {code}): see {}",
                            folder.manifest.points[k].label,
                            folder.log_path(k).display()
                        ));
                    }
                    bar.set_message(format!("({} failed)", report.failed.len()));
                }
                Err(e) => {
                    return Err(SweepError::folder(
                        &folder.log_path(k),
                        format!("waiting for point {k}: {e}"),
                    ));
                }
            }
        }
        running = still;
        if running.is_empty() && queue.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(40));
    }
    bar.finish_and_clear();
    report.wall = start.elapsed().as_secs_f64();
    Ok(report)
}
