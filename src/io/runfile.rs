//! A plan run into an HDF5 file (docs/output.md), with a progress bar and an
//! interrupt flag. The run writes `OUT.partial` and renames it to `OUT` when it ends
//! ([`super::partial`]). Whatever happens, the file is closed valid, with its
//! `status` (`completed`, `failed`, `interrupted`) and `stop_reason` from the run's
//! [`StopReason`].
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use super::aero_file::AeroWriter;
use super::partial::PartialFile;
use super::writer::{h5_message, set_num_attr, set_text_attr, H5Writer};
use crate::case::{Plan, PlanKind, PrescribedPlan, StructurePlan};
use crate::formulation::modes::ModalProjection;
use crate::formulation::JointCoordinates;
use crate::run::{run, run_prescribed, Ended, Sink, StopReason};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How to run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Show a progress bar on stderr (drawn only when stderr is a terminal).
    pub progress: bool,
    /// Set to stop the run after the current step (SIGINT).
    pub stop: Option<Arc<AtomicBool>>,
    /// Replace a `.partial` file a killed run left behind (`--force`).
    pub replace_stale: bool,
}

/// The output file could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {message}")]
pub struct OutputError {
    /// File.
    pub path: String,
    /// Cause.
    pub message: String,
}

/// Progress bar and interrupt flag around the sink that keeps the records.
struct Live<'a, W> {
    writer: &'a mut W,
    bar: Option<ProgressBar>,
    stop: Option<Arc<AtomicBool>>,
}

impl<R, W: Sink<R>> Sink<R> for Live<'_, W> {
    fn record(&mut self, r: &R) -> Result<(), String> {
        self.writer.record(r)
    }

    fn progress(&mut self, t: f64, steps: usize) {
        // A hidden bar (stderr not a terminal) shows nothing: no message to format.
        if let Some(b) = self.bar.as_ref().filter(|b| !b.is_hidden()) {
            b.set_position((t * 1e3).round() as u64);
            b.set_message(format!("t = {t:.3} s, {steps} steps"));
        }
    }

    fn spin_up(&mut self, done: usize, total: usize) {
        if let Some(b) = &self.bar {
            b.set_message(format!("spin-up: wake step {done} of {total}"));
        }
    }

    fn warn(&mut self, message: &str) {
        // A hidden bar (stderr not a terminal) drops what it is asked to print.
        match &self.bar {
            Some(b) if !b.is_hidden() => b.println(format!("warning: {message}")),
            _ => eprintln!("warning: {message}"),
        }
    }

    fn stop_requested(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
    }
}

fn progress_bar(opts: &RunOptions, t_end: f64) -> Option<ProgressBar> {
    opts.progress.then(|| {
        let b = ProgressBar::with_draw_target(
            Some((t_end * 1e3).round() as u64),
            ProgressDrawTarget::stderr(),
        );
        if let Ok(style) = ProgressStyle::with_template(
            "{bar:30} {percent:>3}% {msg}, wall {elapsed_precise}, left {eta_precise}",
        ) {
            b.set_style(style);
        }
        b
    })
}

/// Run `plan` into the HDF5 file `path` (an XDMF file beside it for ParaView when
/// the run has a lattice). The run's end, completed or not, is in the returned
/// [`Ended`] and in the file; an error means the file could not be written.
pub fn run_to_hdf5(plan: &Plan, path: &str, opts: &RunOptions) -> Result<Ended, OutputError> {
    let out_err = |message: String| OutputError {
        path: path.into(),
        message,
    };
    let target = std::path::Path::new(path);
    let partial = PartialFile::claim(target, opts.replace_stale)?;
    let written = partial.path().to_string_lossy().into_owned();
    let ended = match &plan.kind {
        PlanKind::Prescribed(p) => run_prescribed_file(plan, p, &written, opts),
        PlanKind::Structure(s) | PlanKind::Coupled(s, _) => {
            run_structure_file(plan, s, &written, opts).map_err(|e| h5_message(&e))
        }
    };
    // Whatever it holds, the file goes where it was asked for; a file HDF5 never
    // wrote to is removed instead.
    let started = std::fs::metadata(partial.path()).is_ok_and(|m| m.len() > 0);
    if started {
        partial.publish()?;
    } else {
        let _ = std::fs::remove_file(partial.path());
    }
    let ended = ended.map_err(out_err)?;
    if !matches!(plan.kind, PlanKind::Structure(_)) {
        // The lattice and wake for ParaView, also for a run that stopped early. A run
        // that failed may have recorded too little for one: its own error is the one
        // reported, the missing XDMF only noted.
        if let Err(e) = super::xdmf::write_xdmf(target, &target.with_extension("xdmf")) {
            if ended.stop.completed() {
                return Err(out_err(e.to_string()));
            }
            eprintln!("note: no XDMF file for the failed run ({e})");
        }
    }
    Ok(ended)
}

fn run_structure_file(
    plan: &Plan,
    s: &StructurePlan,
    path: &str,
    opts: &RunOptions,
) -> hdf5::Result<Ended> {
    let mut w = structure_writer(plan, s, path)?;
    let mut live = Live {
        writer: &mut w,
        bar: progress_bar(opts, s.case.solver.t_end),
        stop: opts.stop.clone(),
    };
    let ended = run(plan, &mut live);
    if let Some(b) = &live.bar {
        b.finish_and_clear();
    }
    let closed = close_structure_file(&mut w, &ended);
    with_close(ended, closed)
}

/// The run's end, after closing its file: a run that failed (a full disk, say)
/// reports its own error, and that its end could not be recorded either is a note;
/// for any other run, a file that could not be closed is the error.
fn with_close(ended: Ended, closed: hdf5::Result<()>) -> hdf5::Result<Ended> {
    match (closed, &ended.stop) {
        (Ok(()), _) => Ok(ended),
        (Err(e), StopReason::Failed { .. }) => {
            eprintln!(
                "note: the end of the failed run could not be recorded ({})",
                h5_message(&e)
            );
            Ok(ended)
        }
        (Err(e), _) => Err(e),
    }
}

/// Record the run's warnings, status and statistics.
fn close_structure_file(w: &mut H5Writer, ended: &Ended) -> hdf5::Result<()> {
    if !ended.summary.warnings.is_empty() {
        let g = w.file().group("diagnostics")?;
        set_text_attr(&g, "warnings", &ended.summary.warnings.join("\n"))?;
    }
    w.finish(
        ended.stop.status(),
        &ended.stop.describe(),
        Some((ended.summary.stats, ended.summary.wall)),
    )
}

/// The writer of a run with a structure, its `/case` metadata and the groups of
/// what the run records.
fn structure_writer(plan: &Plan, s: &StructurePlan, path: &str) -> hdf5::Result<H5Writer> {
    let (case, model) = (&s.case, &s.model);
    let mut meta = vec![
        ("name", plan.name.clone()),
        ("formulation", case.solver.formulation.name().to_string()),
        ("backend", case.solver.backend.name().to_string()),
        ("backend_options", format!("{:?}", case.solver.backend)),
    ];
    if case.aero.is_some() {
        meta.push(("coupling", format!("{:?}", case.coupling)));
    }
    let mut w = H5Writer::create(
        path,
        &plan.text,
        &meta,
        model.nq(),
        model.ndof(),
        plan.output.flush_every,
    )?;
    let g = w.file().group("case")?;
    let b = case.solver.backend;
    let numbers = [
        ("rtol", b.rtol()),
        ("atol", b.atol()),
        ("t_end", Some(case.solver.t_end)),
        ("output_dt", Some(case.solver.output_dt)),
        ("aero_dt", plan.coupled_aero().map(|a| a.dt)),
    ];
    for (k, v) in numbers {
        if let Some(v) = v {
            set_num_attr(&g, k, v)?;
        }
    }
    if !model.drives.is_empty() {
        let labels: Vec<String> = model
            .drives
            .iter()
            .map(|d| format!("{}.{}", d.name, ["x", "y", "z"][d.axis]))
            .collect();
        w.add_drives(&labels)?;
    }
    if let Some(slot) = model.tip_slot() {
        w.add_tip(slot)?;
    }
    if model.ndof() > 0 {
        w.add_joint_loads(model)?;
    }
    // Modes (and the modal amplitudes) are those of the joint-coordinate
    // linearization: an open tree without drives. A closed loop or a driven system
    // runs without them.
    let count = case.coupling.modes.min(model.ndof());
    if let (true, Some(all)) = (count > 0, &s.modes) {
        let md = all
            .as_ref()
            .map_err(|e| hdf5::Error::from(e.to_string().as_str()))?
            .first(count);
        w.write_modes(&md)?;
        let mut jc = JointCoordinates::new(model.clone())
            .map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
        let proj = ModalProjection::new(&mut jc, &md);
        w.add_modal(&md, proj)?;
    }
    if let Some(a) = plan.coupled_aero() {
        let shape: Vec<[usize; 2]> = a.uvlm.dims().iter().map(|d| [d.nc, d.ns]).collect();
        let ground = a.config.ground.as_ref().map(|g| g.height);
        w.add_aero(&shape, model.bodies.len(), ground)?;
    }
    // Readable from the start: the metadata on disk before the first record.
    w.flush()?;
    Ok(w)
}

/// Run an aerodynamics-only plan into its file, step by step, completed or not.
fn run_prescribed_file(
    plan: &Plan,
    p: &PrescribedPlan,
    path: &str,
    opts: &RunOptions,
) -> Result<Ended, String> {
    let mut w = AeroWriter::create(
        path,
        (&plan.text, &plan.name),
        p.dt,
        p.uvlm.dims(),
        plan.output.flush_every,
    )
    .map_err(|e| h5_message(&e))?;
    let mut live = Live {
        writer: &mut w,
        bar: progress_bar(opts, plan.t_end()),
        stop: opts.stop.clone(),
    };
    let (ended, _) = run_prescribed(p, &mut live);
    if let Some(b) = &live.bar {
        b.finish_and_clear();
    }
    let closed = w.finish(&ended.stop);
    with_close(ended, closed).map_err(|e| h5_message(&e))
}
