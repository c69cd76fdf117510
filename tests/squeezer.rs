//! Andrews' squeezing mechanism (`cases/andrews-squeezer.toml`): seven rigid bodies in
//! three planar loops, one degree of freedom, driven from rest by a torque against a
//! stiff spring; the crank turns 2.5 times in 0.03 s. It is the multibody problem of
//! Hairer & Wanner (Solving ODEs II, 2nd ed., section VII.7) and of the CWI / Bari
//! test set for IVP solvers (problem `andrews`, Mazzia & Magherini), whose reference
//! state at t = 0.03 s (PSIDE at rtol = atol = 1e-14) is the `REFERENCE` below.
//!
//! Every natural-coordinate formulation runs it in three dimensions. The measure is
//! the test set's: significant correct digits, `-log10` of the largest relative error
//! of the seven angles at t = 0.03 s. The angles are the joints' (relative to the
//! initial configuration, unwrapped over the outputs) plus the initial angles of the
//! test set. The bounds sit below the measured digits by the margin noted at each.
//! Work (steps, residual evaluations, wall time) is printed for docs/performance.md.
use wingdyn::case::{BackendConfig, Case};
use wingdyn::formulation::FormulationKind;
use wingdyn::run::{run_case, Record, Summary};

/// The test set's consistent initial angles (beta, Theta, gamma, Phi, delta, Omega,
/// epsilon), rad.
#[allow(clippy::excessive_precision)] // the test set's digits, as published
const INITIAL: [f64; 7] = [
    -0.0617138900142764496358948458001,
    0.0,
    0.455279819163070380255912382449,
    0.222668390165885884674473185609,
    0.487364979543842550225598953530,
    -0.222668390165885884674473185609,
    1.23054744454982119249735015568,
];

/// The test set's reference angles at t = 0.03 s, rad.
const REFERENCE: [f64; 7] = [
    0.1581077119629904e+2,
    -0.1575637105984298e+2,
    0.4082224013073101e-1,
    -0.5347301163226948e+0,
    0.5244099658805304e+0,
    0.5347301163226948e+0,
    0.1048080741042263e+1,
];

/// Where each angle is among the joint coordinates: (joint, degree of freedom). The
/// crank's angle beta is the revolute O to the ground; Theta the spherical joint F's
/// rotation about z (its third Cardan angle); gamma, delta, epsilon the revolutes to
/// the ground at B and A; Phi and Omega the universal joints' rotations about the
/// plane's normal (their first angle, about the parent's axis z).
const ANGLES: [(&str, usize); 7] = [
    ("O", 0),
    ("F", 2),
    ("B", 0),
    ("P45", 0),
    ("A5", 0),
    ("P67", 0),
    ("A7", 0),
];

fn squeezer(formulation: FormulationKind, backend: BackendConfig) -> Case {
    let path = format!("{}/cases/andrews-squeezer.toml", env!("CARGO_MANIFEST_DIR"));
    let mut case = Case::from_toml(&std::fs::read_to_string(path).unwrap()).unwrap();
    case.solver.formulation = formulation;
    case.solver.backend = backend;
    case
}

/// The seven angles at the last record, each unwrapped over the records.
fn final_angles(case: &Case, records: &[Record]) -> [f64; 7] {
    let (model, _) = case.model().unwrap();
    let offsets = model.dof_offsets();
    let column = |(joint, dof): (&str, usize)| {
        let j = model.joints.iter().position(|j| j.name == joint).unwrap();
        offsets[j] + dof
    };
    let mut out = [0.0; 7];
    for (k, &at) in ANGLES.iter().enumerate() {
        let c = column(at);
        let mut angle = records[0].angles[c];
        for pair in records.windows(2) {
            let step = pair[1].angles[c] - pair[0].angles[c];
            angle += (step + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
        }
        out[k] = INITIAL[k] + angle;
    }
    out
}

/// Runs the pair to t = 0.03 s; returns the significant correct digits and the summary.
fn digits(name: &str, formulation: FormulationKind, backend: BackendConfig) -> (f64, Summary) {
    let case = squeezer(formulation, backend);
    let mut records = vec![];
    let summary = run_case(&case, &mut records).unwrap_or_else(|e| panic!("{name}: {e}"));
    let last = records.last().unwrap();
    assert!((last.t - 0.03).abs() < 1e-12, "{name} ended at {}", last.t);
    let angles = final_angles(&case, &records);
    let worst = angles
        .iter()
        .zip(REFERENCE)
        .map(|(a, r)| ((a - r) / r).abs())
        .fold(0.0f64, f64::max);
    let scd = -worst.log10();
    let phi = records.iter().map(|r| r.phi_norm).fold(0.0, f64::max);
    let s = &summary.stats;
    println!(
        "{name}: {scd:.2} digits, {} steps ({} rejected), {} residual evaluations, \
         {} restarts, wall {:.3} s; max |Phi| {phi:.1e}",
        s.steps, s.rejected_steps, s.rhs_evals, s.restarts, summary.wall
    );
    (scd, summary)
}

/// The joints close the three planar loops in three dimensions without redundant
/// constraints and without a spurious freedom: 104 independent rows for 105 natural
/// coordinates. A revolute in place of a spherical or universal joint repeats rows
/// (the DAE iteration matrices are then singular); a spherical in place of a
/// universal one leaves a link free to spin about its own line. Rank from the
/// singular values of Phi_q at the start: the smallest nonzero one against the
/// largest, far above round-off (measured 1.7e-4 against 202; an exactly repeated
/// row leaves one at round-off, about 1e-14 of the largest).
#[test]
fn the_loops_leave_one_degree_of_freedom() {
    let case = squeezer(index1(), BackendConfig::Rk4 { dt: 1e-5 });
    let (model, _) = case.model().unwrap();
    assert_eq!(model.nq() - model.nc(), 1);
    let mut phi_q = faer::Mat::zeros(model.nc(), model.nq());
    model.phi_q(&model.q_ref, &mut phi_q);
    let a = nalgebra::DMatrix::from_fn(model.nc(), model.nq(), |i, j| phi_q[(i, j)]);
    let sv = a.singular_values();
    let (max, min) = (sv.max(), sv.min());
    println!(
        "Phi_q {} x {}: singular values {min:.2e} .. {max:.2e}",
        model.nc(),
        model.nq()
    );
    assert!(min > 1e-8 * max, "rank-deficient Phi_q: {min:e} of {max:e}");
}

fn index1() -> FormulationKind {
    FormulationKind::Index1 {
        alpha: 0.0,
        beta: 0.0,
        projection: true,
    }
}

/// Index-1 with Dopri5 at rtol = atol = 1e-10: the global error of a fifth-order
/// method at that tolerance over 2.5 turns of the crank, with the drift projected away
/// when it exceeds 10 x what the tolerance accepts (measured 8.57 digits; the bound
/// leaves a factor 3.7).
#[test]
fn index1_dopri5_reaches_eight_digits() {
    let backend = BackendConfig::Dopri5 {
        rtol: 1e-10,
        atol: 1e-10,
    };
    let (scd, _) = digits("index-1 / dopri5 1e-10", index1(), backend);
    assert!(scd > 8.0, "{scd}");
}

/// Generalized-alpha on the index-3 DAE with its adaptive step: a second-order
/// method whose error follows rtol^(2/3) (backends/rk tests), so six digits take
/// rtol 1e-12 (measured 6.13; the target is 6).
#[test]
fn index3_generalized_alpha_reaches_six_digits() {
    let backend = BackendConfig::GeneralizedAlpha {
        dt: None,
        rho_inf: 0.5,
        rtol: Some(1e-12),
        atol: Some(1e-12),
        project_velocities: false,
    };
    let (scd, _) = digits(
        "index-3 / generalized-alpha 1e-12",
        FormulationKind::Index3,
        backend,
    );
    assert!(scd > 6.0, "{scd}");
}

/// IDA on the GGL (index-2) form at rtol = atol = 1e-10 (measured 8.08 digits; the
/// bound leaves a factor 3.8) and at 1e-12 (measured 9.79, bound a factor 6), and on
/// index-1 with projection at 1e-8 and 1e-10 (measured 6.59 and 7.63 digits, bounds
/// a factor 3.9 and 4.3). At
/// 1e-12 GGL needs its own error weights (h^2 on the multipliers mu,
/// `Ggl::error_weight_powers`): with IDA's index-2 default (h on both multiplier
/// sets) the corrector fails at t = 2.9e-9 s on the noise of mu's Newton corrections.
#[cfg(feature = "ida")]
#[test]
fn ida_reaches_seven_digits() {
    let backend = |rtol: f64| BackendConfig::Ida {
        rtol,
        atol: rtol,
        max_order: 5,
    };
    let (scd, _) = digits("ggl / ida 1e-10", FormulationKind::Ggl, backend(1e-10));
    assert!(scd > 7.5, "{scd}");
    let (scd, _) = digits("ggl / ida 1e-12", FormulationKind::Ggl, backend(1e-12));
    assert!(scd > 9.0, "{scd}");
    let (scd, summary) = digits("index-1 / ida 1e-8", index1(), backend(1e-8));
    assert!(scd > 6.0, "{scd}");
    // The projection's rate threshold follows the speeds, and a projection restarts
    // IDA from its last step, not from a first-step guess: with the threshold of the
    // positions' size and IDA's first-step rule the run took 145 526 steps
    // (measured now: 986).
    assert!(summary.stats.steps < 3_000, "{}", summary.stats.steps);
    // The thresholds scale with each row's gradient (docs/structure.md): without
    // that, IDA's Newton error alone tripped the rate threshold after every step at
    // rtol 1e-10 (18 091 steps, 3 591 restarts, 5.57 digits; measured now 2 416
    // steps, 3 restarts, 7.63 digits).
    let (scd, summary) = digits("index-1 / ida 1e-10", index1(), backend(1e-10));
    assert!(scd > 7.0, "{scd}");
    assert!(summary.stats.restarts < 100, "{}", summary.stats.restarts);
}

/// The index-3 form with IDA leaves the velocities out of the error test
/// (backends/ida): at rtol 1e-12 it keeps five to six digits, the reason
/// docs/backends.md prefers GGL or index-1 where accuracy matters. How many is a
/// matter of round-off: over atol = 0.8, 0.9, 1, 1.1 and 1.25e-12 it kept 5.65,
/// 6.16, 5.27, 5.89 and 5.67 digits (and 6.59 at 1e-12 with the start's
/// multipliers from a pivoted LU instead of the reduced `L D L^T`), so the test
/// takes the worst of the five, bound 5.
#[cfg(feature = "ida")]
#[test]
fn index3_ida_keeps_five_digits() {
    let worst = [0.8e-12, 0.9e-12, 1e-12, 1.1e-12, 1.25e-12]
        .iter()
        .map(|&atol| {
            let backend = BackendConfig::Ida {
                rtol: 1e-12,
                atol,
                max_order: 5,
            };
            let name = format!("index-3 / ida 1e-12, atol {atol:e}");
            digits(&name, FormulationKind::Index3, backend).0
        })
        .fold(f64::INFINITY, f64::min);
    assert!(worst > 5.0, "{worst}");
}
