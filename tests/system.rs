//! The general multibody input (`[system]`): constraint derivatives of every joint
//! kind, joint-coordinate kinematics, and closed-form anchors for springs, sliders,
//! pendulums and time-dependent loads.
use faer::Mat;
use wingdyn::case::{BackendConfig, Case};
use wingdyn::formulation::modes::modes;
use wingdyn::formulation::{FormulationKind, JointCoordinates};
use wingdyn::model::Model;
use wingdyn::run::run_case;
use wingdyn::run::Record;

mod common;

fn case_file(name: &str) -> String {
    std::fs::read_to_string(format!("{}/cases/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn run(c: &Case) -> Vec<Record> {
    let mut r = vec![];
    run_case(c, &mut r).unwrap_or_else(|e| panic!("{}: {e}", c.name));
    r
}

const SOLVER: &str = r#"
[solver]
formulation = { kind = "joint-coordinates" }
backend = { kind = "dopri5", rtol = 1e-11, atol = 1e-13 }
t_end = 1.0
output_dt = 0.01
"#;

/// A tree with one joint of every kind, plus a spring and a loop-free chain:
/// ground -revolute- a -universal- b -spherical- c -prismatic- d -weld- e
/// (`tests/common`).
fn every_joint() -> String {
    common::every_joint(SOLVER)
}

fn perturbed(model: &Model, scale: f64) -> (Vec<f64>, Vec<f64>) {
    let n = model.nq();
    let q = model
        .q_ref
        .iter()
        .enumerate()
        .map(|(i, v)| v + scale * ((i * 7919 % 13) as f64 / 13.0 - 0.5))
        .collect();
    let qd = (0..n)
        .map(|i| (i * 104729 % 17) as f64 / 17.0 - 0.5)
        .collect();
    (q, qd)
}

/// Phi_q of every joint kind (weld, spherical, revolute, universal, prismatic), the
/// extra-slot ties and the rigid-body rows against central differences of Phi, and
/// gamma against the directional derivative of Phi_q q' along q' (away from the
/// constraint manifold, so nothing vanishes by accident). The rows are at most
/// quadratic: central differences are exact to round-off, hence 1e-7.
#[test]
fn phi_q_and_gamma_of_every_joint_kind_match_finite_differences() {
    let case = Case::from_toml(&every_joint()).unwrap();
    let (model, _) = case.model().unwrap();
    let (n, m) = (model.nq(), model.nc());
    let (q, qd) = perturbed(&model, 0.05);
    let mut jac = Mat::zeros(m, n);
    model.phi_q(&q, &mut jac);
    let h = 1e-6;
    let (mut p1, mut p2) = (vec![0.0; m], vec![0.0; m]);
    let mut worst: f64 = 0.0;
    for j in 0..n {
        let mut qp = q.clone();
        qp[j] += h;
        model.phi(&qp, 0.3, &mut p1);
        qp[j] -= 2.0 * h;
        model.phi(&qp, 0.3, &mut p2);
        for r in 0..m {
            worst = worst.max((jac[(r, j)] - (p1[r] - p2[r]) / (2.0 * h)).abs());
        }
    }
    let mut gamma = vec![0.0; m];
    model.gamma(&q, &qd, 0.0, &mut gamma);
    let (mut ja, mut jb) = (Mat::zeros(m, n), Mat::zeros(m, n));
    let qa: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
    let qb: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
    model.phi_q(&qa, &mut ja);
    model.phi_q(&qb, &mut jb);
    let rows = model.bilinear.len() + 3 * model.linear.len();
    let mut worst_g: f64 = 0.0;
    for r in 0..rows {
        let d: f64 = (0..n)
            .map(|j| (ja[(r, j)] - jb[(r, j)]) / (2.0 * h) * qd[j])
            .sum();
        worst_g = worst_g.max((gamma[r] + d).abs());
    }
    println!("{m} rows x {n} coordinates: |Phi_q - FD| {worst:.1e}, |gamma - FD| {worst_g:.1e}");
    assert!(worst < 1e-7, "Phi_q: {worst:e}");
    assert!(worst_g < 1e-7, "gamma: {worst_g:e}");
    // Every kind contributes rows: 5 bodies x 6 rigid rows + joint rows
    // (revolute 2, universal 1, prismatic 5, weld 3) bilinear.
    assert_eq!(model.bilinear.len(), 30 + 2 + 1 + 5 + 3);
}

/// Joint-coordinate kinematics of the same tree at a random state: positions satisfy
/// Phi = 0 to round-off, R's columns are the derivatives of q(theta) (central
/// differences, O(h^2) ~ 1e-9), Phi_q R = 0, q' = R theta', and the bias
/// acceleration equals the time derivative of q' along theta'' = 0.
#[test]
fn joint_coordinate_kinematics_of_every_joint_kind() {
    let case = Case::from_toml(&every_joint()).unwrap();
    let (model, _) = case.model().unwrap();
    let d = model.ndof();
    assert_eq!(d, 1 + 2 + 3 + 1);
    let mut jc = JointCoordinates::new(model.clone()).unwrap();
    let th: Vec<f64> = (0..d)
        .map(|i| 0.3 * ((i * 37 % 11) as f64 / 11.0 - 0.4))
        .collect();
    let thd: Vec<f64> = (0..d).map(|i| (i * 53 % 7) as f64 / 7.0 - 0.5).collect();
    let k = jc.kinematics(&th, &thd, 0.0).clone();
    let (n, m) = (model.nq(), model.nc());
    let mut phi = vec![0.0; m];
    model.phi(&k.q, 0.0, &mut phi);
    let viol = phi.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(viol < 1e-12, "Phi(q(theta)) = {viol:e}");
    let mut jac = Mat::zeros(m, n);
    model.phi_q(&k.q, &mut jac);
    let pr = &jac * &k.r;
    let mut worst_pr: f64 = 0.0;
    for i in 0..m {
        for j in 0..d {
            worst_pr = worst_pr.max(pr[(i, j)].abs());
        }
    }
    assert!(worst_pr < 1e-12, "Phi_q R = {worst_pr:e}");
    let h = 1e-5;
    let zero = vec![0.0; d];
    let mut worst_r: f64 = 0.0;
    for j in 0..d {
        let mut tp = th.clone();
        tp[j] += h;
        let qp = jc.kinematics(&tp, &zero, 0.0).q.clone();
        tp[j] -= 2.0 * h;
        let qm = jc.kinematics(&tp, &zero, 0.0).q.clone();
        for i in 0..n {
            worst_r = worst_r.max((k.r[(i, j)] - (qp[i] - qm[i]) / (2.0 * h)).abs());
        }
    }
    let mut worst_v: f64 = 0.0;
    for i in 0..n {
        let v: f64 = (0..d).map(|j| k.r[(i, j)] * thd[j]).sum();
        worst_v = worst_v.max((v - k.qd[i]).abs());
    }
    let shift = |s: f64| -> Vec<f64> { th.iter().zip(&thd).map(|(a, b)| a + s * b).collect() };
    let vp = jc.kinematics(&shift(h), &thd, 0.0).qd.clone();
    let vm = jc.kinematics(&shift(-h), &thd, 0.0).qd.clone();
    let mut worst_b: f64 = 0.0;
    for i in 0..n {
        worst_b = worst_b.max((k.bias[i] - (vp[i] - vm[i]) / (2.0 * h)).abs());
    }
    println!("|R - FD| {worst_r:.1e}, |R theta' - q'| {worst_v:.1e}, |bias - FD| {worst_b:.1e}");
    assert!(worst_r < 1e-8, "R: {worst_r:e}");
    assert!(worst_v < 1e-12, "q': {worst_v:e}");
    assert!(worst_b < 1e-8, "bias: {worst_b:e}");
}

/// The damped tree with every joint kind and a point-to-point spring-damper, run with
/// joint coordinates and with index-1 (projected), 1 s at rtol 1e-11: the two agree
/// to 1e-7 of the motion, and mechanical energy + dissipated energy stays constant to
/// 1e-6 of the initial energy (the dissipated energy is integrated by the trapezoidal
/// rule over 0.002 s outputs: O(dt^2) error; 1.0e-6 at 0.01 s, so about 4e-8 here).
#[test]
fn every_joint_kind_runs_in_joint_coordinates_and_index1() {
    let mut case = Case::from_toml(&every_joint()).unwrap();
    case.system.as_mut().unwrap().joints[0].initial = vec![0.4];
    case.system.as_mut().unwrap().joints[2].initial_rate = vec![0.5, -0.3, 0.8];
    case.solver.output_dt = 0.002;
    let a = run(&case);
    case.solver.formulation = FormulationKind::Index1 {
        alpha: 0.0,
        beta: 0.0,
        projection: true,
    };
    let b = run(&case);
    let scale = a
        .iter()
        .flat_map(|r| r.q.iter().zip(&a[0].q).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    let diff = a
        .iter()
        .zip(&b)
        .flat_map(|(x, y)| x.q.iter().zip(&y.q).map(|(u, v)| (u - v).abs()))
        .fold(0.0, f64::max);
    let e0 = a[0].energy.total();
    let balance = a
        .iter()
        .map(|r| (r.energy.total() + r.dissipated - e0).abs())
        .fold(0.0, f64::max)
        / e0.abs();
    println!(
        "every joint: jc vs index-1 {:.2e} of {scale:.3}, energy balance {balance:.2e}",
        diff / scale
    );
    assert!(diff < 1e-7 * scale, "jc vs index-1: {diff:e}");
    assert!(a.last().unwrap().dissipated > 0.0);
    assert!(balance < 1e-6, "energy balance {balance:e}");
}

fn slider(extra: &str) -> String {
    format!(
        r#"
name = "slider"
gravity = [0.0, 0.0, 0.0]
{extra}
[[system.bodies]]
name = "block"
mass = 2.0
cg = [0.0, 0.0, 0.0]
principal_inertia = [0.01, 0.01, 0.01]
points = {{ centre = [0.0, 0.0, 0.0] }}
vectors = {{ slide = [0.0, 0.6, 0.8] }}

[[system.joints]]
name = "rail"
kind = "prismatic"
parent = "ground"
child = "block"
point = "centre"
axis = "slide"
initial = [-0.1]

[[system.springs]]
name = "spring"
body_a = "ground"
point_a = "anchor"
body_b = "block"
point_b = "centre"
stiffness = 200.0
damping = DAMPING

[system.ground]
points = {{ anchor = [0.0, 0.6, 0.8] }}
{SOLVER}"#
    )
}

/// Position along the slide from the records.
fn slide(r: &Record) -> f64 {
    r.angles[0]
}

/// A 2 kg block on an oblique prismatic joint, held by a point-to-point spring along
/// the slide (k = 200 N/m), released 0.1 m from rest length: x(t) = x0 cos(omega t),
/// omega = sqrt(k / m) = 10 rad/s (closed form). Integrated at rtol 1e-11, the
/// largest difference over three periods is held to 1e-10 m (measured 1.5e-12);
/// with damping c = 0.4 N s/m (zeta = 0.01) the response is
/// x0 e^(-zeta omega t) (cos omega_d t + zeta omega / omega_d sin omega_d t) and the
/// logarithmic decrement over one damped period, ln(x(t) / x(t + T_d)), equals
/// 2 pi zeta / sqrt(1 - zeta^2) to 1e-6 relative.
#[test]
fn point_to_point_spring_mass_oscillator() {
    let (k, m, x0) = (200.0f64, 2.0f64, -0.1f64);
    let wn = (k / m).sqrt();
    for c in [0.0, 0.4] {
        let mut case = Case::from_toml(&slider("").replace("DAMPING", &c.to_string())).unwrap();
        let zeta = c / (2.0 * (k * m).sqrt());
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let td = 2.0 * std::f64::consts::PI / wd;
        case.solver.output_dt = td / 50.0;
        case.solver.t_end = 3.0 * td;
        let recs = run(&case);
        let exact = |t: f64| {
            x0 * (-zeta * wn * t).exp() * ((wd * t).cos() + zeta * wn / wd * (wd * t).sin())
        };
        let err = recs
            .iter()
            .map(|r| (slide(r) - exact(r.t)).abs())
            .fold(0.0, f64::max);
        let i = 50;
        let dec = (slide(&recs[0]) / slide(&recs[2 * i])).ln() / 2.0;
        let dec_exact = 2.0 * std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt();
        println!("spring-mass c = {c}: max |x - x_exact| {err:.2e} m; log decrement {dec:.9} vs {dec_exact:.9}");
        assert!(err < 1e-10, "c = {c}: {err:e}");
        if c == 0.0 {
            let e0 = recs[0].energy.total();
            let drift = recs
                .iter()
                .map(|r| (r.energy.total() - e0).abs() / e0)
                .fold(0.0, f64::max);
            assert!(drift < 1e-9, "energy drift {drift:e}");
        } else {
            assert!(
                (dec / dec_exact - 1.0).abs() < 1e-6,
                "log decrement {dec} vs {dec_exact}"
            );
        }
    }
}

/// The same slider with a joint spring instead (k = 200 N/m on the prismatic joint,
/// rest 0.05 m) and gravity along -z: the equilibrium is
/// x_eq = rest - m g e_z / k (e_z = 0.8 the slide's z component) and
/// x(t) = x_eq + (x0 - x_eq) cos(omega t) (closed form), to 1e-10 m (measured 5.5e-13).
#[test]
fn prismatic_slider_with_joint_spring_under_gravity() {
    let text = slider("")
        .replace("DAMPING", "0.0")
        .replace("stiffness = 200.0\ndamping = 0.0", "stiffness = 0.0")
        .replace(
            "initial = [-0.1]",
            "initial = [-0.1]\nstiffness = [200.0]\nrest = [0.05]",
        )
        .replace("gravity = [0.0, 0.0, 0.0]", "gravity = [0.0, 0.0, -9.81]");
    let case = Case::from_toml(&text).unwrap();
    let recs = run(&case);
    let (k, m) = (200.0f64, 2.0f64);
    let w = (k / m).sqrt();
    let x_eq = 0.05 - m * 9.81 * 0.8 / k;
    let err = recs
        .iter()
        .map(|r| (slide(r) - (x_eq + (-0.1 - x_eq) * (w * r.t).cos())).abs())
        .fold(0.0, f64::max);
    println!("prismatic slider: max error {err:.2e} m");
    assert!(err < 1e-10, "{err:e}");
}

/// Time-function loads on the undamped spring-mass (omega_n = 10 rad/s), from rest at
/// the spring's rest length: a step force F at t0 gives
/// x = F / k (1 - cos omega_n (t - t0)) after t0; a sine force F sin(omega t) gives
/// x = F / k / (1 - r^2) (sin omega t - r sin omega_n t), r = omega / omega_n; a
/// torque (a force on the prismatic joint) through a linear table ramp F t / t1 up to
/// t1 gives x = F / (k t1) (t - sin(omega_n t) / omega_n) before t1. Closed forms;
/// held to 1e-10 m (measured 5e-14 to 2.3e-13) (the step is at an output time, so the integrator stops on it).
#[test]
fn time_function_loads_against_forced_response() {
    let (k, m, f) = (200.0f64, 2.0f64, 5.0f64);
    let wn = (k / m).sqrt();
    let base = slider("")
        .replace("DAMPING", "0.0")
        .replace("initial = [-0.1]", "");
    type Exact = Box<dyn Fn(f64) -> f64>;
    let cases: Vec<(&str, String, Exact)> = vec![
        (
            "step",
            r#"
[[system.loads]]
kind = "force"
body = "block"
point = "centre"
force = [0.0, 3.0, 4.0]
time = { kind = "step", time = 0.2 }
"#
            .into(),
            Box::new(move |t: f64| {
                if t < 0.2 {
                    0.0
                } else {
                    f / k * (1.0 - (wn * (t - 0.2)).cos())
                }
            }),
        ),
        (
            "sine",
            r#"
[[system.loads]]
kind = "force"
body = "block"
point = "centre"
force = [0.0, 0.6, 0.8]
time = { kind = "sine", amplitude = 5.0, frequency = 0.7957747154594768 }
"#
            .into(),
            Box::new(move |t: f64| {
                let w = 5.0;
                let r = w / wn;
                f / k / (1.0 - r * r) * ((w * t).sin() - r * (wn * t).sin())
            }),
        ),
        (
            "table torque",
            r#"
[[system.loads]]
kind = "torque"
joint = "rail"
torque = 5.0
time = { kind = "table", t = [0.0, 2.0], value = [0.0, 1.0] }
"#
            .into(),
            Box::new(move |t: f64| f / (k * 2.0) * (t - (wn * t).sin() / wn)),
        ),
    ];
    for (name, load, exact) in cases {
        let text = base.replace("[system.ground]", &format!("{load}\n[system.ground]"));
        let case = Case::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let recs = run(&case);
        let err = recs
            .iter()
            .map(|r| (slide(r) - exact(r.t)).abs())
            .fold(0.0, f64::max);
        let peak = recs.iter().map(|r| slide(r).abs()).fold(0.0, f64::max);
        println!("{name}: max error {err:.2e} m (peak {peak:.4} m)");
        assert!(peak > 1e-3, "{name}: no response");
        assert!(err < 1e-10, "{name}: {err:e}");
    }
    let _ = m;
}

/// A step force between output times, integrated by Dopri5 at a loose tolerance
/// (rtol 1e-6): the run stops just before the switch and restarts on it
/// (`Model::breaks`), so no step straddles the jump and the response after it,
/// x = F / k (1 - cos omega_n (t - t0)), is as accurate as a smooth run. Measured
/// 4.5e-10 m (joint coordinates; index-1 alike); stepping across the jump, as before
/// the breaks, gave 2.3e-8 m here (and 2.6e-6 m on the bundled slider, released
/// 0.1 m off rest with the step at 0.5 s). Bound 2e-9 m over 1 s. (A BDF method gains
/// nothing measurable here: its error test already shrinks the step at the jump and
/// its global error, 1.1e-8 m, dominates.)
#[test]
fn step_load_between_outputs_restarts_the_integration() {
    let (k, f, t0) = (200.0f64, 5.0f64, 0.2345f64);
    let wn = (k / 2.0f64).sqrt();
    let text = slider("")
        .replace("DAMPING", "0.0")
        .replace("initial = [-0.1]", "")
        .replace(
            "[system.ground]",
            "[[system.loads]]\nkind = \"force\"\nbody = \"block\"\npoint = \"centre\"\n\
             force = [0.0, 3.0, 4.0]\ntime = { kind = \"step\", time = 0.2345 }\n\n[system.ground]",
        );
    let case = Case::from_toml(&text).expect("case");
    let (model, _) = case.model().expect("model");
    assert_eq!(model.breaks(), vec![t0]);
    for formulation in [
        FormulationKind::JointCoordinates,
        FormulationKind::Index1 {
            alpha: 0.0,
            beta: 0.0,
            projection: true,
        },
    ] {
        let mut c = case.clone();
        c.solver.formulation = formulation;
        c.solver.backend = BackendConfig::Dopri5 {
            rtol: 1e-6,
            atol: 1e-9,
        };
        let recs = run(&c);
        let err = recs
            .iter()
            .map(|r| {
                let x = if r.t < t0 {
                    0.0
                } else {
                    f / k * (1.0 - (wn * (r.t - t0)).cos())
                };
                (slide(r) - x).abs()
            })
            .fold(0.0, f64::max);
        println!(
            "step at {t0} s, {} / dopri5: max error {err:.2e} m",
            formulation.name()
        );
        assert!(err < 2e-9, "{}: {err:e} m", formulation.name());
    }
}

/// GGL with IDA: 50 x rtol (measured 2.6e-8). The chain at these amplitudes
/// amplifies any perturbation, and the error follows the round-off of IDA's
/// Newton iterations: 8.6e-9 with `h` on the multipliers `mu` in the error
/// weights and a dense LU, 9.0e-9 with `h` and the sparse LU, 1.2e-8 with GGL's
/// `h^2` (`Ggl::error_weight_powers`) and the dense LU, 2.6e-8 with `h^2` and the
/// sparse LU. The `h^2` weights are what let GGL run at rtol 1e-12
/// (tests/squeezer.rs).
const GGL_BOUND: f64 = 5e-8;
/// Index-3 with IDA: its velocities are not controlled (their error weights are
/// scaled by h and they are left out of IDA's error test; tests/cross.rs), so about
/// 2 x the measured 1.5e-5 (1.9e-6 while the velocities were in the error test,
/// which stopped the conical pendulum).
const INDEX3_BOUND: f64 = 3e-5;

/// The bundled double pendulum (cases/double-pendulum.toml), released from the
/// horizontal: energy is conserved to 1e-8 (measured 2.4e-10) of the potential-energy scale m g L over
/// 5 s at rtol 1e-9, and joint coordinates, index-1 with
/// projection and index-1 with Baumgarte terms agree with a reference (joint
/// coordinates at rtol 1e-12) to 1e-6 of the motion over 2 s with Dopri5, diffsol BDF
/// and IDA (index-1) at rtol 1e-9 (measured 2e-10 to 2e-9, IDA 4.3e-8); GGL and
/// index-3 with IDA to the bounds above.
#[test]
fn double_pendulum_energy_and_formulations_agree() {
    let mut case = Case::from_toml(&case_file("double-pendulum.toml")).unwrap();
    let recs = run(&case);
    let e0 = recs[0].energy.total();
    let drift = recs
        .iter()
        .map(|r| (r.energy.total() - e0).abs())
        .fold(0.0, f64::max)
        / (2.0 * 9.81);
    println!("double pendulum: energy drift {drift:.2e} of m g L");
    assert!(drift < 1e-8, "{drift:e}");
    case.solver.t_end = 2.0;
    let mut reference = case.clone();
    reference.solver.backend = BackendConfig::Dopri5 {
        rtol: 1e-12,
        atol: 1e-14,
    };
    let refs = run(&reference);
    let scale = refs
        .iter()
        .flat_map(|r| r.q.iter().zip(&refs[0].q).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    let mut pairs = vec![
        (
            FormulationKind::JointCoordinates,
            BackendConfig::Dopri5 {
                rtol: 1e-9,
                atol: 1e-11,
            },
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
        ),
        (
            FormulationKind::Index1 {
                alpha: 10.0,
                beta: 10.0,
                projection: false,
            },
            BackendConfig::Dopri5 {
                rtol: 1e-9,
                atol: 1e-11,
            },
        ),
        (
            FormulationKind::JointCoordinates,
            BackendConfig::DiffsolBdf {
                rtol: 1e-9,
                atol: 1e-11,
            },
        ),
    ];
    let ida = BackendConfig::Ida {
        rtol: 1e-9,
        atol: 1e-11,
        max_order: 5,
    };
    let mut bounds = vec![1e-6; pairs.len()];
    if cfg!(feature = "ida") {
        pairs.push((
            FormulationKind::Index1 {
                alpha: 0.0,
                beta: 0.0,
                projection: true,
            },
            ida,
        ));
        bounds.push(1e-6);
        pairs.push((FormulationKind::Ggl, ida));
        bounds.push(GGL_BOUND);
        pairs.push((FormulationKind::Index3, ida));
        bounds.push(INDEX3_BOUND);
    }
    for ((f, b), bound) in pairs.into_iter().zip(bounds) {
        let mut c = case.clone();
        c.solver.formulation = f;
        c.solver.backend = b;
        let recs = run(&c);
        let err = recs
            .iter()
            .zip(&refs)
            .flat_map(|(x, r)| x.q.iter().zip(&r.q).map(|(u, v)| (u - v).abs()))
            .fold(0.0, f64::max)
            / scale;
        let phi = recs.iter().map(|r| r.phi_norm).fold(0.0, f64::max);
        println!(
            "double pendulum {} / {}: error {err:.2e}, max |Phi| {phi:.1e}",
            f.name(),
            b.name()
        );
        assert!(err < bound, "{} / {}: {err:e}", f.name(), b.name());
        // Index-1 leaves the drift alone below its projection threshold,
        // 10 g (atol + rtol max(1, max |q_ref|)) = 2e-8 g for a row whose gradient
        // sums to g (measured with IDA 1.9e-8; the bound holds the drift to the
        // order of the tolerance, 1.5 x that); index-3 with IDA does not control its
        // velocities.
        let phi_bound = match f {
            FormulationKind::Index3 => 1e-6,
            FormulationKind::Index1 { .. } => 3e-8,
            _ => 1e-8,
        };
        assert!(
            phi < phi_bound,
            "{} / {}: |Phi| {phi:e}",
            f.name(),
            b.name()
        );
    }
}

/// The bundled conical pendulum (cases/spherical-pendulum.toml): started at the
/// steady conical rate Omega^2 = m g l / ((I1 - I3) cos theta) (closed form for a
/// symmetric body turning rigidly about the vertical; g / (L cos theta) for a point
/// mass), the cone angle stays at 30 degrees to 1e-9 rad over 5 s (rtol 1e-10; measured
/// 1.5e-11) and the centre of mass goes round at Omega to 1e-10 relative (measured 2.2e-12). A rate 1 % off makes the cone
/// angle wander by ~1e-2 rad, so the check can fail. The same run in index-1 agrees.
#[test]
fn conical_pendulum_against_closed_form() {
    let mut case = Case::from_toml(&case_file("spherical-pendulum.toml")).unwrap();
    let (model, _) = case.model().unwrap();
    let th0 = 30f64.to_radians();
    let (m, l, g, i1, i3) = (1.0, 1.0, 9.81, 0.01 + 1.0, 0.001);
    let omega = (m * g * l / ((i1 - i3) * th0.cos())).sqrt();
    let centre = model
        .slot_names
        .iter()
        .position(|n| n == "bob.centre")
        .unwrap();
    let cone = |r: &Record| {
        let z = r.q[3 * centre + 2];
        (-z / l).acos()
    };
    let azimuth = |r: &Record| {
        let (x, y) = (r.q[3 * centre], r.q[3 * centre + 1]);
        y.atan2(x)
    };
    for f in [
        FormulationKind::JointCoordinates,
        FormulationKind::Index1 {
            alpha: 0.0,
            beta: 0.0,
            projection: true,
        },
    ] {
        case.solver.formulation = f;
        let recs = run(&case);
        let dev = recs
            .iter()
            .map(|r| (cone(r) - th0).abs())
            .fold(0.0, f64::max);
        // Unwrapped azimuth at the end over the elapsed time.
        let mut total = 0.0;
        for w in recs.windows(2) {
            let mut d = azimuth(&w[1]) - azimuth(&w[0]);
            if d > std::f64::consts::PI {
                d -= 2.0 * std::f64::consts::PI;
            } else if d < -std::f64::consts::PI {
                d += 2.0 * std::f64::consts::PI;
            }
            total += d;
        }
        let t = recs.last().unwrap().t;
        let rate = total / t;
        println!(
            "conical pendulum {}: cone angle deviation {dev:.2e} rad, azimuth rate {rate:.10} vs {omega:.10} (rel {:.1e})",
            f.name(),
            (rate / omega - 1.0).abs()
        );
        assert!(dev < 1e-9, "{}: cone angle deviation {dev:e}", f.name());
        assert!(
            (rate / omega - 1.0).abs() < 1e-10,
            "{}: rate {rate}",
            f.name()
        );
    }
    // A wrong rate is detected.
    let sys = case.system.as_mut().unwrap();
    sys.joints[0].initial_rate = sys.joints[0]
        .initial_rate
        .iter()
        .map(|v| v * 1.01)
        .collect();
    case.solver.formulation = FormulationKind::JointCoordinates;
    let recs = run(&case);
    let dev = recs
        .iter()
        .map(|r| (cone(r) - th0).abs())
        .fold(0.0, f64::max);
    assert!(
        dev > 1e-3,
        "1 % off the steady rate: deviation only {dev:e}"
    );
}

/// Body initial velocities are turned into joint rates by the mass-weighted least
/// squares fit: the conical pendulum given its angular velocity Omega e_z and the
/// matching centre-of-mass velocity instead of Cardan rates reproduces them to 1e-12.
#[test]
fn body_initial_velocity_gives_the_joint_rates() {
    let text = case_file("spherical-pendulum.toml");
    let case = Case::from_toml(&text).unwrap();
    let expected = case.system.as_ref().unwrap().joints[0].initial_rate.clone();
    let th0 = 30f64.to_radians();
    let omega = (9.81 / ((1.01 - 0.001) * th0.cos())).sqrt();
    // Centre of mass at (0, sin th0, -cos th0): v = Omega e_z x r.
    let v = [-omega * th0.sin(), 0.0, 0.0];
    let text = text
        .replace(
            "initial_rate = [0.0, 1.6753039368566784, 2.90171153675593]",
            "",
        )
        .replace(
            "points = { pivot",
            &format!(
                "velocity = [{}, 0.0, 0.0]\nangular_velocity = [0.0, 0.0, {omega}]\npoints = {{ pivot",
                v[0]
            ),
        );
    let case = Case::from_toml(&text).unwrap();
    let (model, _) = case.model().unwrap();
    let mut jc = JointCoordinates::new(model).unwrap();
    let sys = case.system.as_ref().unwrap();
    let (th, thd) = sys.initial_joint_state();
    let rates = sys.initial_rates(&mut jc, &th, &thd).unwrap();
    println!("rates from body velocity {rates:?} vs {expected:?}");
    for (a, b) in rates.iter().zip(&expected) {
        assert!((a - b).abs() < 1e-12, "{rates:?} vs {expected:?}");
    }
}

/// The general input reproduces the wing generator: a 3-body uniform cantilever
/// written by hand in `[system]` form (universal joints, bending axis the parent's
/// chord vector, torsion axis the child's span vector, clamp spring 2 EI / h,
/// interior EI / h) has the same frequencies as `[wing]` to 1e-10 relative.
#[test]
fn system_input_reproduces_the_wing_generator() {
    let (n, l, ei, gj, mpl, ip) = (3usize, 3.0f64, 1.0e5f64, 5.0e4f64, 10.0f64, 0.5f64);
    let h = l / n as f64;
    let wing = format!(
        r#"
name = "wing"
gravity = [0.0, 0.0, 0.0]
[wing]
bodies = {n}
semi_span = {l}
root = "ground"
[wing.stiffness]
kind = "uniform"
ei = {ei}
gj = {gj}
[wing.mass]
kind = "uniform"
per_length = {mpl}
polar_per_length = {ip}
{SOLVER}"#
    );
    let own = mpl * h.powi(3) / 12.0;
    let mut sys = String::from("name = \"system\"\ngravity = [0.0, 0.0, 0.0]\n");
    for i in 0..n {
        let (y0, y1) = (i as f64 * h, (i + 1) as f64 * h);
        sys += &format!(
            r#"
[[system.bodies]]
name = "b{i}"
mass = {m}
cg = [0.0, {yc}, 0.0]
principal_inertia = [{own}, {ipy}, {ipz}]
points = {{ inner = [0.0, {y0}, 0.0], outer = [0.0, {y1}, 0.0] }}
vectors = {{ chord = [1.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0], span = [0.0, 1.0, 0.0] }}
"#,
            m = mpl * h,
            yc = 0.5 * (y0 + y1),
            ipy = ip * h,
            ipz = own + ip * h
        );
        let (parent, pp, pa, kb, kt) = if i == 0 {
            (
                "ground".to_string(),
                "origin",
                "x",
                2.0 * ei / h,
                2.0 * gj / h,
            )
        } else {
            (format!("b{}", i - 1), "outer", "chord", ei / h, gj / h)
        };
        sys += &format!(
            r#"
[[system.joints]]
name = "J{i}"
kind = "universal"
parent = "{parent}"
child = "b{i}"
point = "inner"
parent_point = "{pp}"
parent_axis = "{pa}"
axis = "span"
stiffness = [{kb}, {kt}]
"#
        );
    }
    sys += SOLVER;
    let freqs = |text: &str| {
        let case = Case::from_toml(text).unwrap();
        let (model, _) = case.model().unwrap();
        let mut jc = JointCoordinates::new(model).unwrap();
        modes(&mut jc, 2 * n).unwrap().frequencies_hz
    };
    let a = freqs(&wing);
    let b = freqs(&sys);
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x / y - 1.0).abs())
        .fold(0.0, f64::max);
    println!("wing {a:?}\nsystem {b:?}\nworst relative difference {worst:.1e}");
    assert!(worst < 1e-10, "{worst:e}");
}

/// The bundled system cases run, check and give modes about their equilibria: the
/// double pendulum's small-oscillation frequencies against the closed form of two
/// equal uniform rods, omega^2 = (g / L) (a -+ sqrt(a^2 - b)) from
/// det(K - omega^2 M) = 0 with M = [[4/3, 1/2], [1/2, 1/3]] m L^2,
/// K = [[3/2, 0], [0, 1/2]] m g L (plus the rods' axial inertia 1e-3, which does not
/// enter for rotation about x), to 1e-6 relative (finite-difference stiffness).
#[test]
fn double_pendulum_modes_against_closed_form() {
    let case = Case::from_toml(&case_file("double-pendulum.toml")).unwrap();
    let (model, _) = case.model().unwrap();
    let mut jc = JointCoordinates::new(model).unwrap();
    let md = modes(&mut jc, 2).unwrap();
    // M = [[4/3, 1/2], [1/2, 1/3]] (m L^2 = 1), K = g [[3/2, 0], [0, 1/2]].
    let g: f64 = 9.81;
    let (m11, m12, m22, k1, k2) = (4.0 / 3.0, 0.5, 1.0 / 3.0, 1.5 * g, 0.5 * g);
    let a = m11 * m22 - m12 * m12;
    let b = -(k1 * m22 + k2 * m11);
    let c = k1 * k2;
    let disc = (b * b - 4.0 * a * c).sqrt();
    let w2 = [(-b - disc) / (2.0 * a), (-b + disc) / (2.0 * a)];
    for (f, w2) in md.frequencies_hz.iter().zip(w2) {
        let exact = w2.sqrt() / (2.0 * std::f64::consts::PI);
        println!("double pendulum mode: {f:.9} Hz vs {exact:.9} Hz");
        assert!((f / exact - 1.0).abs() < 1e-6, "{f} vs {exact}");
    }
}

/// A closed loop (a spatial R-S-S-R four-bar: crank and rocker on revolute joints
/// about y to the ground, the coupler on spherical joints to both) is refused by the
/// joint coordinates but runs in index-1 from rest in the reference configuration.
/// Gravity tilted 17 deg from -z swings it by 34 deg (well away from the folded,
/// singular configuration at 90 deg); 2 s at rtol 1e-10 with projection: energy
/// conserved to 1e-9 of m g L (one link: 1 kg, 1 m, |g| = 10.26 m/s^2) and |Phi| below
/// 1e-9 (measured 7e-12 and 1.4e-11).
#[test]
fn closed_loop_four_bar_runs_in_index1() {
    let link = |name: &str, a: [f64; 3], b: [f64; 3]| {
        let cg = [(a[0] + b[0]) / 2.0, 0.0, (a[2] + b[2]) / 2.0];
        format!(
            r#"
[[system.bodies]]
name = "{name}"
mass = 1.0
cg = {cg:?}
principal_inertia = [0.1, 0.1, 0.1]
points = {{ a = {a:?}, b = {b:?} }}
vectors = {{ hinge = [0.0, 1.0, 0.0] }}
"#
        )
    };
    let mut text = String::from("name = \"four-bar\"\ngravity = [3.0, 0.0, -9.81]\n");
    text += &link("crank", [0.0, 0.0, 0.0], [0.0, 0.0, -1.0]);
    text += &link("coupler", [0.0, 0.0, -1.0], [2.0, 0.0, -1.0]);
    text += &link("rocker", [2.0, 0.0, 0.0], [2.0, 0.0, -1.0]);
    text += r#"
[[system.joints]]
name = "O"
kind = "revolute"
parent = "ground"
child = "crank"
point = "a"
axis = "hinge"

[[system.joints]]
name = "A"
kind = "spherical"
parent = "crank"
child = "coupler"
point = "a"
parent_point = "b"

[[system.joints]]
name = "D"
kind = "revolute"
parent = "ground"
child = "rocker"
point = "a"
axis = "hinge"

[[system.joints]]
name = "B"
kind = "spherical"
parent = "coupler"
child = "rocker"
point = "b"
parent_point = "b"
"#;
    text += SOLVER;
    let mut case = Case::from_toml(&text).unwrap();
    let mut r = vec![];
    let e = run_case(&case, &mut r).expect_err("joint coordinates refuse a loop");
    assert!(e.to_string().contains("index-1"), "{e}");
    case.solver.formulation = FormulationKind::Index1 {
        alpha: 0.0,
        beta: 0.0,
        projection: true,
    };
    case.solver.backend = BackendConfig::Dopri5 {
        rtol: 1e-10,
        atol: 1e-12,
    };
    case.solver.t_end = 2.0;
    let recs = run(&case);
    let e0 = recs[0].energy.total();
    let drift = recs
        .iter()
        .map(|r| (r.energy.total() - e0).abs())
        .fold(0.0, f64::max)
        / 10.26;
    let phi = recs.iter().map(|r| r.phi_norm).fold(0.0, f64::max);
    let swing = recs.iter().map(|r| r.angles[0].abs()).fold(0.0, f64::max);
    println!("four-bar index-1: crank swing {swing:.3} rad, energy drift {drift:.2e} of m g L, max |Phi| {phi:.1e}");
    assert!(swing > 0.5, "the loop did not move: {swing}");
    assert!(drift < 1e-9, "energy drift {drift:e}");
    assert!(phi < 1e-9, "|Phi| {phi:e}");
}

/// The undamped spring-mass slider (its spring anchored at an extra point of the
/// ground) in the natural-coordinate formulations: index-1 with projection on
/// Dopri5, GGL and index-3 on IDA. The anchor is prescribed with the ground, so it must carry
/// no tie row of its own: before that fix the constraint rows were redundant (29 for
/// 27 coordinates and 1 degree of freedom) and every DAE form failed at t = 0.
/// Reference: x0 cos(omega t), omega = 10 rad/s; tolerance 1e-7 m at rtol 1e-9
/// (index-1) and 1e-5 m at rtol 1e-7 (GGL and index-3 with IDA, whose BDF error is
/// one order above rtol times the 0.1 m amplitude, accumulated over three periods;
/// measured 3.5e-10, 8.5e-7 and 3.2e-6 m). Index-3 stopped at t = 0 here until its
/// first step was chosen with the h-scaled error weights (backends/ida).
#[test]
fn spring_mass_slider_in_the_dae_forms() {
    let (k, m, x0) = (200.0f64, 2.0f64, -0.1f64);
    let wn = (k / m).sqrt();
    let base = Case::from_toml(&slider("").replace("DAMPING", "0.0")).unwrap();
    let (model, _) = base.model().unwrap();
    assert_eq!(model.nc() + model.ndof(), model.nq(), "no redundant rows");
    let mut pairs = vec![(
        FormulationKind::Index1 {
            alpha: 0.0,
            beta: 0.0,
            projection: true,
        },
        wingdyn::case::BackendConfig::Dopri5 {
            rtol: 1e-9,
            atol: 1e-11,
        },
        1e-7,
    )];
    if cfg!(feature = "ida") {
        pairs.push((
            FormulationKind::Ggl,
            wingdyn::case::BackendConfig::Ida {
                rtol: 1e-7,
                atol: 1e-9,
                max_order: 5,
            },
            1e-5,
        ));
        pairs.push((
            FormulationKind::Index3,
            wingdyn::case::BackendConfig::Ida {
                rtol: 1e-7,
                atol: 1e-9,
                max_order: 5,
            },
            1e-5,
        ));
    }
    for (f, b, tol) in pairs {
        let mut case = base.clone();
        case.solver.formulation = f;
        case.solver.backend = b;
        case.solver.t_end = 3.0 * 2.0 * std::f64::consts::PI / wn;
        case.solver.output_dt = case.solver.t_end / 150.0;
        let recs = run(&case);
        let err = recs
            .iter()
            .map(|r| (slide(r) - x0 * (wn * r.t).cos()).abs())
            .fold(0.0, f64::max);
        println!("slider, {} / {}: max error {err:.2e} m", f.name(), b.name());
        assert!(err < tol, "{} / {}: {err:e}", f.name(), b.name());
    }
}

/// A body on a spherical joint at its centre of mass with a spring on each Cardan
/// angle (no gravity). Small oscillations: the Cardan angles are the rotations about
/// the principal axes x, y, z to first order, so the modes are
/// omega_i = sqrt(k_i / I_i) (reference: closed form; tolerance 1e-9 relative, the
/// symmetric eigensolver's accuracy on a 3 x 3 problem). Large motion (0.5 rad,
/// coupled through the Cardan kinematics): joint coordinates at rtol 1e-12 against
/// index-1 (the springs through d theta / dq of the natural coordinates) and GGL, and
/// energy conservation (the spring forces derive from the spring energy only if the
/// gradient is exact). Bounds about 10 x the measured 1.1e-10 m / 2.1e-10 (index-1,
/// Dopri5 at rtol 1e-10) and 6.8e-9 m / 6.5e-9 (GGL, IDA at rtol 1e-9).
#[test]
fn spherical_joint_springs() {
    let (ki, ii): ([f64; 3], [f64; 3]) = ([50.0, 120.0, 300.0], [2.0, 3.0, 4.0]);
    let text = format!(
        r#"
name = "sprung-ball"
gravity = [0.0, 0.0, 0.0]

[[system.bodies]]
name = "block"
mass = 5.0
cg = [0.0, 0.0, 0.0]
principal_inertia = [{}, {}, {}]
points = {{ pivot = [0.0, 0.0, 0.0], corner = [0.3, 0.2, 0.1] }}

[[system.joints]]
name = "ball"
kind = "spherical"
parent = "ground"
child = "block"
point = "pivot"
stiffness = [{}, {}, {}]
rest = [0.0, 0.0, 0.0]
initial = [0.5, -0.4, 0.3]
initial_rate = [0.5, 1.0, -0.7]

[solver]
formulation = {{ kind = "joint-coordinates" }}
backend = {{ kind = "dopri5", rtol = 1e-12, atol = 1e-14 }}
t_end = 2.0
output_dt = 0.01
"#,
        ii[0], ii[1], ii[2], ki[0], ki[1], ki[2]
    );
    let case = Case::from_toml(&text).expect("sprung ball");
    let (model, _) = case.model().expect("model");
    let mut jc = JointCoordinates::new(model).expect("tree");
    let md = modes(&mut jc, 3).expect("modes");
    let mut expect: Vec<f64> = (0..3)
        .map(|i| (ki[i] / ii[i]).sqrt() / (2.0 * std::f64::consts::PI))
        .collect();
    expect.sort_by(f64::total_cmp);
    for (f, e) in md.frequencies_hz.iter().zip(&expect) {
        println!("sprung ball mode: {f:.9} Hz, closed form {e:.9} Hz");
        assert!((f - e).abs() < 1e-9 * e, "{f} vs {e}");
    }
    let reference = run(&case);
    let spread = reference
        .iter()
        .map(|r| r.angles.iter().map(|a| a.abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    assert!(spread > 0.4, "the ball hardly turns: {spread}");
    let mut pairs = vec![(
        FormulationKind::Index1 {
            alpha: 0.0,
            beta: 0.0,
            projection: true,
        },
        BackendConfig::Dopri5 {
            rtol: 1e-10,
            atol: 1e-12,
        },
        1e-9,
    )];
    if cfg!(feature = "ida") {
        pairs.push((
            FormulationKind::Ggl,
            BackendConfig::Ida {
                rtol: 1e-9,
                atol: 1e-11,
                max_order: 5,
            },
            1e-7,
        ));
    }
    for (f, b, bound) in pairs {
        let mut c = case.clone();
        c.solver.formulation = f;
        c.solver.backend = b;
        let rec = run(&c);
        let err = rec
            .iter()
            .zip(&reference)
            .flat_map(|(a, b)| a.q.iter().zip(&b.q).map(|(x, y)| (x - y).abs()))
            .fold(0.0, f64::max);
        let e0 = rec[0].energy.total();
        let drift = rec
            .iter()
            .map(|r| (r.energy.total() - e0).abs())
            .fold(0.0, f64::max)
            / e0;
        println!(
            "sprung ball, {} / {}: max |q - q_jc| = {err:.2e} m, energy drift {drift:.2e} of {e0:.3} J",
            f.name(),
            b.name()
        );
        assert!(err < bound, "{}: {err:e}", f.name());
        assert!(drift < bound, "{}: energy drift {drift:e}", f.name());
    }
}

/// Mode labels come from what each joint axis does, not from its place in the joint:
/// a 3-body chain hanging along z on universal joints about x and y (both axes across
/// the chain) has only bending modes, every one with all its strain energy in
/// bending springs; the same chain along y with the second axis along it (the wing's
/// layout) has bending and torsion modes.
#[test]
fn mode_labels_follow_the_joint_axes() {
    let chain = |span: [f64; 3], second_axis: &str| -> String {
        let mut s = String::from("name = \"chain\"\ngravity = [0.0, 0.0, 0.0]\n");
        for i in 0..3 {
            let at = |k: f64| [span[0] * k, span[1] * k, span[2] * k];
            let (p0, p1, pc) = (at(i as f64), at(i as f64 + 1.0), at(i as f64 + 0.5));
            s += &format!(
                r#"
[[system.bodies]]
name = "b{i}"
mass = 2.0
cg = {pc:?}
principal_inertia = [0.2, 0.3, 0.4]
points = {{ inner = {p0:?}, outer = {p1:?} }}
vectors = {{ ex = [1.0, 0.0, 0.0], ey = [0.0, 1.0, 0.0], ez = [0.0, 0.0, 1.0] }}
"#
            );
            let (parent, pp, pa) = if i == 0 {
                ("ground".to_string(), "origin", "x")
            } else {
                (format!("b{}", i - 1), "outer", "ex")
            };
            s += &format!(
                r#"
[[system.joints]]
name = "J{i}"
kind = "universal"
parent = "{parent}"
child = "b{i}"
point = "inner"
parent_point = "{pp}"
parent_axis = "{pa}"
axis = "{second_axis}"
stiffness = [100.0, 70.0]
"#
            );
        }
        s + SOLVER
    };
    let modes_of = |text: &str| {
        let case = Case::from_toml(text).unwrap();
        let (model, _) = case.model().unwrap();
        let mut jc = JointCoordinates::new(model).unwrap();
        modes(&mut jc, 6).unwrap()
    };
    let hanging = modes_of(&chain([0.0, 0.0, -1.0], "ey"));
    println!(
        "hanging: {:?} {:?}",
        hanging.labels, hanging.bending_fraction
    );
    assert!(
        hanging.labels.iter().all(|l| *l == "bending"),
        "{:?}",
        hanging.labels
    );
    assert!(hanging
        .bending_fraction
        .iter()
        .all(|f| (f - 1.0).abs() < 1e-12));
    let wing = modes_of(&chain([0.0, 1.0, 0.0], "ey"));
    println!("wing-like: {:?} {:?}", wing.labels, wing.bending_fraction);
    assert_eq!(
        wing.labels.iter().filter(|l| **l == "torsion").count(),
        3,
        "{:?}",
        wing.labels
    );
    assert_eq!(
        wing.labels.iter().filter(|l| **l == "bending").count(),
        3,
        "{:?}",
        wing.labels
    );
}
