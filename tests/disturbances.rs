//! The disturbances a run can start with or meet: point impulses and joint torque
//! pulses (`time = { kind = "impulse" | "pulse" }` of `[[system.loads]]`), and an
//! initial modal velocity (`[initial] kind = "modal-velocity"`).
use wingdyn::case::Case;
use wingdyn::formulation::modes::{modes, ModalProjection};
use wingdyn::formulation::JointCoordinates;
use wingdyn::run::{run_case, Record};

fn run(case: &Case) -> Vec<Record> {
    let mut records = Vec::new();
    run_case(case, &mut records).expect("run");
    records
}

/// A free 2 kg block on a rail hit by a 0.3 N s impulse at 0.1 s (half-sine, 10 ms),
/// and a free disc (0.5 kg m^2 about its hinge) given a torque pulse of peak 2 N m
/// at 0.2 s for 20 ms.
const STRUCK: &str = r#"
gravity = [0.0, 0.0, 0.0]

[[system.bodies]]
name = "block"
mass = 2.0
cg = [0.0, 0.0, 0.0]
principal_inertia = [0.01, 0.01, 0.01]
points = { centre = [0.0, 0.0, 0.0] }
vectors = { rail = [0.0, 0.0, 1.0] }

[[system.bodies]]
name = "disc"
mass = 1.0
cg = [5.0, 0.0, 0.0]
principal_inertia = [0.25, 0.25, 0.5]
points = { hub = [5.0, 0.0, 0.0] }
vectors = { axle = [0.0, 0.0, 1.0] }

[[system.joints]]
name = "rail"
kind = "prismatic"
parent = "ground"
child = "block"
point = "centre"
parent_point = "origin"
axis = "rail"

[[system.joints]]
name = "hinge"
kind = "revolute"
parent = "ground"
child = "disc"
point = "hub"
axis = "axle"

[[system.loads]]
kind = "force"
body = "block"
point = "centre"
force = [0.0, 0.0, 0.3]
time = { kind = "impulse", time = 0.1, duration = 0.01 }

[[system.loads]]
kind = "torque"
joint = "hinge"
torque = 2.0
time = { kind = "pulse", time = 0.2, duration = 0.02 }

[solver]
formulation = { kind = "joint-coordinates" }
backend = { kind = "dopri5", rtol = 1e-10, atol = 1e-12 }
t_end = 0.5
output_dt = 0.05
"#;

/// Reference: Newton's second law integrated twice in closed form. A half-sine
/// pulse is symmetric about its middle, so after it a body at rest moves with
/// v = H / m from x(T) = (H / m) (T - t0 - d / 2), H the impulse: 0.3 N s for the
/// block, 2 N m x 2 d / pi for the disc. Tolerance 1e-8 relative: Dopri5 at rtol
/// 1e-10 stopping on the pulses' start and end (the loads' breaks), polynomial in
/// between but for the sine.
#[test]
fn impulse_and_torque_pulse_give_the_momentum_they_carry() {
    let case = Case::from_toml(STRUCK).expect("valid case");
    let records = run(&case);
    let end = records.last().expect("records");
    assert!((end.t - 0.5).abs() < 1e-12);
    let (block, disc) = (0.3 / 2.0, 2.0 * 2.0 * 0.02 / std::f64::consts::PI / 0.5);
    let want = [
        (end.angles[0], block * (0.5 - 0.1 - 0.005)),
        (end.rates[0], block),
        (end.angles[1], disc * (0.5 - 0.2 - 0.01)),
        (end.rates[1], disc),
    ];
    for (got, w) in want {
        assert!((got / w - 1.0).abs() < 1e-8, "{got} vs {w}");
    }
    // Before the pulses nothing moves.
    let early = records
        .iter()
        .find(|r| (r.t - 0.1).abs() < 1e-12)
        .expect("t = 0.1");
    assert_eq!(early.rates[0], 0.0);
    assert_eq!(early.rates[1], 0.0);
}

/// A cantilever started in its second mode stays in it. Reference: the linear
/// modal response eta_2(t) = (v_2 / omega_2) sin(omega_2 t), the others zero, where
/// v_2 is the start's modal velocity; the start is small (1e-4 rad/s peak joint
/// rate), so the geometric nonlinearity enters at 1e-8 of the response, and the
/// tolerances (1e-5 of the mode's amplitude for the others, 1e-4 relative for its
/// own) bound Dopri5 at rtol 1e-10 over one second.
#[test]
fn modal_velocity_excites_one_mode() {
    let path = format!("{}/cases/cantilever.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path)
        .expect("bundled")
        .replace("bodies = 24", "bodies = 6")
        .replace(
            "kind = \"released-tip-load\"\nforce = [0.0, 0.0, 1000.0]",
            "kind = \"modal-velocity\"\nmode = 2\nrate = 1e-4",
        )
        .replace("rtol = 1e-8, atol = 1e-10", "rtol = 1e-10, atol = 1e-14")
        .replace("t_end = 2.0", "t_end = 1.0");
    let case = Case::from_toml(&text).expect("valid case");
    let records = run(&case);
    let (model, _) = case.model().expect("model");
    let mut jc = JointCoordinates::new(model).expect("open chain");
    let m = modes(&mut jc, 4).expect("modes");
    let proj = ModalProjection::new(&mut jc, &m);
    let omega = 2.0 * std::f64::consts::PI * m.frequencies_hz[1];
    let eq = &proj.equilibrium;
    let rate_of = |r: &Record| {
        let shifted: Vec<f64> = eq.iter().zip(&r.rates).map(|(e, v)| e + v).collect();
        proj.amplitudes(&shifted)
    };
    let v2 = rate_of(&records[0])[1];
    let amp = v2 / omega;
    assert!(amp.abs() > 0.0);
    for r in &records {
        let eta = proj.amplitudes(&r.angles);
        let want = amp * (omega * r.t).sin();
        assert!(
            (eta[1] - want).abs() < 1e-4 * amp.abs(),
            "t = {}: {} vs {want}",
            r.t,
            eta[1]
        );
        for (i, e) in eta.iter().enumerate().filter(|(i, _)| *i != 1) {
            assert!(
                e.abs() < 1e-5 * amp.abs(),
                "mode {}: {e} at t = {}",
                i + 1,
                r.t
            );
        }
    }
}

/// A pulse without a duration and a mode the structure does not have are refused
/// with the field, the value and what is allowed.
#[test]
fn bad_pulses_and_modes_are_named() {
    let plan_error = |text: &str| match Case::from_toml(text) {
        Err(e) => e.to_string(),
        Ok(c) => wingdyn::case::Plan::from_case(&c)
            .err()
            .map(|e| e.to_string())
            .expect("refused"),
    };
    let e = plan_error(&STRUCK.replace("duration = 0.02", "duration = 0.0"));
    assert!(e.contains("duration") && e.contains("> 0 s"), "{e}");
    let modal = |mode: &str| {
        format!("{STRUCK}\n[initial]\nkind = \"modal-velocity\"\nmode = {mode}\nrate = 1.0\n")
    };
    let e = plan_error(&modal("3"));
    assert!(e.contains("initial.mode") && e.contains("1 ..= 2"), "{e}");
    let e = plan_error(&modal("0"));
    assert!(e.contains("initial.mode") && e.contains("= 0"), "{e}");
}
