//! `wingdyn compare --accuracy`: work at matched accuracy. Each pair's row is the
//! loosest of the tolerance ladder whose run stays within the target of the tight
//! reference: the row's error is within the target, the next looser tolerance's is not
//! (so the row is the cheapest that reaches it), and a tighter target picks a tighter
//! tolerance.
use wingdyn::analysis::compare::{compare, compare_at_accuracy, CompareRow};
use wingdyn::case::{BackendConfig, Case};
use wingdyn::formulation::FormulationKind;

fn pendulum() -> Case {
    let path = format!("{}/cases/double-pendulum.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path).expect("bundled case");
    let mut c = Case::from_toml(&text).expect("case");
    c.solver.t_end = 1.0;
    c
}

fn dopri5_row(rows: &[CompareRow]) -> &CompareRow {
    rows.iter()
        .find(|r| r.formulation == "joint-coordinates" && r.backend == "dopri5")
        .expect("joint coordinates / dopri5")
}

#[test]
fn each_row_is_the_loosest_tolerance_within_the_target() {
    let case = pendulum();
    let jc = [FormulationKind::JointCoordinates];
    let mut picked = Vec::new();
    for target in [1e-6, 1e-9] {
        let rows =
            compare_at_accuracy(&case, &jc, (1e-12, 1e-3), target, &mut ()).expect("compare");
        for r in &rows {
            assert!(
                !r.error.is_empty() || r.max_diff <= target,
                "{} / {}: {:e} above {target:e}",
                r.formulation,
                r.backend,
                r.max_diff
            );
        }
        let row = dopri5_row(&rows);
        assert!(row.error.is_empty(), "{}", row.error);
        // The next looser tolerance misses the target (unless the row is the loosest).
        if row.rtol < 1e-3 {
            let looser = BackendConfig::Dopri5 {
                rtol: row.rtol * 10.0,
                atol: row.rtol * 0.1,
            };
            let again = compare(&case, &[(jc[0], looser)], 1e-12, &mut ()).expect("looser");
            assert!(
                again[0].max_diff > target,
                "rtol {} reaches {target:e} too",
                row.rtol * 10.0
            );
        }
        picked.push(row.rtol);
    }
    assert!(
        picked[1] < picked[0],
        "a tighter target, a tighter tolerance: {picked:?}"
    );
}
