//! `wingdyn compare`: every sensible formulation x backend pair on one case, against a
//! tight reference run, in one table.
use std::time::Instant;

use serde::Serialize;

use crate::case::{BackendConfig, Case};
use crate::formulation::{FormulationKind, JointCoordinates};
use crate::run::{run_case, Record, Sink, Summary};

/// What a comparison reports as it goes, and how it is stopped.
pub trait Watch {
    /// Run `k` of `n` starts (0: the reference), named `name`.
    fn pair(&mut self, _k: usize, _n: usize, _name: &str) {}
    /// The current run reached `t` (s).
    fn progress(&mut self, _t: f64) {}
    /// Whether to stop after the current step of the current run.
    fn stop_requested(&self) -> bool {
        false
    }
}

/// No progress, never stopped.
impl Watch for () {}

/// A run's records, its progress and interrupt passed to the watch.
struct Collect<'a> {
    records: Vec<Record>,
    watch: &'a mut dyn Watch,
}

impl Sink for Collect<'_> {
    fn record(&mut self, r: &Record) -> Result<(), String> {
        self.records.push(r.clone());
        Ok(())
    }
    fn progress(&mut self, t: f64, _steps: usize) {
        self.watch.progress(t);
    }
    fn stop_requested(&self) -> bool {
        self.watch.stop_requested()
    }
}

/// The comparison was stopped (an interrupt) after `done` of its runs.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// The reference or the case could not run.
    #[error("{0}")]
    Case(String),
    /// Stopped by the watch.
    #[error("interrupted after {done} of {total} runs")]
    Interrupted {
        /// Runs finished (the reference counts).
        done: usize,
        /// Runs planned.
        total: usize,
    },
}

/// One row of the comparison.
#[derive(Debug, Clone, Serialize)]
pub struct CompareRow {
    /// Formulation name.
    pub formulation: String,
    /// Backend name.
    pub backend: String,
    /// Relative tolerance asked (NaN for fixed-step methods).
    pub rtol: f64,
    /// Wall time (s).
    pub wall_s: f64,
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand side / residual evaluations.
    pub f_evals: usize,
    /// Jacobian evaluations.
    pub jac_evals: usize,
    /// Max |Phi| over the outputs.
    pub max_phi: f64,
    /// Max |Phi_q q' + Phi_t| over the outputs.
    pub max_phi_dot: f64,
    /// Max |E(t) + dissipated(t) - prescribed work(t) - air work(t) - E(0)| /
    /// max(|E(0)|, kinetic scale) over the outputs.
    pub energy_error: f64,
    /// Max over outputs and coordinates of |q - q_ref| (m), q_ref the tightest run.
    pub max_diff: f64,
    /// Why the pair did not run (empty when it ran).
    pub error: String,
}

/// The formulation kinds compared by default (index-1 with projection).
pub fn all_formulations() -> Vec<FormulationKind> {
    FormulationKind::all()
}

/// The backends compared by default, at relative tolerance `rtol` (absolute
/// `rtol / 100`), RK4 at step `rk4_dt`.
pub fn all_backends(rtol: f64, rk4_dt: f64) -> Vec<BackendConfig> {
    BackendConfig::all((rtol, rtol * 1e-2), rk4_dt)
}

/// Whether a pair can run: the backend is in this build and its method takes the
/// formulation's form of equations (the method's own [`wingdyn_solver::Method::check_form`]).
pub fn sensible(f: &FormulationKind, b: &BackendConfig) -> bool {
    b.available() && b.check_form(f.form()).is_ok()
}

/// Largest |E(t) + D(t) - P(t) - E(0) - W(t)| over the run, relative to the energy
/// scale, where P is the work of the prescribed motions and W that of the air loads
/// in a coupled run (0 otherwise).
fn energy_error(recs: &[Record]) -> f64 {
    let Some(first) = recs.first() else {
        return f64::NAN;
    };
    let e0 = first.energy.total();
    let scale = recs
        .iter()
        .map(|r| r.energy.kinetic.abs().max(r.energy.spring.abs()))
        .fold(e0.abs().max(f64::MIN_POSITIVE), f64::max);
    recs.iter()
        .map(|r| {
            let work = r.aero.as_ref().map_or(0.0, |a| a.sample.work);
            (r.energy.total() + r.dissipated - r.prescribed_work - e0 - work).abs() / scale
        })
        .fold(0.0, f64::max)
}

fn run_one(case: &Case, watch: &mut dyn Watch) -> Result<(Vec<Record>, Summary, f64), String> {
    let mut sink = Collect {
        records: Vec::new(),
        watch,
    };
    let start = Instant::now();
    let s = run_case(case, &mut sink).map_err(|e| e.to_string())?;
    Ok((sink.records, s, start.elapsed().as_secs_f64()))
}

/// The reference run's formulation: joint coordinates, or index-1 with projection
/// for a model they cannot take (a closed loop or a driven point).
pub fn reference_formulation(case: &Case) -> Result<FormulationKind, String> {
    let (model, _) = case.model().map_err(|e| e.to_string())?;
    Ok(match JointCoordinates::new(model) {
        Ok(_) => FormulationKind::JointCoordinates,
        Err(_) => FormulationKind::Index1 {
            alpha: 0.0,
            beta: 0.0,
            projection: true,
        },
    })
}

/// Run the reference (Dopri5 at `ref_rtol`: joint coordinates, or index-1 with
/// projection for a model they cannot take, a closed loop or a driven point) and
/// every pair, telling `watch` as it goes.
pub fn compare(
    case: &Case,
    pairs: &[(FormulationKind, BackendConfig)],
    ref_rtol: f64,
    watch: &mut dyn Watch,
) -> Result<Vec<CompareRow>, CompareError> {
    let total = pairs.len() + 1;
    let refs = reference(case, ref_rtol, total, watch)?;
    let mut rows = Vec::new();
    for (k, (f, b)) in pairs.iter().enumerate() {
        watch.pair(k + 1, total, &format!("{} / {}", f.name(), b.name()));
        rows.push(run_pair(case, (f, b), &refs, watch));
        if watch.stop_requested() {
            return Err(CompareError::Interrupted { done: k + 1, total });
        }
    }
    Ok(rows)
}

/// The tolerances `compare --accuracy` tries, loosest first: relative tolerances
/// 1e-3 to 1e-10 (absolute 1/100 of them), and for the fixed-step backends the step
/// halved at each level from the given one.
pub const ACCURACY_LEVELS: usize = 8;

/// Work at matched accuracy: for each formulation and backend, the loosest of
/// [`ACCURACY_LEVELS`] tolerances (or fixed steps) whose run stays within `target`
/// (max |q - q_ref|) of the reference, as its row; a pair that reaches it at none
/// gives its tightest run's row with the reason in `error`.
pub fn compare_at_accuracy(
    case: &Case,
    formulations: &[FormulationKind],
    (ref_rtol, fixed_dt): (f64, f64),
    target: f64,
    watch: &mut dyn Watch,
) -> Result<Vec<CompareRow>, CompareError> {
    let ladder: Vec<Vec<BackendConfig>> = (0..ACCURACY_LEVELS)
        .map(|k| {
            let rtol = 1e-3 * 10f64.powi(-(k as i32));
            all_backends(rtol, fixed_dt * 0.5f64.powi(k as i32))
        })
        .collect();
    let kinds = ladder.first().map_or(0, Vec::len);
    let pairs: Vec<(FormulationKind, usize)> = formulations
        .iter()
        .flat_map(|f| (0..kinds).map(move |i| (*f, i)))
        .filter(|(f, i)| sensible(f, &ladder[0][*i]))
        .collect();
    let total = pairs.len() * ACCURACY_LEVELS + 1;
    let refs = reference(case, ref_rtol, total, watch)?;
    let mut rows = Vec::new();
    let mut done = 1;
    for (f, i) in &pairs {
        let (mut last, mut reached) = (None, false);
        for level in &ladder {
            let b = &level[*i];
            watch.pair(
                done,
                total,
                &format!("{} / {} {}", f.name(), b.name(), tolerance_label(b)),
            );
            done += 1;
            let mut row = run_pair(case, (f, b), &refs, watch);
            if watch.stop_requested() {
                return Err(CompareError::Interrupted { done, total });
            }
            row.backend = format!("{} {}", b.name(), tolerance_label(b))
                .trim()
                .to_string();
            reached = row.error.is_empty() && row.max_diff <= target;
            last = Some(row);
            if reached {
                break;
            }
        }
        if let Some(mut row) = last {
            if row.error.is_empty() && !reached {
                row.error = format!(
                    "did not reach max|dq| <= {target:e} at any of the {ACCURACY_LEVELS} \
                     tolerances (tightest: {:.2e}, {:.3} s)",
                    row.max_diff, row.wall_s
                );
            }
            rows.push(row);
        }
    }
    Ok(rows)
}

/// `dt=...` for a fixed-step backend (its rows have no tolerance), else empty.
fn tolerance_label(b: &BackendConfig) -> String {
    match b {
        BackendConfig::Rk4 { dt } => format!("dt={dt:.1e}"),
        BackendConfig::GeneralizedAlpha { dt: Some(dt), .. }
        | BackendConfig::Ali3p { dt: Some(dt), .. } => format!("dt={dt:.1e}"),
        _ => String::new(),
    }
}

/// The reference run's records (the first of `total` runs).
fn reference(
    case: &Case,
    ref_rtol: f64,
    total: usize,
    watch: &mut dyn Watch,
) -> Result<Vec<Record>, CompareError> {
    let mut reference = case.clone();
    reference.solver.formulation = reference_formulation(case).map_err(CompareError::Case)?;
    reference.solver.backend = BackendConfig::Dopri5 {
        rtol: ref_rtol,
        atol: ref_rtol * 1e-2,
    };
    watch.pair(0, total, "reference");
    let reference_run = run_one(&reference, watch);
    if watch.stop_requested() {
        return Err(CompareError::Interrupted { done: 0, total });
    }
    let (refs, _, _) =
        reference_run.map_err(|e| CompareError::Case(format!("reference run failed: {e}")))?;
    Ok(refs)
}

/// One pair's row against the reference records `refs`.
fn run_pair(
    case: &Case,
    (f, b): (&FormulationKind, &BackendConfig),
    refs: &[Record],
    watch: &mut dyn Watch,
) -> CompareRow {
    let mut c = case.clone();
    c.solver.formulation = *f;
    c.solver.backend = *b;
    let mut row = CompareRow {
        formulation: f.name().into(),
        backend: b.name().into(),
        rtol: b.rtol().unwrap_or(f64::NAN),
        wall_s: f64::NAN,
        steps: 0,
        rejected: 0,
        f_evals: 0,
        jac_evals: 0,
        max_phi: f64::NAN,
        max_phi_dot: f64::NAN,
        energy_error: f64::NAN,
        max_diff: f64::NAN,
        error: String::new(),
    };
    match run_one(&c, watch) {
        Ok((recs, s, wall)) => {
            row.wall_s = wall;
            row.steps = s.stats.steps;
            row.rejected = s.stats.rejected_steps;
            row.f_evals = s.stats.rhs_evals;
            row.jac_evals = s.stats.jacobian_evals;
            row.max_phi = recs.iter().map(|r| r.phi_norm).fold(0.0, f64::max);
            row.max_phi_dot = recs.iter().map(|r| r.phid_norm).fold(0.0, f64::max);
            row.energy_error = energy_error(&recs);
            row.max_diff = recs
                .iter()
                .zip(refs)
                .flat_map(|(a, r)| a.q.iter().zip(&r.q).map(|(x, y)| (x - y).abs()))
                .fold(0.0, f64::max);
        }
        Err(e) => row.error = e,
    }
    row
}

/// The table as text.
pub fn format_table(rows: &[CompareRow]) -> String {
    let mut s = format!(
        "{:<18} {:<24} {:>8} {:>9} {:>7} {:>5} {:>8} {:>6} {:>9} {:>9} {:>9} {:>9}\n",
        "formulation",
        "backend",
        "rtol",
        "wall (s)",
        "steps",
        "rej",
        "f evals",
        "jacs",
        "max|Phi|",
        "max|Phi'|",
        "energy",
        "max|dq|"
    );
    for r in rows {
        // A fixed-step backend has no tolerance: a dash, not NaN.
        let rtol = if r.rtol.is_finite() {
            format!("{:.1e}", r.rtol)
        } else {
            "-".to_string()
        };
        if r.error.is_empty() {
            s += &format!(
                "{:<18} {:<24} {:>8} {:>9.3} {:>7} {:>5} {:>8} {:>6} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e}\n",
                r.formulation, r.backend, rtol, r.wall_s, r.steps, r.rejected, r.f_evals, r.jac_evals, r.max_phi, r.max_phi_dot, r.energy_error, r.max_diff
            );
        } else {
            s += &format!(
                "{:<18} {:<24} failed: {}\n",
                r.formulation, r.backend, r.error
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fixed-step row shows a dash where the adaptive rows show their tolerance.
    #[test]
    fn a_fixed_step_row_has_no_tolerance_in_the_table() {
        let row = |backend: &str, rtol: f64| CompareRow {
            formulation: "joint-coordinates".into(),
            backend: backend.into(),
            rtol,
            wall_s: 0.1,
            steps: 10,
            rejected: 0,
            f_evals: 40,
            jac_evals: 0,
            max_phi: 0.0,
            max_phi_dot: 0.0,
            energy_error: 1e-9,
            max_diff: 1e-8,
            error: String::new(),
        };
        let t = format_table(&[row("rk4", f64::NAN), row("dopri5", 1e-6)]);
        assert!(!t.contains("NaN"), "{t}");
        let rk4 = t.lines().find(|l| l.contains("rk4")).expect("rk4 row");
        assert!(rk4.split_whitespace().nth(2) == Some("-"), "{rk4}");
        assert!(t.contains("1.0e-6"), "{t}");
    }
}
