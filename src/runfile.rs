//! What `wingdyn run` does with a structural or coupled case: run it into an HDF5
//! file (docs/output.md), with a progress bar and an interrupt flag. Whatever
//! happens, the file is closed valid, with its `status` (`completed`, `failed`,
//! `interrupted`) and `stop_reason`.
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::case::Case;
use crate::driver::{coupled_parts, run_case, DriverError};
use crate::formulation::JointCoordinates;
use crate::modes::{modes, ModalProjection};
use crate::output::H5Writer;
use crate::sim::{Record, RunError, Sink, Summary};

/// How to run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Show a progress bar on stderr (drawn only when stderr is a terminal).
    pub progress: bool,
    /// Set to stop the run after the current step (SIGINT).
    pub stop: Option<Arc<AtomicBool>>,
}

/// A run into a file that did not complete.
#[derive(Debug, thiserror::Error)]
pub enum RunFileError {
    /// The case could not be prepared (nothing was run).
    #[error(transparent)]
    Setup(#[from] DriverError),
    /// The output file could not be written.
    #[error("cannot write {path}: {message}")]
    Output {
        /// File.
        path: String,
        /// Cause.
        message: String,
    },
    /// The run stopped early; the file holds every step up to the last flush.
    #[error("{error} (records up to t = {t} are in {path})")]
    Run {
        /// Why.
        error: DriverError,
        /// Last time recorded.
        t: f64,
        /// File.
        path: String,
    },
}

impl RunFileError {
    /// Whether the run was interrupted (SIGINT) rather than failed.
    pub fn interrupted(&self) -> bool {
        matches!(
            self,
            Self::Run {
                error: DriverError::Run(RunError::Interrupted { .. }),
                ..
            }
        )
    }
}

struct Live<'a> {
    writer: &'a mut H5Writer,
    bar: Option<ProgressBar>,
    stop: Option<Arc<AtomicBool>>,
    last_t: f64,
}

impl Sink for Live<'_> {
    fn record(&mut self, r: &Record) -> Result<(), String> {
        self.last_t = r.t;
        self.writer.record(r)
    }

    fn progress(&mut self, t: f64, steps: usize) {
        if let Some(b) = &self.bar {
            b.set_position((t * 1e3).round() as u64);
            b.set_message(format!("t = {t:.3} s, {steps} steps"));
        }
    }

    fn stop_requested(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
    }
}

/// Run `case` (its text `text`, written to `/case`) into the HDF5 file `path`.
pub fn run_to_hdf5(
    case: &Case,
    text: &str,
    path: &str,
    opts: &RunOptions,
) -> Result<Summary, RunFileError> {
    let out_err = |e: hdf5::Error| RunFileError::Output {
        path: path.into(),
        message: e.to_string(),
    };
    let (model, _) = case.model().map_err(DriverError::from)?;
    let parts = coupled_parts(case, &model)?;
    let mut meta = vec![
        ("name", case.name.clone()),
        ("formulation", case.solver.formulation.name().to_string()),
        ("backend", case.solver.backend.name().to_string()),
        ("backend_options", format!("{:?}", case.solver.backend)),
    ];
    if case.aero.is_some() {
        meta.push(("coupling", format!("{:?}", case.coupling)));
    }
    let mut w = H5Writer::create(
        path,
        text,
        &meta,
        model.nq(),
        model.ndof(),
        case.output.flush_every,
    )
    .map_err(out_err)?;
    {
        use crate::output::set_num_attr;
        let g = w.file().group("case").map_err(out_err)?;
        let b = case.solver.backend;
        let numbers = [
            ("rtol", b.rtol()),
            ("atol", b.atol()),
            ("t_end", Some(case.solver.t_end)),
            ("output_dt", Some(case.solver.output_dt)),
            ("aero_dt", parts.as_ref().map(|(a, _)| a.dt())),
        ];
        for (k, v) in numbers {
            if let Some(v) = v {
                set_num_attr(&g, k, v).map_err(out_err)?;
            }
        }
    }
    if !model.drives.is_empty() {
        let labels: Vec<String> = model
            .drives
            .iter()
            .map(|d| format!("{}.{}", d.name, ["x", "y", "z"][d.axis]))
            .collect();
        w.add_drives(&labels).map_err(out_err)?;
    }
    if let Some(tip) = model.bodies.last() {
        w.add_tip(tip.generators[0]).map_err(out_err)?;
    }
    // Modes (and the modal amplitudes) are those of the joint-coordinate
    // linearization: an open tree without drives. A closed loop or a driven system
    // runs without them.
    let count = case.coupling.modes.min(model.ndof());
    let tree = (count > 0)
        .then(|| JointCoordinates::new(model.clone()).ok())
        .flatten();
    if let Some(mut jc) = tree {
        let md = modes(&mut jc, count).map_err(DriverError::from)?;
        w.write_modes(&md).map_err(out_err)?;
        let proj = ModalProjection::new(&mut jc, &md);
        w.add_modal(&md, proj).map_err(out_err)?;
    }
    if let Some((aero, _)) = &parts {
        let shape: Vec<[usize; 2]> = aero.dims().iter().map(|d| [d.nc, d.ns]).collect();
        let ground = case
            .aero
            .as_ref()
            .and_then(|a| a.ground.as_ref().map(|g| g.height));
        w.add_aero(&shape, model.bodies.len(), ground)
            .map_err(out_err)?;
    }
    let bar = opts.progress.then(|| {
        let b = ProgressBar::with_draw_target(
            Some((case.solver.t_end * 1e3).round() as u64),
            ProgressDrawTarget::stderr(),
        );
        if let Ok(style) = ProgressStyle::with_template(
            "{bar:30} {percent:>3}% {msg}, wall {elapsed_precise}, left {eta_precise}",
        ) {
            b.set_style(style);
        }
        b
    });
    let mut live = Live {
        writer: &mut w,
        bar,
        stop: opts.stop.clone(),
        last_t: 0.0,
    };
    let result = run_case(case, &mut live);
    if let Some(b) = &live.bar {
        b.finish_and_clear();
    }
    let last_t = live.last_t;
    let (status, reason, stats) = match &result {
        Ok(s) => (
            "completed",
            format!("reached t_end = {}", case.solver.t_end),
            Some(s.stats),
        ),
        Err(DriverError::Run(RunError::Interrupted { t })) => (
            "interrupted",
            format!("interrupted (SIGINT) at t = {t}"),
            None,
        ),
        Err(e) => ("failed", e.to_string(), None),
    };
    w.finish(status, &reason, stats).map_err(out_err)?;
    drop(w);
    if parts.is_some() {
        // The lattice and wake for ParaView, also for a run that stopped early.
        let h5 = std::path::Path::new(path);
        crate::xdmf::write_xdmf(h5, &h5.with_extension("xdmf")).map_err(|e| {
            RunFileError::Output {
                path: path.into(),
                message: e.to_string(),
            }
        })?;
    }
    result.map_err(|error| RunFileError::Run {
        error,
        t: last_t,
        path: path.into(),
    })
}
