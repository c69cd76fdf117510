//! `wingdyn run`: plan the case, run it into a file, and say how it ended.
use wingdyn::case::{BackendConfig, CaseFile, Overrides, Plan, PlanKind, DEFAULT_RK4_DT};
use wingdyn::run::Ended;

use super::signals::Interrupt;
use super::{stem, Failure};

/// The plan `wingdyn run` and `wingdyn check` build from a case file: the kind
/// decided, the overrides applied, validated and built once.
pub(crate) fn plan(case_path: &str, overrides: &Overrides) -> Result<Plan, Failure> {
    let (mut file, text) = CaseFile::read(case_path)?;
    overrides.apply(&mut file)?;
    Ok(Plan::build(file, &text, &stem(case_path))?)
}

pub(crate) fn run(
    case_path: &str,
    output: Option<String>,
    overrides: &Overrides,
    (quiet, force): (bool, bool),
    interrupt: &Interrupt,
) -> Result<(), Failure> {
    let plan = plan(case_path, overrides)?;
    let path = output.unwrap_or_else(|| plan.output.path.clone());
    super::check_output(&path, case_path, force)?;
    if let (Some(BackendConfig::Rk4 { .. }), Some(s)) = (&overrides.backend, plan.structure()) {
        if let BackendConfig::Rk4 { dt } = s.case.solver.backend {
            // A fixed step given on the command line has no step of its own: say which.
            eprintln!(
                "note: --backend rk4 steps at dt = {dt} s (the case's own rk4 step, else \
                 the default {DEFAULT_RK4_DT} s; set solver.backend = {{ kind = \"rk4\", dt = ... }} \
                 to choose)"
            );
        }
    }
    let ended = run_into(&plan, &path, (quiet, force), interrupt)?;
    if !ended.stop.completed() {
        let t = ended.stop.time();
        return Err(Failure {
            code: interrupt.exit_code(ended.stop.exit_code()),
            message: format!(
                "{} (records up to t = {t} are in {path})",
                ended.stop.describe()
            ),
        });
    }
    if !quiet {
        summary(&plan, &ended, &path);
    }
    Ok(())
}

#[cfg(feature = "hdf5")]
fn run_into(
    plan: &Plan,
    path: &str,
    (quiet, force): (bool, bool),
    interrupt: &Interrupt,
) -> Result<Ended, Failure> {
    use wingdyn::io::runfile::{run_to_hdf5, RunOptions};
    let opts = RunOptions {
        progress: !quiet,
        stop: Some(interrupt.stop.clone()),
        replace_stale: force,
    };
    Ok(run_to_hdf5(plan, path, &opts)?)
}

/// Without HDF5 the records go nowhere: the run prints its summary only.
#[cfg(not(feature = "hdf5"))]
fn run_into(
    plan: &Plan,
    _path: &str,
    _quiet_force: (bool, bool),
    interrupt: &Interrupt,
) -> Result<Ended, Failure> {
    struct Discard<'a>(&'a Interrupt);
    impl<R> wingdyn::run::Sink<R> for Discard<'_> {
        fn record(&mut self, _r: &R) -> Result<(), String> {
            Ok(())
        }
        fn warn(&mut self, message: &str) {
            eprintln!("warning: {message}");
        }
        fn stop_requested(&self) -> bool {
            self.0.requested()
        }
    }
    let mut sink = Discard(interrupt);
    Ok(match &plan.kind {
        PlanKind::Prescribed(p) => wingdyn::run::run_prescribed(p, &mut sink).0,
        _ => wingdyn::run::run(plan, &mut sink),
    })
}

fn summary(plan: &Plan, ended: &Ended, path: &str) {
    let s = &ended.summary;
    let written = if cfg!(feature = "hdf5") {
        format!("-> {path}")
    } else {
        "(built without HDF5: nothing written)".into()
    };
    match &plan.kind {
        PlanKind::Prescribed(p) => out!(
            "{}: aero only, {} steps of {:.4e} s, wall {:.3} s {written}",
            plan.name,
            p.steps,
            p.dt,
            s.wall
        ),
        PlanKind::Structure(st) | PlanKind::Coupled(st, _) => {
            let case = &st.case;
            out!(
                "{}: {} / {}{}, t_end = {} s, {} records {written}; {} steps ({} rejected), {} f evals, wall {:.3} s (real-time factor {:.2})",
                plan.name,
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
    }
}
