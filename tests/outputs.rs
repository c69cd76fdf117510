//! Output times are samples, not stops, for the implicit adaptive backends on ODE and
//! index-1 forms (docs/structure.md, "Outputs"): the step sequence does not depend on
//! how often a run writes.
#![cfg(feature = "ida")]

use wingdyn::case::{BackendConfig, Case, Plan};
use wingdyn::formulation::FormulationKind;
use wingdyn::run::{Record, StopReason};
use wingdyn_solver::Stats;

fn paper_wing(formulation: FormulationKind, output_dt: f64) -> Case {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/paper-wing.toml"
    ))
    .expect("bundled case");
    let mut c = Case::from_toml(&text).expect("case");
    c.solver.t_end = 1.0;
    c.solver.output_dt = output_dt;
    c.solver.formulation = formulation;
    c.solver.backend = BackendConfig::Ida {
        rtol: 1e-6,
        atol: 1e-8,
        max_order: 5,
    };
    c
}

fn run(case: &Case) -> (Vec<Record>, Stats) {
    let plan = Plan::from_case(case).expect("plan");
    let mut records: Vec<Record> = Vec::new();
    let ended = wingdyn::run::run(&plan, &mut records);
    assert!(
        matches!(ended.stop, StopReason::Completed { .. }),
        "{}",
        ended.stop.describe()
    );
    (records, ended.summary.stats)
}

/// The largest coordinate difference over the outputs `coarse` shares with `fine`
/// (every tenth of them).
fn shared_difference(coarse: &[Record], fine: &[Record]) -> f64 {
    let mut worst = 0.0f64;
    for (k, a) in coarse.iter().enumerate() {
        let b = &fine[10 * k];
        assert!((a.t - b.t).abs() < 1e-12, "t {} against {}", a.t, b.t);
        for (x, y) in a.q.iter().zip(&b.q) {
            worst = worst.max((x - y).abs());
        }
    }
    worst
}

/// The paper wing over 1 s with IDA at rtol 1e-6, outputs every 0.01 s and every
/// 0.001 s (101 and 1001 records), with joint coordinates and with index-1: the same
/// steps and Jacobians (measured 2087 steps / 20 Jacobians and 1654 / 22), and the
/// shared outputs equal to the last bit (the same interpolant at the same times).
/// Stopping at each output instead formed about two Jacobians per output (2 273 for
/// 1001 outputs over 10 s, docs/performance.md): the counts would grow about tenfold.
#[test]
fn ida_steps_do_not_depend_on_the_output_interval() {
    for formulation in [
        FormulationKind::JointCoordinates,
        FormulationKind::Index1 {
            alpha: 0.0,
            beta: 0.0,
            projection: true,
        },
    ] {
        let name = formulation.name();
        let (coarse, sc) = run(&paper_wing(formulation, 0.01));
        let (fine, sf) = run(&paper_wing(formulation, 0.001));
        assert_eq!((coarse.len(), fine.len()), (101, 1001), "{name}");
        assert_eq!(sc.steps, sf.steps, "{name}: steps");
        assert_eq!(sc.jacobian_evals, sf.jacobian_evals, "{name}: Jacobians");
        assert!(
            sc.jacobian_evals < 50,
            "{name}: {} Jacobians",
            sc.jacobian_evals
        );
        assert_eq!(shared_difference(&coarse, &fine), 0.0, "{name}");
    }
}
