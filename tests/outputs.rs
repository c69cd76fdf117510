//! Output times are samples, not stops, for the implicit adaptive backends on every
//! form (docs/structure.md, "Outputs"): the step sequence does not depend on how
//! often a run writes.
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

/// The same for the GGL (index-2) form, whose interpolated samples are moved back
/// onto `Phi = 0` and `Phi_q v + Phi_t = 0` (the least-norm correction of index-1's
/// projection; the integrator goes on from its own steps): the same steps and
/// Jacobians with 101 and 1001 outputs, the shared outputs equal to the last bit,
/// and every interpolated record (all but the first and the last, where the
/// integrator is) on the constraints to round-off (measured 1.3e-14 and 4.2e-16),
/// with the violation it removed in `constraint_projected` (up to 1.1e-7). Uncorrected, GGL's interpolated positions were off by the
/// interpolation error (9e-8 on a pendulum at rtol 1e-7), so it stopped at every
/// output.
#[test]
fn ggl_samples_are_interpolated_and_put_on_the_constraints() {
    let (coarse, sc) = run(&paper_wing(FormulationKind::Ggl, 0.01));
    let (fine, sf) = run(&paper_wing(FormulationKind::Ggl, 0.001));
    assert_eq!((coarse.len(), fine.len()), (101, 1001));
    assert_eq!(sc.steps, sf.steps, "steps");
    assert_eq!(sc.jacobian_evals, sf.jacobian_evals, "Jacobians");
    assert_eq!(shared_difference(&coarse, &fine), 0.0);
    let inner = &fine[1..fine.len() - 1];
    let phi = inner.iter().map(|r| r.phi_norm).fold(0.0, f64::max);
    let phid = inner.iter().map(|r| r.phid_norm).fold(0.0, f64::max);
    let removed = inner.iter().map(|r| r.projected).fold(0.0, f64::max);
    println!(
        "ggl: {} steps, {} Jacobians, max |Phi| {phi:.1e}, max |Phi'| {phid:.1e}, \
         largest correction {removed:.1e}",
        sf.steps, sf.jacobian_evals
    );
    assert!(phi < 1e-12 && phid < 1e-10, "{phi:e}, {phid:e}");
    assert!(
        removed > phi,
        "the samples needed no correction: {removed:e}"
    );
}
