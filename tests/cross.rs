//! Every sensible formulation x backend pair (`wingdyn::analysis::compare::sensible`) on the
//! same structural cases, against a tight reference (joint coordinates, Dopri5 at
//! rtol 1e-12). The error is the largest difference in any natural coordinate over
//! the outputs, relative to the largest excursion of the reference from its start.
//! Bounds: 20 x rtol for Dopri5, IDA and diffsol BDF on the ODE forms and for the GGL
//! (index-2) DAE with IDA (diffsol's own test suites accept 15-20 x tol; GGL / IDA
//! measures 0.7-3 x here); 50 x rtol for diffsol's ESDIRK34, whose local errors on
//! undamped oscillations add up over the steps (backends/diffsol tests measure 25 x
//! on one period of an oscillator); 300 x rtol for the index-3 DAE with IDA, whose
//! velocities IDA does not control: backends/ida scales their error weights by h
//! and leaves them out of the local error test (without that the error test on
//! them stopped the conical pendulum), so that the positions drift more, by an
//! amount that follows the round-off of the Newton solves rather than the
//! tolerance. Measured at rtol 1e-6: 60 x on the cantilever; on the paper wing 42 x
//! with a dense LU in IDA's Newton iteration, 124 x with the sparse LU, 179 x with
//! the sparse LU and one step of iterative refinement (so not a loss of accuracy in
//! the solves); 14 x and 27 x while the velocities were in the error test. RK4 with
//! a fixed step is held to its own truncation error instead.
use wingdyn::analysis::compare::{all_formulations, sensible};
use wingdyn::case::{BackendConfig, Case};
use wingdyn::formulation::FormulationKind;
use wingdyn::run::run_case;
use wingdyn::run::Record;

fn case(name: &str, t_end: f64, dt: f64) -> Case {
    let text =
        std::fs::read_to_string(format!("{}/cases/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let mut c = Case::from_toml(&text).unwrap();
    c.solver.t_end = t_end;
    c.solver.output_dt = dt;
    c
}

/// A short uniform cantilever (4 bodies) from a released tip load.
fn cantilever() -> Case {
    let mut c = case("cantilever.toml", 0.3, 0.01);
    c.wing.as_mut().unwrap().bodies = 4;
    c
}

fn run(c: &Case) -> Result<Vec<Record>, String> {
    let mut r = vec![];
    run_case(c, &mut r).map_err(|e| e.to_string())?;
    Ok(r)
}

fn relative_error(a: &[Record], reference: &[Record]) -> f64 {
    let q0 = &reference[0].q;
    let scale = reference
        .iter()
        .flat_map(|r| r.q.iter().zip(q0).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    a.iter()
        .zip(reference)
        .flat_map(|(x, r)| x.q.iter().zip(&r.q).map(|(u, v)| (u - v).abs()))
        .fold(0.0, f64::max)
        / scale
}

/// The reference run of `base`: joint coordinates, Dopri5 at rtol 1e-12.
fn reference_run(base: &Case) -> Vec<Record> {
    let mut reference = base.clone();
    reference.solver.formulation = FormulationKind::JointCoordinates;
    reference.solver.backend = BackendConfig::Dopri5 {
        rtol: 1e-12,
        atol: 1e-14,
    };
    run(&reference).unwrap()
}

fn check_all(base: &Case, rtol: f64) {
    let refs = reference_run(base);
    let atol = rtol * 1e-3;
    let mut backends = vec![
        BackendConfig::Dopri5 { rtol, atol },
        BackendConfig::DiffsolBdf { rtol, atol },
        BackendConfig::DiffsolSdirk { rtol, atol },
    ];
    if cfg!(feature = "ida") {
        backends.push(BackendConfig::Ida {
            rtol,
            atol,
            max_order: 5,
        });
    }
    let mut pairs = 0;
    for f in all_formulations() {
        for &b in &backends {
            if !sensible(&f, &b) {
                continue;
            }
            let factor = match (f, b) {
                (_, BackendConfig::DiffsolSdirk { .. }) => 50.0,
                (FormulationKind::Index3, _) => 300.0,
                _ => 20.0,
            };
            let mut c = base.clone();
            c.solver.formulation = f;
            c.solver.backend = b;
            let recs = run(&c).unwrap_or_else(|e| panic!("{} / {}: {e}", f.name(), b.name()));
            assert_eq!(recs.len(), refs.len(), "{} / {}", f.name(), b.name());
            let err = relative_error(&recs, &refs);
            println!(
                "{}: {} / {} at rtol {rtol:e}: error {err:.2e} ({:.1} x rtol)",
                base.name,
                f.name(),
                b.name(),
                err / rtol
            );
            assert!(
                err < factor * rtol,
                "{} / {}: {err:e} > {factor} x {rtol:e}",
                f.name(),
                b.name()
            );
            pairs += 1;
        }
    }
    // 2 ODE forms x 3 backends, plus 4 IDA pairs (both ODE forms, GGL, index-3).
    let expected = if cfg!(feature = "ida") { 10 } else { 6 };
    assert_eq!(pairs, expected, "pairs checked");
    // Fixed-step RK4 at h = 1e-4: fourth order, error far below 1e-6 here.
    let mut c = base.clone();
    c.solver.backend = BackendConfig::Rk4 { dt: 1e-4 };
    let err = relative_error(&run(&c).unwrap(), &refs);
    println!(
        "{}: joint-coordinates / rk4 dt 1e-4: error {err:.2e}",
        base.name
    );
    assert!(err < 1e-6, "rk4: {err:e}");
}

#[test]
fn all_pairs_agree_on_the_cantilever() {
    check_all(&cantilever(), 1e-6);
}

/// The paper wing released from its 50 kN tip load, 1 s (most of a first bending
/// period).
#[test]
fn all_pairs_agree_on_the_paper_wing() {
    check_all(&case("paper-wing.toml", 1.0, 0.01), 1e-6);
}

/// The DAE forms with IDA on the two bundled systems that index-3 / IDA did not run
/// (cases/slider-spring.toml: a prismatic slider released 0.1 m from the spring's
/// rest length, where the corrector failed at t = 0; cases/spherical-pendulum.toml:
/// the conical pendulum on a spherical joint, step-size underflow at t = 0.04-0.44 s
/// depending on rtol), against joint coordinates / Dopri5 at rtol 1e-12. The
/// pendulum runs 1 s, the slider 0.45 s, before its 5 N step load at 0.5 s: over 1 s
/// the DAE forms' global error keeps growing (GGL 52 x, index-3 84 x rtol at 1e-6;
/// 25 x and 1057 x at 1e-8), the same whether or not the run restarts at the jump
/// (it does, `Model::breaks`; IDA's error test already handles the jump). Measured at
/// rtol 1e-6 / 1e-8: slider GGL 24 x / 16 x, index-3 97 x / 85 x; conical pendulum
/// GGL 0.7 x / 20 x, index-3 43 x / 40 x. Bounds about twice the largest: 50 x rtol
/// for GGL and 200 x for index-3 (whose velocities IDA does not control, as in
/// `check_all`).
#[cfg(feature = "ida")]
#[test]
fn dae_forms_with_ida_on_the_slider_and_the_conical_pendulum() {
    for (name, t_end) in [
        ("slider-spring.toml", 0.45),
        ("spherical-pendulum.toml", 1.0),
    ] {
        let base = case(name, t_end, 0.01);
        let refs = reference_run(&base);
        for rtol in [1e-6, 1e-8] {
            for (f, factor) in [
                (FormulationKind::Ggl, 50.0),
                (FormulationKind::Index3, 200.0),
            ] {
                let mut c = base.clone();
                c.solver.formulation = f;
                c.solver.backend = BackendConfig::Ida {
                    rtol,
                    atol: rtol * 1e-3,
                    max_order: 5,
                };
                let recs =
                    run(&c).unwrap_or_else(|e| panic!("{name}, {} at {rtol:e}: {e}", f.name()));
                assert_eq!(recs.len(), refs.len(), "{name}, {}", f.name());
                let err = relative_error(&recs, &refs);
                let phi = recs.iter().map(|r| r.phi_norm).fold(0.0, f64::max);
                println!(
                    "{}: {} / ida at rtol {rtol:e}: error {err:.2e} ({:.1} x rtol), max |Phi| {phi:.1e}",
                    base.name,
                    f.name(),
                    err / rtol
                );
                assert!(
                    err < factor * rtol,
                    "{name}, {} at {rtol:e}: {err:e} > {factor} x rtol",
                    f.name()
                );
            }
        }
    }
}

/// Pairs that make no sense are refused by the interface with an error that says
/// what to use instead, before any step is taken.
#[test]
fn nonsensical_pairs_are_refused() {
    let base = cantilever();
    for (f, b, must) in [
        (
            FormulationKind::Index3,
            BackendConfig::Dopri5 {
                rtol: 1e-6,
                atol: 1e-8,
            },
            "index-3",
        ),
        (
            FormulationKind::Ggl,
            BackendConfig::Rk4 { dt: 1e-3 },
            "index-2",
        ),
        (
            FormulationKind::Index3,
            BackendConfig::DiffsolBdf {
                rtol: 1e-6,
                atol: 1e-8,
            },
            "ida",
        ),
        (
            FormulationKind::Ggl,
            BackendConfig::DiffsolSdirk {
                rtol: 1e-6,
                atol: 1e-8,
            },
            "ida",
        ),
    ] {
        let mut c = base.clone();
        c.solver.formulation = f;
        c.solver.backend = b;
        let e = run(&c).expect_err("refused");
        assert!(
            e.contains("cannot integrate") && e.contains(must),
            "{} / {}: {e}",
            f.name(),
            b.name()
        );
    }
}

/// The DAE forms with IDA on one and two rigid bodies on free universal joints
/// (compound pendulums released at 60 degrees, the second body at 30 degrees to the
/// first, 1 s; the two-body chain is the smallest that stopped at t = 0 before the
/// first-step error weights were fixed, issue #4). GGL agrees with the reference
/// within 20 x rtol (measured 4.4 and 6.9 x) and keeps both constraint levels.
/// Index-3 is looser: IDA does not control its velocities (backends/ida scales their
/// error weights by h, the price of converging at all on index 3, and leaves them
/// out of the local error test), so it is held to 2e-4 relative (measured 1.4e-5
/// and 1.3e-4; 1.5e-5 and 2.7e-5 while the velocities were in the error test) and
/// 1e-6 m in the position constraints (measured 2.9e-8 and 1.7e-8).
#[cfg(feature = "ida")]
#[test]
fn dae_forms_with_ida_on_pendulums() {
    use wingdyn::formulation::{Ggl, Index3, JointCoordinates, Structural};
    use wingdyn::model::wing::{build_chain, uniform_cantilever};
    use wingdyn::run::run_problem as run;
    for bodies in [1, 2] {
        let mut spec = uniform_cantilever(bodies, 2.0, 0.0, 0.0, 3.0, 0.01);
        spec.gravity = nalgebra::Vector3::new(0.0, 9.81, 0.0);
        let (model, _) = build_chain(&spec).unwrap();
        let mut th = vec![0.0; 2 * bodies];
        th[0] = 60f64.to_radians();
        if bodies > 1 {
            th[2] = 30f64.to_radians();
        }
        let zero = vec![0.0; 2 * bodies];
        let t_out: Vec<f64> = (1..=50).map(|i| i as f64 * 0.02).collect();
        let mut jc = JointCoordinates::new(model.clone()).unwrap();
        let k = jc.kinematics(&th, &zero, 0.0).clone();
        let y0 = jc.state_from(0.0, &th, &zero, &k.q, &k.qd);
        let mut refs: Vec<Record> = vec![];
        run(
            &wingdyn_rk::Dopri5::new(1e-12, 1e-14),
            jc,
            0.0,
            &y0,
            &t_out,
            &mut refs,
        )
        .into_result()
        .unwrap();
        let rtol = 1e-7;
        let ida = wingdyn::ida::Ida::new(rtol, rtol * 1e-3);
        let mut p = Ggl::new(model.clone());
        let y0 = p.state_from(0.0, &th, &zero, &k.q, &k.qd);
        let mut g: Vec<Record> = vec![];
        run(&ida, p, 0.0, &y0, &t_out, &mut g)
            .into_result()
            .unwrap_or_else(|e| panic!("{bodies} bodies, ggl: {e}"));
        let mut p = Index3::new(model);
        let y0 = p.state_from(0.0, &th, &zero, &k.q, &k.qd);
        let mut i3: Vec<Record> = vec![];
        run(&ida, p, 0.0, &y0, &t_out, &mut i3)
            .into_result()
            .unwrap_or_else(|e| panic!("{bodies} bodies, index-3: {e}"));
        for (name, recs) in [("ggl", &g), ("index-3", &i3)] {
            assert_eq!(recs.len(), refs.len(), "{bodies} bodies, {name}");
            let err = relative_error(recs, &refs);
            let phi = recs.iter().map(|r| r.phi_norm).fold(0.0, f64::max);
            let phid = recs.iter().map(|r| r.phid_norm).fold(0.0, f64::max);
            println!(
                "pendulum of {bodies} bodies, {name} / ida: error {err:.2e} ({:.1} x rtol), \
                 max |Phi| {phi:.1e}, max |Phi'| {phid:.1e}",
                err / rtol
            );
            if name == "ggl" {
                assert!(err < 20.0 * rtol, "{bodies} bodies, {name}: {err:e}");
                assert!(phi < 1e-8, "{bodies} bodies, {name}: |Phi| {phi:e}");
                assert!(phid < 1e-6, "{bodies} bodies, ggl: |Phi'| {phid:e}");
            } else {
                assert!(err < 2e-4, "{bodies} bodies, {name}: {err:e}");
                assert!(phi < 1e-6, "{bodies} bodies, {name}: |Phi| {phi:e}");
            }
        }
    }
}

/// `/structure/constraint_acceleration` measures `Phi_q q'' - gamma` with the
/// integrator's accelerations (the paper wing, 0.5 s from the released tip load):
/// - index-1 without Baumgarte terms takes its accelerations from the augmented
///   solve that imposes `Phi_q q'' = gamma`, so the channel is round-off (bound
///   1e-9 against accelerations of order 1e3 m/s^2; measured 2.8e-12): a wrong
///   sign or term in `gamma` would show here at the size of `gamma` itself;
/// - GGL with IDA (in a build with it) does not impose it; its records are interpolated between IDA's
///   steps, with `y'` from IDA's interpolating polynomial (`interpolate_rate`), and
///   the drift follows the integration error: tightening rtol by 100 x shrinks it by
///   more than 10 x (measured 2.2e-4 at 1e-5, 9.1e-6 at 1e-7);
/// - joint coordinates report 0 (their natural coordinates meet the constraints
///   identically).
#[test]
fn the_acceleration_constraint_is_measured_with_the_integrators_accelerations() {
    let base = case("paper-wing.toml", 0.5, 0.01);
    let largest = |recs: &[Record]| recs.iter().map(|r| r.phidd_norm).fold(0.0, f64::max);
    let mut c = base.clone();
    c.solver.formulation = FormulationKind::Index1 {
        alpha: 0.0,
        beta: 0.0,
        projection: false,
    };
    c.solver.backend = BackendConfig::Dopri5 {
        rtol: 1e-6,
        atol: 1e-8,
    };
    let index1 = largest(&run(&c).expect("index-1"));
    let ggl = |rtol: f64| {
        let mut c = base.clone();
        c.solver.formulation = FormulationKind::Ggl;
        c.solver.backend = BackendConfig::Ida {
            rtol,
            atol: rtol * 1e-2,
            max_order: 5,
        };
        largest(&run(&c).expect("ggl"))
    };
    let joint = largest(&run(&base).expect("joint coordinates"));
    println!("index-1 {index1:.2e}; joint coordinates {joint}");
    assert!(index1 < 1e-9, "index-1: {index1:e}");
    assert_eq!(joint, 0.0);
    if cfg!(feature = "ida") {
        let (loose, tight) = (ggl(1e-5), ggl(1e-7));
        println!("GGL / IDA {loose:.2e} at 1e-5, {tight:.2e} at 1e-7");
        assert!(
            loose > 0.0 && tight < 0.1 * loose,
            "GGL: {loose:e} -> {tight:e}"
        );
    }
}

/// Generalized-alpha on the index-3 DAE with the velocity projection
/// (`project_velocities`), the paper wing over 1 s at 1 ms against the tight
/// joint-coordinate reference: the velocity constraints hold at every output to
/// round-off (bound 1e-11; measured about 1e-13, against 1.5e-5 without, the
/// method's O(h^2) drift), the position constraints as without (1e-9), and the
/// motion is the same to within the method's own error: the projection moves the
/// velocities by their drift only, so the relative error changes by less than 10 %
/// (the two differ by 2.3e-9 m in the coordinates over 10 s).
#[test]
fn generalized_alpha_velocity_projection_holds_the_velocity_constraints() {
    let base = case("paper-wing.toml", 1.0, 0.01);
    let refs = reference_run(&base);
    let mut errors = vec![];
    for project in [false, true] {
        let mut c = base.clone();
        c.solver.formulation = FormulationKind::Index3;
        c.solver.backend = BackendConfig::GeneralizedAlpha {
            dt: Some(1e-3),
            rho_inf: 0.5,
            rtol: None,
            atol: None,
            project_velocities: project,
        };
        let recs = run(&c).unwrap_or_else(|e| panic!("project {project}: {e}"));
        let phi = recs.iter().map(|r| r.phi_norm).fold(0.0, f64::max);
        let phid = recs.iter().map(|r| r.phid_norm).fold(0.0, f64::max);
        let phidd = recs.iter().map(|r| r.phidd_norm).fold(0.0, f64::max);
        let err = relative_error(&recs, &refs);
        println!(
            "project {project}: |Phi| {phi:.1e}, |Phi'| {phid:.1e}, |Phi''| {phidd:.1e}, error {err:.3e}"
        );
        assert!(phi < 1e-9, "project {project}: |Phi| {phi:e}");
        assert!(phidd > 0.0, "the acceleration drift is measured: {phidd}");
        if project {
            assert!(phid < 1e-11, "|Phi_q v + Phi_t| {phid:e}");
        } else {
            assert!(phid > 1e-7, "the drift the projection removes: {phid:e}");
        }
        errors.push(err);
    }
    let change = (errors[1] / errors[0] - 1.0).abs();
    assert!(change < 0.1, "errors {errors:?}");
}

/// Generalized-alpha on the index-3 DAE of natural coordinates (Arnold & Bruls 2007)
/// against the same method on joint coordinates (Chung & Hulbert 1993 / Jansen et al.
/// 2000) and the tight reference, on the paper wing released from its tip load (1 s,
/// fixed steps 1, 0.5, 0.25 and 0.125 ms, rho_inf 0.5). Both are second order in the
/// positions: the fitted slope of the error against the step is within 0.1 of 2 (the
/// issue's criterion; measured 1.994 and 1.997, relative errors 5.2e-3 ... 8.2e-5 and
/// 4.6e-3 ... 7.3e-5; from 4 ms the slope is 1.7, the wing's kilohertz modes not yet
/// resolved). At each step the two formulations' errors are within a factor 2 of each
/// other (the same method on two sets of equations of the same motion; measured 1.12),
/// and the position constraints hold to 1e-9 at every output (Newton's tolerance on
/// the natural coordinates).
#[test]
fn generalized_alpha_on_natural_coordinates_is_second_order() {
    let mut base = case("paper-wing.toml", 1.0, 0.01);
    base.solver.backend = BackendConfig::GeneralizedAlpha {
        dt: None,
        rho_inf: 0.5,
        rtol: None,
        atol: None,
        project_velocities: false,
    };
    let refs = reference_run(&base);
    let steps = [1e-3, 5e-4, 2.5e-4, 1.25e-4];
    let mut errors = vec![];
    for f in [FormulationKind::Index3, FormulationKind::JointCoordinates] {
        let mut errs = vec![];
        for &dt in &steps {
            let mut c = base.clone();
            c.solver.formulation = f;
            c.solver.backend = BackendConfig::GeneralizedAlpha {
                dt: Some(dt),
                rho_inf: 0.5,
                rtol: None,
                atol: None,
                project_velocities: false,
            };
            let recs = run(&c).unwrap_or_else(|e| panic!("{} dt {dt}: {e}", f.name()));
            if f == FormulationKind::Index3 {
                let drift = recs.iter().map(|r| r.phi_norm).fold(0.0, f64::max);
                assert!(drift < 1e-9, "index-3 dt {dt}: |Phi| {drift:e}");
            }
            errs.push(relative_error(&recs, &refs));
        }
        let slope = fitted_slope(&steps, &errs);
        println!("{}: errors {errs:?}, slope {slope:.3}", f.name());
        assert!((slope - 2.0).abs() < 0.1, "{}: slope {slope}", f.name());
        errors.push(errs);
    }
    for (k, dt) in steps.iter().enumerate() {
        let ratio = errors[0][k] / errors[1][k];
        println!("dt {dt:e}: index-3 / joint coordinates error ratio {ratio:.3}");
        assert!((0.5..=2.0).contains(&ratio), "dt {dt}: ratio {ratio}");
    }
}

/// ALI3-P (the index-3 augmented Lagrangian with projections, trapezoidal rule) on
/// the paper wing, 1 s from the released tip load, against the tight joint-coordinate
/// reference: second order on the positions (fitted slope within 0.1 of 2 over 1 ...
/// 0.25 ms, the criterion of the index-3 methods), its error within a factor 2 of
/// generalized-alpha's at rho_inf 0.95 (its least damped setting on index 3, close to
/// the trapezoidal rule that ALI3-P is), and every level of the constraints
/// held at every output, where generalized-alpha holds the positions only: |Phi|
/// below 1e-9 (Newton's tolerance), |Phi_q q' + Phi_t| below 1e-12 and
/// |Phi_q q'' - gamma| below 1e-10 against velocities of order 1 m/s and
/// accelerations of order 1e3 m/s^2 (the projections' conjugate gradients stop at
/// round-off). Measured: relative errors 3.50e-3, 8.76e-4, 2.18e-4 (slope 2.002;
/// generalized-alpha 0.95 3.51e-3, 8.79e-4, 2.19e-4); |Phi| <= 2.6e-12,
/// |Phi_q q'| <= 9.5e-14, |Phi_q q'' - gamma| <= 2.2e-12.
#[test]
fn ali3p_on_natural_coordinates_is_second_order_with_every_level_held() {
    let base = case("paper-wing.toml", 1.0, 0.01);
    let refs = reference_run(&base);
    let steps = [1e-3, 5e-4, 2.5e-4];
    let mut errs = vec![];
    for &dt in &steps {
        errs.push(ali3p_holds_every_level(&base, dt, None, &refs, 1e-9));
    }
    let slope = fitted_slope(&steps, &errs);
    println!("ali3p: slope {slope:.3}");
    assert!((slope - 2.0).abs() < 0.1, "slope {slope}, errors {errs:?}");
}

/// ALI3-P on the bundled 24-body cantilever, 0.2 s from the released tip load.
/// Its constraint Gram matrix has a smallest eigenvalue that falls with the chain's
/// length, so each Newton iteration takes out less of a violation along it than on
/// the paper wing. At 3 ms the weight that is ample there (100) fails (measured: at
/// t = 0.026 s); the automatic weight is raised tenfold at that step and the run
/// goes on. At 1 ms 100 converges, with the projections by conjugate gradients
/// (with five fixed-point solves instead, their violation left over fed the next
/// step, and Newton failed at t = 0.017 s). Each run's error is within a factor 2
/// of generalized-alpha's at rho_inf 0.95 at the same step, against the
/// joint-coordinate reference (measured 1.74e-3 against 1.76e-3 at 3 ms, 8.02e-4
/// against 7.89e-4 at 1 ms). The positions hold to Newton's tolerance (1e-9
/// relative on coordinates up to 10 m; bound 2e-8, measured 4.4e-9 and 6.4e-9),
/// the velocities and accelerations to round-off (measured up to 5.8e-14 of
/// velocities of order 1 m/s and 8.2e-12 of accelerations of order 10 m/s^2; bounds
/// 1e-12 and 1e-10; the fixed-point solves left 2.9e-8 and 3.8e-5).
#[test]
fn ali3p_chooses_a_penalty_that_converges_on_a_long_chain() {
    let base = case("cantilever.toml", 0.2, 0.01);
    let refs = reference_run(&base);
    let given = Some(wingdyn_rk::DEFAULT_PENALTY);
    let err = ali3p_against_galpha(&base, 3e-3, given, &refs)
        .err()
        .unwrap_or_else(|| panic!("the fixed default weight on 24 bodies at 3 ms converged"));
    println!("ali3p, penalty 100, 3 ms: {err}");
    assert!(err.contains("did not converge"), "{err}");
    for (dt, penalty) in [(3e-3, None), (1e-3, given)] {
        ali3p_holds_every_level(&base, dt, penalty, &refs, 2e-8);
    }
}

/// ALI3-P's relative error on `c` at the step `dt` against `refs`, asserting that
/// it is within a factor 2 of generalized-alpha's at the same step and that every
/// record holds |Phi| below `phi_bound` (Newton's tolerance), |Phi_q q' + Phi_t|
/// below 1e-12 and |Phi_q q'' - gamma| below 1e-10 (round-off, with the callers'
/// velocities of order 1 m/s and accelerations of order 10 to 1e3 m/s^2).
fn ali3p_holds_every_level(
    c: &Case,
    dt: f64,
    penalty: Option<f64>,
    refs: &[Record],
    phi_bound: f64,
) -> f64 {
    let (error, galpha, [phi, phid, phidd]) = ali3p_against_galpha(c, dt, penalty, refs)
        .unwrap_or_else(|e| panic!("ali3p at {dt} s, penalty {penalty:?}: {e}"));
    assert!(
        phi < phi_bound && phid < 1e-12 && phidd < 1e-10,
        "{dt} s: {phi:e} {phid:e} {phidd:e}"
    );
    assert!(
        (0.5..=2.0).contains(&(error / galpha)),
        "{dt} s: {error:e} against {galpha:e}"
    );
    error
}

/// ALI3-P on `c` (index 3) at the step `dt` (`penalty` as given) and generalized-
/// alpha at rho_inf 0.95 at the same step, each against `refs`: ALI3-P's relative
/// error, generalized-alpha's, and ALI3-P's largest |Phi|, |Phi_q q' + Phi_t| and
/// |Phi_q q'' - gamma| over the records.
fn ali3p_against_galpha(
    c: &Case,
    dt: f64,
    penalty: Option<f64>,
    refs: &[Record],
) -> Result<(f64, f64, [f64; 3]), String> {
    let mut c = c.clone();
    c.solver.formulation = FormulationKind::Index3;
    c.solver.backend = BackendConfig::Ali3p {
        dt: Some(dt),
        penalty,
    };
    let recs = run(&c)?;
    let largest = |f: &dyn Fn(&Record) -> f64| recs.iter().map(f).fold(0.0, f64::max);
    let levels = [
        largest(&|r| r.phi_norm),
        largest(&|r| r.phid_norm),
        largest(&|r| r.phidd_norm),
    ];
    let err = relative_error(&recs, refs);
    c.solver.backend = BackendConfig::GeneralizedAlpha {
        dt: Some(dt),
        rho_inf: wingdyn_rk::INDEX3_RHO_MAX,
        rtol: None,
        atol: None,
        project_velocities: false,
    };
    let galpha = relative_error(&run(&c).expect("generalized-alpha"), refs);
    println!(
        "ali3p dt {dt:e}: error {err:.3e} (generalized-alpha 0.95: {galpha:.3e}), |Phi| \
         {:.1e}, |Phi'| {:.1e}, |Phi''| {:.1e}",
        levels[0], levels[1], levels[2]
    );
    Ok((err, galpha, levels))
}

/// Least-squares slope of log(err) against log(h).
fn fitted_slope(h: &[f64], err: &[f64]) -> f64 {
    let x: Vec<f64> = h.iter().map(|v| v.ln()).collect();
    let y: Vec<f64> = err.iter().map(|v| v.ln()).collect();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

/// The same method on a chain whose ground slots are massless natural coordinates
/// (`cases/cantilever.toml` with six bodies, `root = "ground"`: the mass matrix has
/// zero rows, so the start's accelerations and multipliers come from the index-1
/// system, not from M^-1), released from its tip load, 1 s at 0.25 and 0.125 ms:
/// second order (error ratio 4 +/- 0.4 on halving the step; measured 4.04, relative
/// errors 1.36e-4 and 3.37e-5; from 1 to 0.5 ms the ratio is 2.0, the chain's stiff
/// modes not yet resolved) and within a factor 2 of the joint-coordinate error at the
/// same step (measured 1.12).
#[test]
fn generalized_alpha_on_natural_coordinates_with_massless_ground_slots() {
    let mut base = case("cantilever.toml", 1.0, 0.01);
    base.wing.as_mut().unwrap().bodies = 6;
    let refs = reference_run(&base);
    let error = |f: FormulationKind, dt: f64| {
        let mut c = base.clone();
        c.solver.formulation = f;
        c.solver.backend = BackendConfig::GeneralizedAlpha {
            dt: Some(dt),
            rho_inf: 0.5,
            rtol: None,
            atol: None,
            project_velocities: false,
        };
        relative_error(
            &run(&c).unwrap_or_else(|e| panic!("{} dt {dt}: {e}", f.name())),
            &refs,
        )
    };
    let (coarse, fine) = (
        error(FormulationKind::Index3, 2.5e-4),
        error(FormulationKind::Index3, 1.25e-4),
    );
    let joint = error(FormulationKind::JointCoordinates, 1.25e-4);
    println!(
        "index-3: {coarse:.3e} at 0.25 ms, {fine:.3e} at 0.125 ms; joint coordinates {joint:.3e}"
    );
    assert!((3.6..=4.4).contains(&(coarse / fine)), "{coarse} / {fine}");
    assert!(
        (0.5..=2.0).contains(&(fine / joint)),
        "{fine} against {joint}"
    );
}

/// Generalized-alpha with its step chosen from the local error of the coordinates
/// (`rtol` and `atol` given) on the paper wing released from its tip load (1 s), on
/// joint coordinates (the first-order form) and on the index-3 DAE of natural
/// coordinates: the error against the tight reference falls with the tolerance as
/// rtol^(2/3), the law of a second-order method whose local error per step is held to
/// rtol (h ~ rtol^(1/3) over 1/h steps): from rtol 1e-5 to 1e-7 by 21.5, here
/// between 10 and 50 (measured 19.7 on joint coordinates, 18.5 on index-3). The two
/// formulations' errors stay within a factor 3 at each tolerance (the same estimate
/// on two sets of equations of one motion; measured 2.3 and 2.4), and the index-3
/// constraints hold to 1e-9.
#[test]
fn adaptive_generalized_alpha_follows_its_tolerance() {
    let base = case("paper-wing.toml", 1.0, 0.01);
    let refs = reference_run(&base);
    let mut errors = vec![];
    for f in [FormulationKind::JointCoordinates, FormulationKind::Index3] {
        let mut errs = vec![];
        for rtol in [1e-5, 1e-7] {
            let mut c = base.clone();
            c.solver.formulation = f;
            c.solver.backend = BackendConfig::GeneralizedAlpha {
                dt: None,
                rho_inf: 0.5,
                rtol: Some(rtol),
                atol: Some(rtol * 1e-2),
                project_velocities: false,
            };
            let recs = run(&c).unwrap_or_else(|e| panic!("{} rtol {rtol}: {e}", f.name()));
            if f == FormulationKind::Index3 {
                let drift = recs.iter().map(|r| r.phi_norm).fold(0.0, f64::max);
                assert!(drift < 1e-9, "index-3 rtol {rtol}: |Phi| {drift:e}");
            }
            errs.push(relative_error(&recs, &refs));
        }
        let fall = errs[0] / errs[1];
        println!("{}: errors {errs:?}, fall {fall:.1}", f.name());
        assert!((10.0..=50.0).contains(&fall), "{}: {errs:?}", f.name());
        errors.push(errs);
    }
    for (natural, joint) in errors[1].iter().zip(&errors[0]) {
        let ratio = natural / joint;
        assert!(
            (1.0 / 3.0..=3.0).contains(&ratio),
            "index-3 / joint: {ratio}"
        );
    }
}
