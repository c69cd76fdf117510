//! Prescribed rigid motion of the root (`[motion] kind = "rigid"`): a pendulum on a
//! shaken support and one on a pitching support against their one-degree-of-freedom
//! Lagrange equations, and every formulation on a spatial chain driven in all six
//! components.
use wingdyn::case::{BackendConfig, Case};
use wingdyn::formulation::FormulationKind;
use wingdyn::run::run_case;
use wingdyn::run::Record;

fn case_file(name: &str) -> String {
    std::fs::read_to_string(format!("{}/cases/{name}", env!("CARGO_MANIFEST_DIR")))
        .expect("bundled case")
}

fn run(c: &Case) -> Vec<Record> {
    let mut r = vec![];
    run_case(c, &mut r).unwrap_or_else(|e| panic!("{}: {e}", c.name));
    r
}

/// Classic RK4 of a scalar second-order ODE `theta'' = f(t, theta, theta')` with a
/// fixed step `h`, sampled every `every` steps: the reference, independent of the
/// project's integrators. With h = 1e-4 s and periods above 1 s its global error is
/// about (omega h)^4 ~ 1e-14 relative.
fn rk4_reference(
    f: impl Fn(f64, f64, f64) -> f64,
    y0: [f64; 2],
    h: f64,
    every: usize,
    samples: usize,
) -> Vec<f64> {
    let g = |t: f64, y: [f64; 2]| [y[1], f(t, y[0], y[1])];
    let (mut t, mut y) = (0.0, y0);
    let mut out = vec![];
    for i in 0..(samples - 1) * every + 1 {
        if i % every == 0 {
            out.push(y[0]);
        }
        let k1 = g(t, y);
        let k2 = g(
            t + h / 2.0,
            [y[0] + h / 2.0 * k1[0], y[1] + h / 2.0 * k1[1]],
        );
        let k3 = g(
            t + h / 2.0,
            [y[0] + h / 2.0 * k2[0], y[1] + h / 2.0 * k2[1]],
        );
        let k4 = g(t + h, [y[0] + h * k3[0], y[1] + h * k3[1]]);
        for k in 0..2 {
            y[k] += h / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]);
        }
        t += h;
    }
    out
}

/// The formulations and backends each check runs, with its bound on the swing angle
/// (rad), about 10 x what was measured (5e-11, 2e-10 and 2e-8 rad over 5 s): the
/// integration error at rtol 1e-10 (Dopri5) and 1e-9 (GGL with IDA's BDF), which
/// grows with the swings; the RK4 reference is 1e-13 or better.
fn runs() -> Vec<(FormulationKind, BackendConfig, f64)> {
    let mut v = vec![
        (
            FormulationKind::JointCoordinates,
            BackendConfig::Dopri5 {
                rtol: 1e-10,
                atol: 1e-12,
            },
            1e-9,
        ),
        (
            FormulationKind::Index1 {
                alpha: 0.0,
                beta: 0.0,
                projection: true,
            },
            BackendConfig::Dopri5 {
                rtol: 1e-10,
                atol: 1e-12,
            },
            2e-9,
        ),
    ];
    if cfg!(feature = "ida") {
        v.push((
            FormulationKind::Ggl,
            BackendConfig::Ida {
                rtol: 1e-9,
                atol: 1e-11,
                max_order: 5,
            },
            2e-7,
        ));
    }
    v
}

/// Bound on the driven cart's swing angle with index-3 / IDA at rtol 1e-9 (rad),
/// about 8 x the 1.2e-5 rad measured: with its velocities outside the error test
/// (docs/backends.md) index-3 controls only the positions, and the swing's phase
/// error builds up over the 5 s, about 1e4 x rtol (GGL: 7e-9 rad).
const INDEX3_BOUND: f64 = 1e-4;

const M: f64 = 1.0;
const L: f64 = 1.0;
const G: f64 = 9.81;
/// Inertia about the pivot: 0.01 about the centre of mass plus m l^2.
const J: f64 = 0.01 + M * L * L;

/// The shaken pendulum's swing angle, J theta'' + m g l sin(theta) =
/// m l X''(t) cos(theta) with X(t) = A sin(W t) (A = 0.2 m, W = 2 pi rad/s), from
/// theta = 0 and `theta_d0`, sampled every 0.01 s over 5 s.
fn shaken_reference(theta_d0: f64) -> Vec<f64> {
    let (a, w) = (0.2, 2.0 * std::f64::consts::PI);
    rk4_reference(
        |t, th, _| (M * L * (-a * w * w * (w * t).sin()) * th.cos() - M * G * L * th.sin()) / J,
        [0.0, theta_d0],
        1e-4,
        100,
        501,
    )
}

fn compare(case: &Case, reference: &[f64], what: &str) {
    compare_angle(case, 0, reference, what, &runs());
}

/// Joint angle `angle` of `case`, run by each of `runs`, against `reference`.
fn compare_angle(
    case: &Case,
    angle: usize,
    reference: &[f64],
    what: &str,
    runs: &[(FormulationKind, BackendConfig, f64)],
) {
    let scale = reference.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 0.1, "{what}: the reference hardly moves ({scale})");
    for &(f, b, bound) in runs {
        let mut c = case.clone();
        c.solver.formulation = f;
        c.solver.backend = b;
        let rec = run(&c);
        assert_eq!(rec.len(), reference.len(), "{what} {}", f.name());
        let err = rec
            .iter()
            .zip(reference)
            .map(|(r, th)| (r.angles[angle] - th).abs())
            .fold(0.0, f64::max);
        let phi = rec.iter().map(|r| r.phi_norm).fold(0.0, f64::max);
        println!(
            "{what}, {} / {}: max |theta - Lagrange| = {err:.2e} rad of {scale:.3} rad, \
             max |Phi| = {phi:.1e}",
            f.name(),
            b.name()
        );
        assert!(err < bound, "{what} {}: {err:e} >= {bound:e}", f.name());
    }
}

/// cases/shaken-pendulum.toml: the support moves along x by X(t) = A sin(W t); the
/// swing angle (rotation about +y) obeys J theta'' + m g l sin(theta) =
/// m l X''(t) cos(theta) (Lagrange with T = m/2 |X' e_x + d/dt (l R_y(theta) (-e_z))|^2
/// + I/2 theta'^2), from theta = theta' = 0 (at rest relative to the support).
#[test]
fn shaken_pendulum_matches_its_lagrange_equation() {
    let case = Case::from_toml(&case_file("shaken-pendulum.toml")).expect("case");
    compare(&case, &shaken_reference(0.0), "shaken support");
}

/// cases/driven-cart-pendulum.toml: the same pendulum hinged to a cart on a rail,
/// the cart's centre driven along x by X(t) = A sin(W t) (`[[system.drives]]`, a
/// rheonomic constraint). The swing angle obeys the shaken pendulum's equation; the
/// drive starts at X'(0) = A W, and the run's start is the impulse that brings the
/// cart to that speed, which conserves the angular momentum about the hinge,
/// J theta' - m l X' cos(theta), so theta'(0) = m l A W / J. The natural-coordinate
/// formulations run it with the bounds of `runs`; the rail's slide must be X(t) to
/// round-off of the constraint (the drive row is linear in q); joint coordinates
/// refuse it with an error naming the drive and the formulations that take it.
#[test]
fn driven_cart_pendulum_matches_the_shaken_pendulum_equation() {
    let case = Case::from_toml(&case_file("driven-cart-pendulum.toml")).expect("case");
    let (a, w) = (0.2, 2.0 * std::f64::consts::PI);
    let reference = shaken_reference(M * L * a * w / J);
    let mut natural: Vec<_> = runs()
        .into_iter()
        .filter(|r| r.0 != FormulationKind::JointCoordinates)
        .collect();
    assert!(!natural.is_empty());
    if cfg!(feature = "ida") {
        // Index-3 with IDA, the loosest of the forms (INDEX3_BOUND).
        natural.push((
            FormulationKind::Index3,
            BackendConfig::Ida {
                rtol: 1e-9,
                atol: 1e-11,
                max_order: 5,
            },
            INDEX3_BOUND,
        ));
    }
    compare_angle(&case, 1, &reference, "driven cart", &natural);
    let rec = run(&case);
    let slide = rec
        .iter()
        .map(|r| (r.angles[0] - a * (w * r.t).sin()).abs())
        .fold(0.0, f64::max);
    println!("driven cart: max |slide - X(t)| = {slide:.1e} m");
    assert!(slide < 1e-9, "slide off the drive by {slide:e} m");
    // The drive as a cosine, X(t) = A cos(W t): it starts at X = A, at rest. The start
    // moves the cart there along its rail (the correction in joint coordinates leaves
    // the hinge alone), so the pendulum hangs at rest and theta'' follows
    // X'' = -A W^2 cos(W t).
    let cosine = Case::from_toml(&case_file("driven-cart-pendulum.toml").replace(
        "omega = 6.283185307179586 }",
        "omega = 6.283185307179586, phase = 1.5707963267948966 }",
    ))
    .expect("cosine case");
    let reference = rk4_reference(
        |t, th, _| (M * L * (-a * w * w * (w * t).cos()) * th.cos() - M * G * L * th.sin()) / J,
        [0.0, 0.0],
        1e-4,
        100,
        501,
    );
    let rc = run(&cosine);
    assert!((rc[0].angles[0] - a).abs() < 1e-12, "{:?}", rc[0].angles);
    assert!(rc[0].angles[1].abs() < 1e-12 && rc[0].rates[1].abs() < 1e-12);
    compare_angle(&cosine, 1, &reference, "cosine-driven cart", &natural[..1]);
    // The drive's force on the cart: the rail takes no force along x and the hinge
    // is internal, so it is the rate of the x-momentum, F = m_c X'' + m x_G'' with
    // x_G = X - l sin(theta): F = (m_c + m) X'' - m l (theta'' cos - theta'^2 sin),
    // theta'' from the equation of motion. The multipliers come from the index-1
    // system at each recorded state, so they carry the state's integration error
    // (1e-11 rad here): bound 1e-8 of the largest force.
    let mc = 2.0;
    let mut worst: f64 = 0.0;
    let mut fmax: f64 = 0.0;
    for r in &rec {
        let (th, thd) = (r.angles[1], r.rates[1]);
        let xdd = -a * w * w * (w * r.t).sin();
        let thdd = (M * L * xdd * th.cos() - M * G * L * th.sin()) / J;
        let f = (mc + M) * xdd - M * L * (thdd * th.cos() - thd * thd * th.sin());
        worst = worst.max((r.drive_forces[0] - f).abs());
        fmax = fmax.max(f.abs());
    }
    println!("driven cart: drive force off the momentum balance by {worst:.2e} N of {fmax:.2} N");
    assert!(fmax > 1.0 && worst < 1e-8 * fmax, "{worst:e} N of {fmax} N");
    let mut jc = case.clone();
    jc.solver.formulation = FormulationKind::JointCoordinates;
    let err = run_case(&jc, &mut Vec::<Record>::new())
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    for want in ["drives.shaker", "index-1", "ggl", "index-3"] {
        assert!(
            err.contains(want),
            "joint coordinates: {err:?} lacks {want}"
        );
    }
}

/// The pendulum as a free body, no joint at all, its pivot driven in x, y and z
/// (x as the cart above, y and z held): three drive rows make the moving spherical
/// joint, and the motion from the same impulsive start (the angular momentum about
/// the pivot is unchanged) is the cart's planar swing, about y, read here from the
/// tip's position, theta = atan2(-(x_tip - x_pivot), -(z_tip - z_pivot)). Bounds as
/// in `runs`: the out-of-plane motion is zero by symmetry and stays at round-off.
#[test]
fn free_body_with_a_driven_point_swings_like_the_hinged_one() {
    let text = r#"
name = "driven-free-pendulum"
gravity = [0.0, 0.0, -9.81]

[[system.bodies]]
name = "bob"
mass = 1.0
cg = [0.0, 0.0, -1.0]
principal_inertia = [0.01, 0.01, 0.01]
points = { pivot = [0.0, 0.0, 0.0], tip = [0.0, 0.0, -1.0] }
vectors = { axis = [0.0, 1.0, 0.0] }

[[system.drives]]
name = "shaker"
body = "bob"
point = "pivot"
x = { kind = "sine", amplitude = 0.2, omega = 6.283185307179586 }
y = { kind = "zero" }
z = { kind = "zero" }

[solver]
formulation = { kind = "index-1" }
backend = { kind = "dopri5", rtol = 1e-10, atol = 1e-12 }
t_end = 5.0
output_dt = 0.01
"#;
    let case = Case::from_toml(text).expect("case");
    let (model, _) = case.model().expect("model");
    let slot = |name: &str| {
        model
            .slot_names
            .iter()
            .position(|n| n == name)
            .unwrap_or_else(|| panic!("no slot {name} in {:?}", model.slot_names))
    };
    let (pivot, tip) = (slot("bob.pivot"), slot("bob.tip"));
    let (a, w) = (0.2, 2.0 * std::f64::consts::PI);
    let reference = shaken_reference(M * L * a * w / J);
    for (f, b, bound) in runs()
        .into_iter()
        .filter(|r| r.0 != FormulationKind::JointCoordinates)
    {
        let mut c = case.clone();
        c.solver.formulation = f;
        c.solver.backend = b;
        let rec = run(&c);
        assert_eq!(rec.len(), reference.len());
        let (mut err, mut off_plane) = (0.0f64, 0.0f64);
        for (r, th) in rec.iter().zip(&reference) {
            let d: Vec<f64> = (0..3)
                .map(|k| r.q[3 * tip + k] - r.q[3 * pivot + k])
                .collect();
            err = err.max((f64::atan2(-d[0], -d[2]) - th).abs());
            off_plane = off_plane.max(d[1].abs().max(r.q[3 * pivot + 1].abs()));
        }
        println!(
            "driven free body, {} / {}: max |theta - Lagrange| = {err:.2e} rad, \
             out of plane {off_plane:.1e} m",
            f.name(),
            b.name()
        );
        assert!(err < bound, "{}: {err:e} >= {bound:e}", f.name());
        assert!(off_plane < 1e-9, "{}: out of plane {off_plane:e}", f.name());
    }
}

/// The same pendulum on a support that pitches about the pivot by
/// beta(t) = B sin(W t), with a torsion spring k on the hinge: the absolute swing
/// angle phi = beta + theta obeys J phi'' + m g l sin(phi) = -k (phi - beta), from
/// phi = 0 and phi' = beta'(0) = B W (at rest relative to the support). The centre of
/// rotation is the pivot, offset from the global origin to test `center`.
#[test]
fn pitching_support_matches_its_lagrange_equation() {
    let text = case_file("shaken-pendulum.toml")
        .replace(
            "x = { kind = \"sine\", amplitude = 0.2, omega = 6.283185307179586 }",
            "center = [0.5, 0.0, 2.0]\n\
             pitch = { kind = \"sine\", amplitude = 0.3, omega = 4.39822971502571 }",
        )
        .replace(
            "[0.0, 0.0, 0.0], tip = [0.0, 0.0, -1.0]",
            "[0.5, 0.0, 2.0], tip = [0.5, 0.0, 1.0]",
        )
        .replace("cg = [0.0, 0.0, -1.0]", "cg = [0.5, 0.0, 1.0]")
        .replace("axis = \"axis\"", "axis = \"axis\"\nstiffness = [20.0]")
        .replace(
            "[solver]",
            "[system.ground]\npoints = { hub = [0.5, 0.0, 2.0] }\n\n[solver]",
        )
        .replace("parent_point = \"origin\"", "parent_point = \"hub\"");
    let case = Case::from_toml(&text).expect("pitching case");
    let (b, w, k) = (0.3, 4.39822971502571, 20.0);
    let beta = |t: f64| b * (w * t).sin();
    // The reference integrates phi; the joint angle is phi - beta.
    let phi = rk4_reference(
        |t, ph, _| (-M * G * L * ph.sin() - k * (ph - beta(t))) / J,
        [0.0, b * w],
        1e-4,
        100,
        501,
    );
    let theta: Vec<f64> = phi
        .iter()
        .enumerate()
        .map(|(i, ph)| ph - beta(i as f64 * 0.01))
        .collect();
    compare(&case, &theta, "pitching support");
}

/// A spatial chain (universal joint with springs, then a revolute with a spring)
/// hanging from a support driven in all six components at once: every formulation
/// and backend gives the same motion. Reference: joint coordinates at rtol 1e-12; the
/// bounds (m) are about 10 x the integration error measured at rtol 1e-9 (4e-10 m
/// joint coordinates, 1e-9 index-1 / Dopri5, 8e-9 index-1 / IDA, 2e-9 GGL / IDA).
#[test]
fn six_component_support_motion_agrees_across_formulations() {
    let text = r#"
name = "driven-chain"
gravity = [0.0, 0.0, -9.81]

[motion]
kind = "rigid"
center = [0.1, -0.2, 0.3]
x = { kind = "sine", amplitude = 0.05, omega = 5.0 }
y = { kind = "sine", amplitude = 0.04, omega = 3.0, phase = 0.5 }
z = { kind = "table", t = [0.0, 0.3, 0.6, 1.0], s = [0.0, 0.02, -0.01, 0.0] }
roll = { kind = "sine", amplitude = 0.1, omega = 4.0 }
pitch = { kind = "sine", amplitude = 0.15, omega = 2.0, offset = 0.05 }
yaw = { kind = "ramp", rate = 0.5 }

[[system.bodies]]
name = "upper"
mass = 2.0
cg = [0.05, 0.0, -0.5]
inertia = [[0.2, 0.01, 0.0], [0.01, 0.18, 0.02], [0.0, 0.02, 0.03]]
points = { top = [0.0, 0.0, 0.0], bottom = [0.0, 0.0, -1.0] }
vectors = { ex = [1.0, 0.0, 0.0], ey = [0.0, 1.0, 0.0] }

[[system.bodies]]
name = "lower"
mass = 1.0
cg = [0.0, 0.05, -1.4]
inertia = [[0.06, 0.0, 0.01], [0.0, 0.07, 0.0], [0.01, 0.0, 0.02]]
points = { top = [0.0, 0.0, -1.0] }
vectors = { ex = [1.0, 0.0, 0.0], ey = [0.0, 1.0, 0.0] }

[[system.joints]]
name = "shoulder"
kind = "universal"
parent = "ground"
child = "upper"
point = "top"
parent_point = "origin"
parent_axis = "x"
axis = "ey"
stiffness = [40.0, 30.0]
damping = [0.2, 0.1]

[[system.joints]]
name = "elbow"
kind = "revolute"
parent = "upper"
child = "lower"
point = "top"
parent_point = "bottom"
axis = "ex"
stiffness = [15.0]

[solver]
formulation = { kind = "joint-coordinates" }
backend = { kind = "dopri5", rtol = 1e-12, atol = 1e-14 }
t_end = 1.0
output_dt = 0.01
"#;
    let case = Case::from_toml(text).expect("driven chain");
    let reference = run(&case);
    let scale = reference
        .iter()
        .flat_map(|r| r.q.iter().zip(&reference[0].q).map(|(a, b)| (a - b).abs()))
        .fold(0.0, f64::max);
    assert!(scale > 0.05, "the chain hardly moves: {scale}");
    // The ground's own slots follow the prescribed pose exactly in joint coordinates.
    let model = case.model().expect("model").0;
    for r in &reference {
        let pose = model.root_pose(r.t);
        for &s in &model.root.slots {
            let (x, v, _) = model.root_slot(&pose, s);
            for k in 0..3 {
                assert!((r.q[3 * s + k] - x[k]).abs() < 1e-14);
                assert!((r.qd[3 * s + k] - v[k]).abs() < 1e-14);
            }
        }
    }
    let mut runs: Vec<(FormulationKind, BackendConfig, f64)> = vec![
        (
            FormulationKind::JointCoordinates,
            BackendConfig::Dopri5 {
                rtol: 1e-9,
                atol: 1e-11,
            },
            5e-9,
        ),
        (
            FormulationKind::Index1 {
                alpha: 0.0,
                beta: 0.0,
                projection: true,
            },
            BackendConfig::Dopri5 {
                rtol: 1e-9,
                atol: 1e-11,
            },
            1e-8,
        ),
    ];
    if cfg!(feature = "ida") {
        for f in [
            FormulationKind::Index1 {
                alpha: 0.0,
                beta: 0.0,
                projection: true,
            },
            FormulationKind::Ggl,
        ] {
            runs.push((
                f,
                BackendConfig::Ida {
                    rtol: 1e-9,
                    atol: 1e-11,
                    max_order: 5,
                },
                1e-7,
            ));
        }
    }
    for (f, b, bound) in runs {
        let mut c = case.clone();
        c.solver.formulation = f;
        c.solver.backend = b;
        let rec = run(&c);
        assert_eq!(rec.len(), reference.len());
        let err = rec
            .iter()
            .zip(&reference)
            .flat_map(|(a, b)| a.q.iter().zip(&b.q).map(|(x, y)| (x - y).abs()))
            .fold(0.0, f64::max);
        let phi = rec.iter().map(|r| r.phi_norm).fold(0.0, f64::max);
        let phid = rec.iter().map(|r| r.phid_norm).fold(0.0, f64::max);
        println!(
            "driven chain, {} / {}: max |q - q_ref| = {err:.2e} m of {scale:.3}, \
             max |Phi| = {phi:.1e}, max |Phi'| = {phid:.1e}",
            f.name(),
            b.name()
        );
        assert!(err < bound, "{}: {err:e}", f.name());
        assert!(phid < 1e-5, "{}: velocity constraints {phid:e}", f.name());
    }
}

/// The energy balance of a prescribed motion: E(t) + dissipated(t) - W(t) = E(0),
/// with W the work of the rheonomic constraints (`Record::prescribed_work`, the
/// trapezoidal rule over the output times of the power lambda^T Phi_t). Its error is
/// the trapezoidal rule's, O(dt^2): halving the output step must divide it by about
/// 4 (3 to 5 allowed), which a wrong sign or a missing term, an O(1) error that does
/// not shrink, would not do. Its size, (T dt^2 / 12) max |P''|, is about 1e-3 of the
/// work at dt = 0.01 s for these 1 Hz motions (bound 3e-3). On the shaken pendulum (root motion; joint coordinates,
/// the multipliers from the index-1 system at the recorded states) and on the
/// driven cart (a drive; index-1).
#[test]
fn prescribed_work_closes_the_energy_balance() {
    for (file, f) in [
        ("shaken-pendulum.toml", FormulationKind::JointCoordinates),
        (
            "driven-cart-pendulum.toml",
            FormulationKind::Index1 {
                alpha: 0.0,
                beta: 0.0,
                projection: true,
            },
        ),
    ] {
        let mut case = Case::from_toml(&case_file(file)).expect("case");
        case.solver.formulation = f;
        case.solver.t_end = 2.0;
        let mut errs = vec![];
        for dt in [0.01, 0.005] {
            case.solver.output_dt = dt;
            let rec = run(&case);
            let e0 = rec[0].energy.total();
            let work = rec
                .iter()
                .map(|r| r.prescribed_work.abs())
                .fold(0.0, f64::max);
            let err = rec
                .iter()
                .map(|r| (r.energy.total() + r.dissipated - r.prescribed_work - e0).abs())
                .fold(0.0, f64::max);
            println!(
                "{file}, output every {dt} s: balance error {err:.3e} J, |W| up to {work:.3} J"
            );
            assert!(
                work > 0.1,
                "{file}: the motion does hardly any work ({work})"
            );
            errs.push((err, work));
        }
        let ratio = errs[0].0 / errs[1].0;
        for (err, work) in errs {
            assert!(err < 3e-3 * work, "{file}: {err:e} J of {work} J");
        }
        assert!(
            (3.0..5.0).contains(&ratio),
            "{file}: error ratio {ratio} on halving dt"
        );
    }
}
