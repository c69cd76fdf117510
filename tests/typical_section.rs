//! The pitch-plunge typical section (cases/typical-section.toml): a rigid wing of
//! aspect ratio 32 on a pitch and a plunge spring, its lattice carried by one body of
//! a `[system]`, flutters by time marching where Theodorsen's 2-D theory says it
//! should.
use wingdyn::analysis::identify::{identify, IdentifiedMode, IdentifyOptions};
use wingdyn::analysis::stability::{sweep, AeroelasticModel, CrossingKind, Discrete, ModelBuilder};
use wingdyn::case::{Case, CaseFile, Overrides};
use wingdyn::run::{run_case, Record};
use wingdyn_aero::theory::{section_flutter, FlutterPoint, TypicalSection};
use wingdyn_aero::ChordConfig;

fn bundled() -> Case {
    let path = format!("{}/cases/typical-section.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path).expect("bundled case");
    Case::from_toml(&text).expect("valid bundled case")
}

/// The case flown at `speed` through `wingdyn run --speed` (aero step c / (nc U)).
fn at_speed(case: &Case, speed: f64) -> Case {
    let mut file = CaseFile::Structure(case.clone());
    Overrides {
        speed: Some(speed),
        ..Overrides::default()
    }
    .apply(&mut file)
    .expect("--speed applies");
    match file {
        CaseFile::Structure(c) => c,
        CaseFile::Aerodynamic(_) => unreachable!("a coupled case stays coupled"),
    }
}

/// The section's nondimensional parameters, computed from the case's own numbers
/// (Hodges & Pierce sec. 5.5 definitions, m the plunging mass: wing and carriage),
/// with omega_theta (rad/s) and the semichord b (m).
fn section_of(case: &Case) -> (TypicalSection, f64, f64) {
    let sys = case.system.as_ref().expect("[system]");
    let aero = case.aero.as_ref().expect("[aero]");
    let body = |n: &str| sys.bodies.iter().find(|b| b.name == n).expect("body");
    let joint = |n: &str| sys.joints.iter().find(|j| j.name == n).expect("joint");
    let (wing, carriage) = (body("wing"), body("carriage"));
    let ChordConfig::Linear { root, .. } = aero.surface.chord else {
        panic!("a constant chord");
    };
    let b = 0.5 * root;
    let x_ea = wing.points["axis_root"][0];
    let a = (x_ea - (aero.surface.origin[0] + b)) / b;
    let m = wing.mass + carriage.mass;
    let arm = wing.cg[0] - x_ea;
    let inertia = wing.principal_inertia.expect("principal inertia")[1] + wing.mass * arm * arm;
    let omega_theta = (joint("pitch").stiffness[0] / inertia).sqrt();
    let omega_h = (joint("plunge").stiffness[0] / m).sqrt();
    // The modelled half-span carries the half-wing's mass (symmetry across y = 0).
    let span = 0.5 * aero.surface.span;
    let rho = aero.flow.density;
    let s = TypicalSection {
        a,
        x_theta: wing.mass * arm / (m * b),
        r2: inertia / (m * b * b),
        sigma: omega_h / omega_theta,
        mu: m / (std::f64::consts::PI * rho * b * b * span),
    };
    (s, omega_theta, b)
}

/// Growth rate (1/s) and frequency (rad/s) of the least-damped mode in the plunge and
/// pitch histories after the first third of the run (every third sample), by the
/// matrix pencil of `wingdyn identify`, among the modes of at least 1 % of the
/// largest amplitude.
fn least_damped(records: &[Record]) -> (f64, f64) {
    let keep: Vec<&Record> = records[records.len() / 3..].iter().step_by(3).collect();
    let channels: Vec<Vec<f64>> = (0..2)
        .map(|j| keep.iter().map(|r| r.angles[j]).collect())
        .collect();
    let id = identify(
        &channels,
        keep[1].t - keep[0].t,
        // Singular values down to 1e-5 of the largest: the default 1e-6 reaches the
        // run's integration noise (about 1e-6 of the swing), where a change of the
        // last bits of the lattice's kernel flipped the pencil's order and split the
        // flutter mode into a beating pair (0.35 1/s at 5.32 Hz and 2.62 1/s at
        // 4.30 Hz) on histories equal to 2e-8 rad.
        &IdentifyOptions {
            rel_threshold: 1e-5,
            ..IdentifyOptions::default()
        },
    )
    .expect("identified");
    let size = |m: &IdentifiedMode| m.amplitudes.iter().fold(0.0_f64, |a, b| a.max(*b));
    let largest = id.modes.iter().map(size).fold(0.0, f64::max);
    let m = id
        .modes
        .iter()
        .filter(|m| size(m) >= 1e-2 * largest)
        .max_by(|a, b| a.growth_rate.total_cmp(&b.growth_rate))
        .expect("a mode");
    (m.growth_rate, 2.0 * std::f64::consts::PI * m.frequency_hz)
}

fn march(case: &Case, speed: f64) -> (f64, f64) {
    let mut records = Vec::new();
    run_case(&at_speed(case, speed), &mut records).expect("coupled run");
    least_damped(&records)
}

/// Reference: Theodorsen's 2-D flutter solution of the section the case describes,
/// by the k-method in `wingdyn_aero::theory` (Hodges & Pierce 2002, sec. 5.5; their
/// parameter set). The time-marching UVLM at aspect ratio 32 brackets it: the
/// least-damped mode decays at 0.95 U_F and grows at 1.05 U_F, and the flutter speed
/// and frequency interpolated between the two runs lie within 5 % of the 2-D values
/// (the finite aspect ratio and the 8 chordwise panels account for about 1 % in
/// speed and 4 % in frequency: the frequency falls towards Theodorsen's as the
/// chordwise panels are refined, and does not move with a halved aero step or a
/// wake twice as long). The frequency is that of a third run at the interpolated
/// flutter speed.
#[test]
fn typical_section_flutters_at_theodorsens_speed() {
    let case = bundled();
    let (section, omega_theta, b) = section_of(&case);
    let FlutterPoint {
        speed, frequency, ..
    } = section_flutter(&section).expect("the section flutters");
    let (u_ref, w_ref) = (speed * b * omega_theta, frequency * omega_theta);
    let (u_lo, u_hi) = (0.95 * u_ref, 1.05 * u_ref);
    let (g_lo, w_lo) = march(&case, u_lo);
    let (g_hi, w_hi) = march(&case, u_hi);
    eprintln!(
        "Theodorsen U_F = {u_ref:.3} m/s, w_F = {w_ref:.3} rad/s; UVLM: \
         {u_lo:.3} m/s: {g_lo:.4} 1/s, {w_lo:.3} rad/s; {u_hi:.3} m/s: {g_hi:.4} 1/s, {w_hi:.3} rad/s"
    );
    assert!(
        g_lo < 0.0,
        "decays below flutter: growth {g_lo} 1/s at {u_lo} m/s"
    );
    assert!(
        g_hi > 0.0,
        "grows above flutter: growth {g_hi} 1/s at {u_hi} m/s"
    );
    // The linear analysis at the same speeds finds the same roots: the issue asks
    // zeta = -g / |lambda| within 0.003 and the frequency within 0.5 %; measured
    // 3.6e-7 and 1.0e-5 in zeta, 3e-5 in frequency (the linear model is the time
    // marching's own linearization, with its trapezoidal load hold), so the bounds
    // are 1e-4 for both.
    let model = linear_model(&case, 2);
    let rho = case.aero.as_ref().expect("[aero]").flow.density;
    for (u, g, w) in [(u_lo, g_lo, w_lo), (u_hi, g_hi, w_hi)] {
        let (gl, wl) = linear_least_damped(&model, u, rho);
        let dz = (gl - g).abs() / w.hypot(g);
        eprintln!("{u:.3} m/s: linear {gl:.4} 1/s, {wl:.3} rad/s; zeta differs by {dz:.2e}");
        assert!(dz < 1e-4, "zeta differs by {dz} at {u} m/s");
        assert!(
            (wl / w - 1.0).abs() < 1e-4,
            "frequency {wl} vs {w} rad/s at {u} m/s"
        );
    }
    let u_f = u_lo + g_lo / (g_lo - g_hi) * (u_hi - u_lo);
    let (g_f, w_f) = march(&case, u_f);
    eprintln!("UVLM flutter: {u_f:.3} m/s, {w_f:.3} rad/s (growth there {g_f:.4} 1/s)");
    assert!((u_f / u_ref - 1.0).abs() < 0.05, "U_F {u_f} vs {u_ref} m/s");
    assert!(
        (w_f / w_ref - 1.0).abs() < 0.05,
        "w_F {w_f} vs {w_ref} rad/s"
    );
}

/// The linear aeroelastic model of a case (its plan's structure and lattice) with
/// `modes` modes and the case's own wake.
fn linear_model(case: &Case, modes: usize) -> AeroelasticModel {
    with_builder(case, modes, |b| {
        let (u, rho) = b.case_flow();
        b.at(u, rho).expect("linear model")
    })
}

/// `f` of the model builder of a coupled case.
fn with_builder<T>(case: &Case, modes: usize, f: impl FnOnce(&ModelBuilder) -> T) -> T {
    let plan = wingdyn::case::Plan::from_case(case).expect("plan");
    let (Some(s), Some(a)) = (plan.structure(), plan.coupled_aero()) else {
        panic!("a coupled case");
    };
    f(&ModelBuilder::new(s, a, modes, None).expect("builder"))
}

/// Growth rate (1/s) and frequency (rad/s) of the linear model's least-damped root
/// at `speed`.
fn linear_least_damped(model: &AeroelasticModel, speed: f64, density: f64) -> (f64, f64) {
    let disc = Discrete::new(model, speed, density).expect("structure");
    let root = disc
        .in_vacuo
        .iter()
        .map(|s| disc.root(model, *s))
        .max_by(|a, b| a.lambda.re.total_cmp(&b.lambda.re))
        .expect("a root");
    assert!(root.converged);
    (root.lambda.re, root.lambda.im)
}

/// Reference: Theodorsen's flutter solution of the section (as above). The linear
/// analysis (`wingdyn stability`: the section's two modes on the linearized UVLM with
/// the case's 240-row wake) sweeps 0.8 to 1.2 U_F and finds one flutter crossing
/// within 3 % of U_F (the bound at aspect ratio >= 20) and 5 % of omega_F.
#[test]
fn linear_analysis_finds_theodorsens_flutter_speed() {
    let case = bundled();
    let (section, omega_theta, b) = section_of(&case);
    let fp = section_flutter(&section).expect("the section flutters");
    let (u_ref, w_ref) = (fp.speed * b * omega_theta, fp.frequency * omega_theta);
    let speeds: Vec<f64> = (0..=20).map(|k| u_ref * (0.8 + 0.02 * k as f64)).collect();
    let rho = case.aero.as_ref().expect("[aero]").flow.density;
    let (result, _) = with_builder(&case, 2, |b| sweep(b, &speeds, rho, &|| ()).expect("sweep"));
    assert!(
        !result.per_speed_reference,
        "the section at zero incidence carries no steady load"
    );
    let flutter: Vec<_> = result
        .crossings
        .iter()
        .filter(|c| c.kind == CrossingKind::Flutter && c.onset)
        .collect();
    assert_eq!(flutter.len(), 1, "{:?}", result.crossings);
    let (u_f, w_f) = (
        flutter[0].speed,
        2.0 * std::f64::consts::PI * flutter[0].frequency_hz,
    );
    eprintln!(
        "linear: U_F {u_f:.3} m/s ({:+.2} %), w_F {w_f:.3} rad/s ({:+.2} %)",
        100.0 * (u_f / u_ref - 1.0),
        100.0 * (w_f / w_ref - 1.0)
    );
    assert!((u_f / u_ref - 1.0).abs() < 0.03, "U_F {u_f} vs {u_ref}");
    assert!((w_f / w_ref - 1.0).abs() < 0.05, "w_F {w_f} vs {w_ref}");
}

/// The bundled section strongly coupled, and with `scheme`, over `t_end` with the
/// aero step divided by `refine`: the largest difference of the plunge and pitch
/// histories relative to their largest value, and the warnings of the second run.
fn against_strong(text: &str, scheme: &str, refine: usize, t_end: f64) -> (f64, Vec<String>) {
    let dt = 0.0025 / refine as f64;
    let text = text
        .replace("\ndt = 0.0025", &format!("\ndt = {dt}"))
        .replace("output_dt = 0.0025", &format!("output_dt = {dt}"))
        .replace("max_rows = 240", &format!("max_rows = {}", 240 * refine))
        .replace("t_end = 2.0", &format!("t_end = {t_end}"));
    let (strong, _) = run_scheme(&text, "strong");
    let (other, ended) = run_scheme(&text, scheme);
    assert!(ended.stop.completed(), "{scheme}: {}", ended.stop);
    let scale = strong
        .iter()
        .flat_map(|r| r.angles.iter())
        .fold(0.0_f64, |a, v| a.max(v.abs()));
    let diff = strong
        .iter()
        .zip(&other)
        .flat_map(|(a, b)| a.angles.iter().zip(&b.angles).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max);
    (diff / scale, ended.summary.warnings)
}

/// The case `text` (strongly coupled as written) run with coupling `scheme`: its
/// records and how it ended.
fn run_scheme(text: &str, scheme: &str) -> (Vec<Record>, wingdyn::run::Ended) {
    let text = text.replace("scheme = \"strong\"", &format!("scheme = \"{scheme}\""));
    let c = Case::from_toml(&text).expect("valid case");
    let plan = wingdyn::case::Plan::from_case(&c).expect("plan");
    let mut records: Vec<Record> = Vec::new();
    let ended = wingdyn::run::run(&plan, &mut records);
    (records, ended)
}

fn bundled_text() -> String {
    std::fs::read_to_string(format!(
        "{}/cases/typical-section.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("bundled case")
}

/// Linearized coupling (strong coupling's fixed point in one Newton step, one load
/// solve per step) against strong coupling on the section at 50 m/s, 0.5 s, at the
/// bundled aero step. Reference: strong coupling, converged to 1e-6 in the loads.
/// The schemes solve the same discrete equations, so they differ by the Newton step's
/// error, not by a time discretization error. Measured: 1.8e-8 of the amplitude.
/// Bound: 1e-6.
#[test]
fn linearized_coupling_equals_strong_coupling() {
    let (d, w) = against_strong(&bundled_text(), "linearized", 1, 0.5);
    eprintln!("linearized vs strong: {d:.2e}");
    assert!(d < 1e-6, "{d:e}");
    assert!(w.is_empty(), "{w:?}");
}

/// The bundled section made 100 times lighter (mass ratio 0.2: the air's added mass
/// about five times the wing's) at 5 m/s, aero step c / (8 U).
fn light_text() -> String {
    bundled_text()
        .replace("mass = 0.30787608", "mass = 0.0030787608")
        .replace("mass = 307.87608", "mass = 3.0787608")
        .replace(
            "[6568.02, 17.702875, 6585.72]",
            "[65.6802, 0.17702875, 65.8572]",
        )
        .replace("[1e-3, 1e-3, 1e-3]", "[1e-5, 1e-5, 1e-5]")
        .replace("stiffness = [123273.58]", "stiffness = [1232.7358]")
        .replace("stiffness = [46181.412]", "stiffness = [461.81412]")
        .replace("speed = 50.0", "speed = 5.0")
        .replace("\ndt = 0.0025", "\ndt = 0.025")
        .replace("output_dt = 0.0025", "output_dt = 0.025")
}

/// On the light section loose coupling diverges (the held load's added-mass
/// reaction overshoots each step) and ends in a typed error; strong coupling runs,
/// and linearized coupling follows it. Reference: strong coupling at the same step.
/// Linearized coupling takes a second Newton step where the Jacobian of the loads
/// was just computed and after a step whose first Newton step left an interface
/// residual above `coupling.newton_residual` (3e-4): what one step leaves is its
/// linearization error, the loads being quadratic in the plunge rate (2 % of the
/// flow speed here) through the lattice's own velocity. Measured over 1 s (impulsive
/// start / steady flight after 40 spin-up steps):
/// - the defaults: 8.9e-6 / 2.0e-6 of the amplitude, at 1.3 / 1.5 load solves per
///   step; bound 2e-5 (the coupling issue asks for 1e-4);
/// - one Newton step per aero step (`newton_steps = 1`): 3.1e-4 / 5.6e-4; bounds
///   6e-4 / 1e-3;
/// - two at every step (`newton_residual = 0`): 3.0e-7 / 2.1e-7; bound 1e-6.
#[test]
fn a_light_section_defeats_loose_coupling_not_linearized() {
    let text = light_text().replace("t_end = 2.0", "t_end = 1.0");
    let (_, loose) = run_scheme(&text, "loose");
    assert!(
        !loose.stop.completed(),
        "loose coupling ran through: {}",
        loose.stop
    );
    let steady = text.replace("scheme = \"strong\"", "scheme = \"strong\"\nspin_up = 40");
    let with = |t: &str, option: &str| {
        t.replace(
            "scheme = \"strong\"",
            &format!("scheme = \"strong\"\n{option}"),
        )
    };
    let runs = [
        (text.clone(), 2e-5),
        (steady.clone(), 2e-5),
        (with(&text, "newton_steps = 1"), 6e-4),
        (with(&steady, "newton_steps = 1"), 1e-3),
        (with(&text, "newton_residual = 0.0"), 1e-6),
        (with(&steady, "newton_residual = 0.0"), 1e-6),
    ];
    for (text, bound) in runs {
        let (d, w) = against_strong(&text, "linearized", 1, 1.0);
        eprintln!("light section: linearized vs strong {d:.2e} (bound {bound:e})");
        assert!(d < bound, "{d:e}");
        assert!(w.is_empty(), "{w:?}");
    }
}
