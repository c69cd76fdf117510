//! `wingdyn compare`: every formulation x backend pair that can run the case,
//! against a tight reference, as a table, JSON or an HDF5 group.
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use wingdyn::analysis::compare::{
    all_backends, all_formulations, compare as compare_pairs, compare_at_accuracy, format_table,
    reference_formulation, sensible, CompareError, Watch,
};
use wingdyn::case::Overrides;

use super::signals::Interrupt;
use super::Failure;

/// One bar over the runs, its message the current run and its simulated time.
struct Bar<'a> {
    bar: ProgressBar,
    name: String,
    t_end: f64,
    interrupt: &'a Interrupt,
}

impl Watch for Bar<'_> {
    fn pair(&mut self, k: usize, n: usize, name: &str) {
        self.bar.set_length(n as u64);
        self.bar.set_position(k as u64);
        self.name = name.to_string();
        self.bar.set_message(name.to_string());
    }
    fn progress(&mut self, t: f64) {
        self.bar
            .set_message(format!("{}: t = {t:.3} of {} s", self.name, self.t_end));
    }
    fn stop_requested(&self) -> bool {
        self.interrupt.requested()
    }
}

/// `(rtol, rk4_dt, ref_rtol, accuracy)`: the tolerance of the adaptive backends, the
/// step of RK4, the tolerance of the reference, and the error to match (`--accuracy`).
type Accuracy = (f64, f64, f64, Option<f64>);

pub(crate) fn compare(
    case_path: &str,
    (rtol, rk4_dt, ref_rtol, accuracy): Accuracy,
    t_end: Option<f64>,
    json: bool,
    output: Option<(String, bool)>,
    interrupt: &Interrupt,
) -> Result<(), Failure> {
    if let Some((path, force)) = &output {
        super::check_output(path, case_path, *force)?;
    }
    let force = output.as_ref().is_some_and(|(_, f)| *f);
    let output = output.map(|(p, _)| p);
    for (field, v) in [
        ("--rtol", rtol),
        ("--rk4-dt", rk4_dt),
        ("--ref-rtol", ref_rtol),
        ("--accuracy", accuracy.unwrap_or(1.0)),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(format!("invalid {field} = {v}: allowed a finite number > 0").into());
        }
    }
    let overrides = Overrides {
        t_end,
        ..Overrides::default()
    };
    let plan = super::run::plan(case_path, &overrides)?;
    let Some(structure) = plan.structure() else {
        return Err(
            "compare takes cases with a structure ([wing] or [system]); this one is \
                    aerodynamics-only"
                .into(),
        );
    };
    let case = &structure.case;
    let pairs: Vec<_> = all_formulations()
        .into_iter()
        .flat_map(|f| all_backends(rtol, rk4_dt).into_iter().map(move |b| (f, b)))
        .filter(|(f, b)| sensible(f, b))
        .collect();
    // Drawn only when stderr is a terminal.
    let bar =
        ProgressBar::with_draw_target(Some(pairs.len() as u64 + 1), ProgressDrawTarget::stderr());
    if let Ok(style) =
        ProgressStyle::with_template("run {pos}/{len} {bar:20} {msg}, wall {elapsed_precise}")
    {
        bar.set_style(style);
    }
    let mut watch = Bar {
        bar,
        name: String::new(),
        t_end: case.solver.t_end,
        interrupt,
    };
    let rows = match accuracy {
        Some(target) => compare_at_accuracy(
            case,
            &all_formulations(),
            (ref_rtol, rk4_dt),
            target,
            &mut watch,
        ),
        None => compare_pairs(case, &pairs, ref_rtol, &mut watch),
    };
    watch.bar.finish_and_clear();
    let rows = rows.map_err(|e| match e {
        CompareError::Interrupted { .. } => Failure {
            code: interrupt.exit_code(130),
            message: format!("compare {e}: nothing written"),
        },
        CompareError::Case(m) => m.into(),
    })?;
    if json {
        out!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        let matched = accuracy.map_or(String::new(), |a| {
            format!("; each pair at the loosest tolerance within max|dq| <= {a:e}")
        });
        out!(
            "{}: t_end = {} s, reference: {} / dopri5 at rtol {ref_rtol:e}{matched}",
            plan.name,
            case.solver.t_end,
            reference_formulation(case)?.name()
        );
        out!("{}", format_table(&rows));
    }
    if let Some(path) = output {
        #[cfg(feature = "hdf5")]
        wingdyn::io::partial::write_whole(std::path::Path::new(&path), force, |written| {
            wingdyn::io::writer::write_compare(written, &plan.text, &rows)
        })?;
        #[cfg(not(feature = "hdf5"))]
        {
            let _ = force;
            return Err(format!("cannot write {path}: built without the hdf5 feature").into());
        }
    }
    Ok(())
}
