//! Work-precision study on the seed's wing (structure only, released tip load):
//! error against a tight reference vs wall time, rtol 1e-4 .. 1e-10, for every
//! sensible formulation x backend pair. Prints a markdown table (docs/performance.md).
//!
//! `cargo run --release --example work_precision -- [t_end_joint] [t_end_index1]
//! [formulation ...]`: the numbers are the spans of the joint-coordinate runs and of
//! the natural-coordinate runs (index-1, GGL, index-3); names (`joint-coordinates`,
//! `index-1`, `ggl`, `index-3`) keep only those formulations.
use wingdyn::analysis::compare::{compare, sensible};
use wingdyn::case::{BackendConfig, Case};
use wingdyn::formulation::FormulationKind;

fn main() -> Result<(), String> {
    faer::set_global_parallelism(faer::Par::Seq);
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let t_joint = args.first().copied().unwrap_or(10.0);
    let t_index1 = args.get(1).copied().unwrap_or(1.0);
    let only: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a.parse::<f64>().is_err())
        .collect();
    let text = include_str!("../cases/paper-wing.toml");
    let base = Case::from_toml(text).map_err(|e| e.to_string())?;
    println!("| formulation | backend | rtol | t_end (s) | wall (s) | steps | f evals | jac evals | max abs dq (m) |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for (f, t_end) in [
        (FormulationKind::JointCoordinates, t_joint),
        (
            FormulationKind::Index1 {
                alpha: 0.0,
                beta: 0.0,
                projection: true,
            },
            t_index1,
        ),
        (FormulationKind::Ggl, t_index1),
        (FormulationKind::Index3, t_index1),
    ] {
        if !only.is_empty() && !only.iter().any(|n| n == f.name()) {
            continue;
        }
        let mut case = base.clone();
        case.solver.t_end = t_end;
        case.solver.output_dt = 0.01;
        for k in [4, 6, 8, 10] {
            let rtol = 10f64.powi(-k);
            let atol = rtol * 1e-2;
            // Every adaptive backend of the registry (RK4 has no tolerance).
            let pairs: Vec<_> = BackendConfig::all((rtol, atol), 0.0)
                .into_iter()
                .filter(|b| b.tolerances().is_some() && sensible(&f, b))
                .map(|b| (f, b))
                .collect();
            for r in compare(&case, &pairs, 1e-12, &mut ()).map_err(|e| e.to_string())? {
                if r.error.is_empty() {
                    println!(
                        "| {} | {} | {:.0e} | {} | {:.3} | {} | {} | {} | {:.2e} |",
                        r.formulation,
                        r.backend,
                        r.rtol,
                        t_end,
                        r.wall_s,
                        r.steps,
                        r.f_evals,
                        r.jac_evals,
                        r.max_diff
                    );
                } else {
                    println!(
                        "| {} | {} | {:.0e} | {} | failed: {} | | | | |",
                        r.formulation, r.backend, r.rtol, t_end, r.error
                    );
                }
            }
        }
    }
    Ok(())
}
