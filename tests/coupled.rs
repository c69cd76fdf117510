//! The seed's wing with the UVLM riding on its bodies: the bundled coupled cases
//! (cases/paper-wing-heave-ground.toml, -heave-free-air.toml, -gust.toml), shortened.
use wingdyn::case::{BackendConfig, Case};
use wingdyn::coupling::Scheme;
use wingdyn::formulation::modes::{modes, ModalProjection};
use wingdyn::formulation::{FormulationKind, JointCoordinates};
use wingdyn::model::Motion;
use wingdyn::run::run_case;
use wingdyn::run::{Record, RunCaseError, RunError, StopReason};
use wingdyn_aero::{MotionConfig, WakeConfig};

fn case(name: &str) -> Case {
    let path = format!("{}/cases/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("bundled case");
    Case::from_toml(&text).expect("valid bundled case")
}

fn prescribed_wake() -> WakeConfig {
    toml::from_str("kind = \"prescribed\"").expect("prescribed wake")
}

fn run(c: &Case) -> Vec<Record> {
    let mut recs = Vec::new();
    run_case(c, &mut recs).expect("coupled run");
    recs
}

fn lift(r: &Record) -> f64 {
    r.aero.as_ref().map_or(f64::NAN, |a| a.sample.lift)
}

fn tip_z(r: &Record, c: &Case) -> f64 {
    let (model, _) = c.model().expect("model");
    let slot = model.bodies.last().expect("bodies").generators[0];
    r.q[3 * slot + 2]
}

/// Tip deflection relative to the fuselage (the root body's origin).
fn tip_deflection(r: &Record, c: &Case) -> f64 {
    let (model, _) = c.model().expect("model");
    let root = model.bodies[0].origin;
    tip_z(r, c) - r.q[3 * root + 2]
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Half the peak-to-peak range over the second half of a series.
fn amplitude(v: &[f64]) -> f64 {
    let tail = &v[v.len() / 2..];
    let (lo, hi) = tail
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    0.5 * (hi - lo)
}

/// With the air loads not applied, the coupled loop of every scheme (lattice riding
/// along, loads computed and recorded) integrates exactly what the structure-only
/// run does (linearized and strong coupling take no further Newton steps or
/// iterations then): the
/// same stops, no restarts, so the same floating-point operations. Reference: the
/// structure-only run of the same case; tolerance: bitwise (0), because any
/// difference would mean the coupling changed the structural integration.
#[test]
fn aero_off_reproduces_structure_only() {
    let mut c = case("paper-wing-heave-ground");
    c.solver.t_end = 0.5;
    c.coupling.apply_loads = false;
    let mut s = c.clone();
    s.aero = None;
    let alone = run(&s);
    for scheme in [Scheme::Loose, Scheme::Linearized, Scheme::Strong] {
        c.coupling.scheme = scheme;
        let coupled = run(&c);
        assert_eq!(coupled.len(), alone.len());
        for (a, b) in coupled.iter().zip(&alone) {
            assert_eq!(a.t, b.t);
            assert_eq!(max_abs_diff(&a.q, &b.q), 0.0, "{scheme:?}: t = {}", a.t);
            assert_eq!(a.aero.as_ref().map(|x| x.sample.work), Some(0.0));
        }
        // The loads were computed all the same.
        assert!(coupled.iter().all(|r| lift(r) > 1e5));
    }
}

/// A rigid wing (E and G x 1e4: first bending 430 Hz) on a prescribed fuselage motion
/// meets the same air as the aero-only UVLM with the same motion: the lift histories
/// agree. Returns the largest lift difference over the mean lift.
fn rigid_wing_against_aero_only(motion: Motion, aero_motion: MotionConfig) -> f64 {
    let mut c = case("paper-wing-heave-ground");
    c.solver.t_end = 0.5;
    c.gravity = [0.0; 3];
    c.initial = wingdyn::case::Initial::Rest;
    // Stiffness-proportional damping 1e-4 s (zeta = 14 % at the first mode, 430 Hz)
    // removes the rigid wing's own vibration under the impulsive start, which
    // otherwise shows as lift differences of up to 9e-4 of the mean.
    c.wing.as_mut().expect("wing").stiffness_damping = 1e-4;
    c.coupling.spin_up = 0;
    if let wingdyn::case::StiffnessConfig::Box { young, shear, .. } =
        &mut c.wing.as_mut().expect("wing").stiffness
    {
        *young *= 1e4;
        *shear *= 1e4;
    }
    let aero = c.aero.as_mut().expect("aero");
    aero.wake = prescribed_wake();
    c.motion = motion;
    let recs = run(&c);
    let mut cfg = c.placed_aero().expect("valid").expect("coupled");
    cfg.motion = aero_motion;
    cfg.time.t_end = Some(c.solver.t_end);
    let h = wingdyn_aero::run_prescribed(&cfg).expect("aero-only run");
    let mean = h.lift.iter().sum::<f64>() / h.lift.len() as f64;
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for r in &recs {
        if let Some(i) = h.time.iter().position(|&t| (t - r.t).abs() < 1e-9) {
            worst = worst.max((lift(r) - h.lift[i]).abs() / mean);
            compared += 1;
        }
    }
    assert!(
        compared + 1 >= recs.len(),
        "{compared} of {} times matched",
        recs.len()
    );
    // After the impulsive start (t = 0), which is there whatever the motion.
    let swing = h.lift[1..]
        .iter()
        .fold(0.0f64, |m, l| m.max((l - mean).abs()))
        / mean;
    println!(
        "rigid wing vs aero-only UVLM: max lift difference {worst:.3e} of the mean lift \
         {mean:.1} N (lift swings {swing:.3} of the mean)"
    );
    assert!(swing > 0.05, "the motion hardly changes the lift: {swing}");
    worst
}

/// The heave of the bundled case. Reference: `wingdyn_aero::run_prescribed` with a
/// harmonic heave of the same amplitude and frequency; tolerance 2e-6 of the mean
/// lift: measured 3.3e-7, the residual quasi-static elastic deflection of the rigid
/// wing (about 1e-5 m of tip deflection under 200 kN) and the integration error of
/// the node velocities (rtol 1e-8).
#[test]
fn rigid_wing_reproduces_aero_only_uvlm() {
    let (a0, w0) = match case("paper-wing-heave-ground").motion {
        Motion::Heave {
            amplitude, omega, ..
        } => (amplitude, omega),
        _ => panic!("the heave case heaves"),
    };
    // The aero-only heave is a sine: start the fuselage the same way.
    let worst = rigid_wing_against_aero_only(
        Motion::Heave {
            amplitude: a0,
            omega: w0,
            phase: 0.0,
        },
        MotionConfig::Harmonic {
            heave_amplitude: a0,
            pitch_amplitude_deg: 0.0,
            pitch_phase_deg: 0.0,
            omega: Some(w0),
            reduced_frequency: None,
            pivot: None,
        },
    );
    assert!(worst < 2e-6, "{worst}");
}

/// Pitch and heave of the fuselage as a general rigid motion (`[motion] kind =
/// "rigid"`: pitch 1 deg about a pivot 2 m ahead of the root leading edge, 90 deg
/// ahead of a 5 cm heave, at the case's 1 Hz) against the aero-only UVLM's harmonic
/// pitch-heave about the same pivot: the rotation channel of the prescribed motion
/// moves the lattice exactly as the UVLM's own kinematics. Tolerance as for the heave
/// (measured 1.9e-7).
#[test]
fn rigid_wing_pitching_reproduces_aero_only_uvlm() {
    use wingdyn::model::Signal;
    let w0 = 2.0 * std::f64::consts::PI;
    let pivot = [-2.0, 0.0, 2.7];
    let th0 = 1.0f64;
    let worst = rigid_wing_against_aero_only(
        Motion::Rigid {
            center: pivot,
            x: Signal::Zero,
            y: Signal::Zero,
            z: Signal::Sine {
                amplitude: 0.05,
                omega: w0,
                phase: 0.0,
                offset: 0.0,
            },
            roll: Signal::Zero,
            pitch: Signal::Sine {
                amplitude: th0.to_radians(),
                omega: w0,
                phase: std::f64::consts::FRAC_PI_2,
                offset: 0.0,
            },
            yaw: Signal::Zero,
        },
        MotionConfig::Harmonic {
            heave_amplitude: 0.05,
            pitch_amplitude_deg: th0,
            pitch_phase_deg: 90.0,
            omega: Some(w0),
            reduced_frequency: None,
            pivot: Some(pivot),
        },
    );
    assert!(worst < 2e-6, "{worst}");
}

struct Response {
    mean_lift: f64,
    lift_amplitude: f64,
    tip_amplitude: f64,
    peak_deflection: f64,
    peak_modal: Vec<f64>,
    modal_amplitude: Vec<f64>,
}

fn response(c: &Case) -> Response {
    let recs = run(c);
    let (model, _) = c.model().expect("model");
    let mut jc = JointCoordinates::new(model).expect("tree");
    let md = modes(&mut jc, 6).expect("modes");
    let proj = ModalProjection::new(&mut jc, &md);
    let tail = &recs[recs.len() / 2..];
    let lifts: Vec<f64> = recs.iter().map(lift).collect();
    let tips: Vec<f64> = recs.iter().map(|r| tip_z(r, c)).collect();
    let eta: Vec<Vec<f64>> = recs.iter().map(|r| proj.amplitudes(&r.angles)).collect();
    let per_mode = |m: usize| -> Vec<f64> { eta.iter().map(|e| e[m]).collect() };
    Response {
        mean_lift: tail.iter().map(lift).sum::<f64>() / tail.len() as f64,
        lift_amplitude: amplitude(&lifts),
        tip_amplitude: amplitude(&tips),
        peak_deflection: recs[recs.len() / 2..]
            .iter()
            .map(|r| tip_deflection(r, c))
            .fold(f64::NEG_INFINITY, f64::max),
        peak_modal: (0..6)
            .map(|m| {
                per_mode(m)[recs.len() / 2..]
                    .iter()
                    .fold(0.0f64, |a, b| a.max(b.abs()))
            })
            .collect(),
        modal_amplitude: (0..6).map(|m| amplitude(&per_mode(m))).collect(),
    }
}

/// Near the ground the heave response is larger than in free air, as the seed
/// reports ("near ground the vertical displacements of the wing are higher ... due
/// to increasing of aerodynamic loads"): mean lift, lift amplitude, peak tip
/// deflection relative to the fuselage and the peak amplitude of the first (bending)
/// mode, over the second half of a 2 s run of the two bundled heave cases (free
/// wake). (The oscillating part of the tip motion is dominated by the wing's inertia
/// under the fuselage's acceleration, nearly the same near and far: printed, not
/// asserted.)
/// Reference: the seed's qualitative result and the ground-effect factors of the
/// UVLM validation (aero/tests); the comparison is strict (near > far) because the
/// effect is 20-30 %, far above the integration and coupling errors.
#[test]
fn heave_response_is_larger_near_ground() {
    let mut near = case("paper-wing-heave-ground");
    let mut far = case("paper-wing-heave-free-air");
    near.solver.t_end = 2.0;
    far.solver.t_end = 2.0;
    let (n, f) = (response(&near), response(&far));
    println!(
        "mean lift near {:.1} N far {:.1} N; lift amplitude near {:.1} N far {:.1} N; tip amplitude near {:.4e} m far {:.4e} m",
        n.mean_lift, f.mean_lift, n.lift_amplitude, f.lift_amplitude, n.tip_amplitude, f.tip_amplitude
    );
    println!(
        "peak tip deflection relative to the fuselage near {:.4} m far {:.4} m",
        n.peak_deflection, f.peak_deflection
    );
    println!("peak modal amplitudes near {:?}", n.peak_modal);
    println!("peak modal amplitudes far  {:?}", f.peak_modal);
    println!("modal amplitudes (half range) near {:?}", n.modal_amplitude);
    println!("modal amplitudes (half range) far  {:?}", f.modal_amplitude);
    assert!(n.mean_lift > f.mean_lift);
    assert!(n.lift_amplitude > f.lift_amplitude);
    assert!(n.peak_deflection > f.peak_deflection);
    assert!(n.peak_modal[0] > f.peak_modal[0]);
}

fn tip_history(c: &Case) -> Vec<f64> {
    run(c).iter().map(|r| tip_z(r, c)).collect()
}

/// Loose coupling holds the loads of the step's start (first order in the aero
/// step), strong coupling the converged trapezoidal mean (second order): their
/// difference must shrink at least linearly as the aero step halves (the UVLM's own
/// discretization changes with the step too, identically in both). This needs inputs
/// without impulses: the fuselage starts at rest (the case's cosine heave) and the
/// wing in steady flight (1 s of spin-up at every step), since an impulse (a velocity
/// jump of the lattice, or the impulsive start's rho Gamma / dt) is held for one step
/// by either scheme in a different share that does not vanish with the step.
/// Measured ratios 2.06, 2.05, 1.98. Reference: the two schemes themselves; the bound
/// 1.6 on each ratio leaves room below the exact first-order 2.
#[test]
fn loose_and_strong_coupling_agree_as_the_step_shrinks() {
    let mut diffs = Vec::new();
    for dt in [0.05, 0.025, 0.0125, 0.00625] {
        let mut c = case("paper-wing-heave-ground");
        c.solver.t_end = 0.5;
        c.solver.output_dt = 0.05;
        c.coupling.extrapolate = false;
        let a = c.aero.as_mut().expect("aero");
        a.wake = prescribed_wake();
        a.time.dt = Some(dt);
        // The same 1 s of steady flight before t = 0 at every step.
        c.coupling.spin_up = (1.0 / dt).round() as usize;
        let loose = tip_history(&c);
        c.coupling.scheme = Scheme::Strong;
        c.coupling.tolerance = 1e-9;
        let strong = tip_history(&c);
        diffs.push(max_abs_diff(&loose, &strong));
    }
    println!(
        "loose vs strong, max tip difference at dt = 0.05, 0.025, 0.0125, 0.00625 s: {diffs:?}"
    );
    assert!(diffs[0] / diffs[1] > 1.6, "{diffs:?}");
    assert!(diffs[1] / diffs[2] > 1.6, "{diffs:?}");
    assert!(diffs[2] / diffs[3] > 1.6, "{diffs:?}");
}

/// The gust case with its root at rest and no structural damping: the work of the
/// air loads equals the change of mechanical energy. The loads are held constant over
/// each aero step, so their work Q . dq is exact and the balance is limited by the
/// integration only. Reference: energy conservation; tolerance 1e-6 of the largest
/// work, about 100 x the rtol 1e-8 of the integration (errors accumulate over 60
/// restarts). With damping, the dissipation is integrated by the trapezoidal rule over
/// the aero steps (second order in the step): the balance holds to 3 % of the
/// dissipated energy.
#[test]
fn energy_balance_of_the_air_loads() {
    let mut c = case("paper-wing-gust");
    c.solver.t_end = 1.5;
    c.wing.as_mut().expect("wing").stiffness_damping = 0.0;
    let recs = run(&c);
    let e0 = recs[0].energy.total();
    let w_max = recs
        .iter()
        .map(|r| r.aero.as_ref().map_or(0.0, |a| a.sample.work.abs()))
        .fold(0.0, f64::max);
    let worst = recs
        .iter()
        .map(|r| {
            let w = r.aero.as_ref().map_or(f64::NAN, |a| a.sample.work);
            (r.energy.total() + r.dissipated - e0 - w).abs()
        })
        .fold(0.0, f64::max);
    println!(
        "energy balance, undamped: max |E - E0 - W| = {worst:.3e} J of max |W| = {w_max:.3e} J"
    );
    assert!(w_max > 1e3, "the gust does work");
    assert!(worst < 1e-6 * w_max, "{worst} vs {w_max}");
    c.wing.as_mut().expect("wing").stiffness_damping = 1e-3;
    let recs = run(&c);
    let e0 = recs[0].energy.total();
    let last = recs.last().expect("records");
    let w = last.aero.as_ref().map_or(f64::NAN, |a| a.sample.work);
    let gap = last.energy.total() + last.dissipated - e0 - w;
    println!(
        "energy balance, damped: E - E0 + D - W = {gap:.3e} J with D = {:.3e} J",
        last.dissipated
    );
    assert!(last.dissipated > 0.0);
    assert!(gap.abs() < 0.03 * last.dissipated, "{gap}");
}

/// Every backend on the coupled gust case (loose coupling: the same discrete coupled
/// system for all) against Dopri5 at rtol 1e-10: the tip histories agree within
/// 10 x the backend's tolerance of the tip deflection scale (0.1 m), 1e-7 m. Measured
/// 2e-10 to 5.6e-9 m; the factor 10 covers the error growth over 40 restarts and the
/// BDF's error control, about one order looser than rtol.
#[test]
fn backends_agree_on_the_coupled_case() {
    let mut c = case("paper-wing-gust");
    c.solver.t_end = 1.0;
    c.aero.as_mut().expect("aero").wake = prescribed_wake();
    c.solver.backend = BackendConfig::Dopri5 {
        rtol: 1e-10,
        atol: 1e-12,
    };
    let reference = tip_history(&c);
    let rtol = 1e-7;
    let mut pairs = vec![
        (
            FormulationKind::JointCoordinates,
            BackendConfig::DiffsolBdf {
                rtol,
                atol: rtol * 1e-2,
            },
        ),
        (
            FormulationKind::Index1 {
                alpha: 0.0,
                beta: 0.0,
                projection: true,
            },
            BackendConfig::Dopri5 {
                rtol,
                atol: rtol * 1e-2,
            },
        ),
    ];
    if cfg!(feature = "ida") {
        pairs.push((
            FormulationKind::JointCoordinates,
            BackendConfig::Ida {
                rtol,
                atol: rtol * 1e-2,
                max_order: 5,
            },
        ));
    }
    for (f, b) in pairs {
        c.solver.formulation = f;
        c.solver.backend = b;
        let d = max_abs_diff(&tip_history(&c), &reference);
        println!("{} / {}: max tip difference {d:.3e} m", f.name(), b.name());
        assert!(d < 10.0 * rtol * 0.1, "{} / {}: {d}", f.name(), b.name());
    }
}

/// Strong coupling that cannot converge in the iterations allowed is a typed error
/// with the time of the step, never a warning that carries on.
#[test]
fn coupling_non_convergence_is_a_typed_error() {
    let mut c = case("paper-wing-gust");
    c.solver.t_end = 0.1;
    c.coupling.scheme = Scheme::Strong;
    c.coupling.tolerance = 1e-15;
    c.coupling.max_iterations = 2;
    let mut recs = Vec::new();
    match run_case(&c, &mut recs) {
        Err(RunCaseError::Stopped(StopReason::Failed {
            error: RunError::Coupling { t, iterations, .. },
            ..
        })) => {
            assert_eq!(iterations, 2);
            assert_eq!(t, 0.0);
            assert_eq!(recs.len(), 1, "the record at t = 0 was delivered");
        }
        other => panic!("expected a coupling error, got {other:?}"),
    }
}

/// A lattice node that reaches the ground plane stops the run with the aero error
/// and its time; the records before it were delivered.
#[test]
fn lattice_reaching_the_ground_is_a_typed_error() {
    let mut c = case("paper-wing-heave-ground");
    c.solver.t_end = 1.0;
    c.motion = Motion::Heave {
        amplitude: 3.0,
        omega: 2.0 * std::f64::consts::PI,
        phase: std::f64::consts::PI,
    };
    let mut recs = Vec::new();
    match run_case(&c, &mut recs) {
        Err(RunCaseError::Stopped(StopReason::Failed {
            error: RunError::Aero(e),
            ..
        })) => {
            println!("{e}");
            assert!(
                e.t > 0.1 && e.t < 0.5,
                "the root goes below 2.7 m at t ~ 0.25 s: {}",
                e.t
            );
            assert!(matches!(
                e.source,
                wingdyn_aero::AeroError::GroundCrossing { .. }
            ));
            assert!(recs.len() > 2);
            assert!(recs.last().expect("records").t < e.t);
        }
        other => panic!("expected a ground crossing, got {other:?}"),
    }
}

fn field_error(text: &str) -> String {
    match Case::from_toml(text) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

/// Inconsistent coupled-case input names the field, the value and what is allowed.
#[test]
fn coupled_case_bad_input() {
    let path = format!(
        "{}/cases/paper-wing-heave-ground.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(path).expect("case");
    let e = field_error(&text.replace("output_dt = 0.025", "output_dt = 0.03"));
    assert!(e.contains("solver.output_dt") && e.contains("0.025"), "{e}");
    let e = field_error(&text.replace("t_end = 4.0", "t_end = 4.01"));
    assert!(e.contains("solver.t_end") && e.contains("multiple"), "{e}");
    let e =
        field_error(&text.replace("[aero.ground]\nheight = 2.7", "[aero.ground]\nheight = 3.0"));
    assert!(e.contains("aero.ground.height") && e.contains("2.7"), "{e}");
    let e = field_error(&text.replace(
        "[aero.time]",
        "[aero.motion]\nkind = \"harmonic\"\nheave_amplitude = 0.1\nomega = 1.0\n\n[aero.time]",
    ));
    assert!(e.contains("aero.motion"), "{e}");
    let e = field_error(&text.replace("scheme = \"loose\"", "scheme = \"tight\""));
    assert!(e.contains("tight"), "{e}");
    let e = field_error(&text.replace(
        "scheme = \"loose\"",
        "scheme = \"strong\"\nrelaxation = 1.5",
    ));
    assert!(
        e.contains("coupling.relaxation") && e.contains("1.5"),
        "{e}"
    );
}

fn mean_iterations(recs: &[Record]) -> f64 {
    let its: Vec<f64> = recs
        .iter()
        .skip(1)
        .map(|r| r.aero.as_ref().expect("coupled").sample.iterations as f64)
        .collect();
    its.iter().sum::<f64>() / its.len() as f64
}

/// Strong coupling with IQN-ILS (the default accelerator) and with Aitken's
/// relaxation converge to the same fixed point of each step (both to the relative
/// load residual 1e-6): lift and tip deflection of the bundled heave near the
/// ground agree to 1e-5 relative over 1 s (ten times the convergence tolerance, the
/// difference of two iterates each within it), and IQN-ILS takes fewer iterations
/// (Degroote et al. 2009 report a factor of about two on fluid-structure problems).
#[test]
fn iqn_ils_and_aitken_reach_the_same_loads_and_iqn_iterates_less() {
    use wingdyn::coupling::Accelerator;
    let mut c = case("paper-wing-heave-ground");
    c.solver.t_end = 1.0;
    c.coupling.scheme = Scheme::Strong;
    let with = |a: Accelerator| {
        let mut c = c.clone();
        c.coupling.accelerator = a;
        run(&c)
    };
    let aitken = with(Accelerator::Aitken);
    let iqn = with(Accelerator::IqnIls);
    assert_eq!(aitken.len(), iqn.len());
    let lift_scale = aitken.iter().map(|r| lift(r).abs()).fold(0.0, f64::max);
    let tip_scale = aitken
        .iter()
        .map(|r| tip_deflection(r, &c).abs())
        .fold(0.0, f64::max);
    let (mut dl, mut dz) = (0.0f64, 0.0f64);
    for (a, b) in aitken.iter().zip(&iqn) {
        dl = dl.max((lift(a) - lift(b)).abs());
        dz = dz.max((tip_deflection(a, &c) - tip_deflection(b, &c)).abs());
    }
    let (ma, mi) = (mean_iterations(&aitken), mean_iterations(&iqn));
    println!(
        "lift {:.2e} of {lift_scale:.3e} N, tip {:.2e} of {tip_scale:.3e} m; iterations per step: aitken {ma:.2}, iqn-ils {mi:.2}",
        dl, dz
    );
    assert!(dl <= 1e-5 * lift_scale, "lift differs by {dl:e}");
    assert!(dz <= 1e-5 * tip_scale, "tip differs by {dz:e}");
    assert!(mi < ma, "iqn-ils {mi} vs aitken {ma} iterations per step");
}

/// Maximum twist (the torsion joint angles, rad) over the records in `[from, to)`.
fn max_twist(recs: &[Record], from: usize, to: usize) -> f64 {
    recs[from..to]
        .iter()
        .flat_map(|r| r.angles.iter().skip(1).step_by(2))
        .fold(0.0f64, |a, v| a.max(v.abs()))
}

/// Run a coupled case through the plan, keeping its records and warnings.
fn run_plan(c: &Case) -> (Vec<Record>, Vec<String>) {
    let plan = wingdyn::case::Plan::from_case(c).expect("plan");
    let mut recs = Vec::new();
    let ended = wingdyn::run::run(&plan, &mut recs);
    assert!(ended.stop.completed(), "{}", ended.stop);
    (recs, ended.summary.warnings)
}

/// The Goland-type wing at 140 m/s (cases/goland-wing.toml), 0.5 s. The aero step's
/// Nyquist frequency, 153 Hz, lies below 23 structural modes. Loose coupling's held
/// load feeds them energy: the twist grows (measured: 0.15 deg in the first half, 0.68
/// deg in the second), the interface residual stays above 10 %, and the guard warns
/// once, naming the Nyquist frequency and the remedy. Strongly coupled, the same wing
/// stays bounded (0.16 / 0.18 deg); `auto` switches to linearized coupling (joint
/// coordinates) when the guard trips and stays bounded as well. The numerical growth is the one the issue
/// reported for a Goland-type wing at this resolution (a twist oscillation of the
/// high modes); the bounds below are half the measured growth and 1.5 x the
/// measured strongly coupled amplitude.
#[test]
fn the_guard_catches_loose_coupling_feeding_high_modes() {
    let mut c = case("goland-wing");
    c.coupling.scheme = Scheme::Loose;
    let (loose, warnings) = run_plan(&c);
    let n = loose.len();
    let (first, second) = (max_twist(&loose, 0, n / 2), max_twist(&loose, n / 2, n));
    println!(
        "loose: twist {:.3} / {:.3} deg; {warnings:?}",
        first.to_degrees(),
        second.to_degrees()
    );
    assert!(second > 2.0 * first, "loose: {first:e} then {second:e} rad");
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    for w in [
        "Nyquist frequency 1/(2 dt) = 153.1 Hz",
        "coupling.scheme = \"linearized\" (joint coordinates) or \"strong\"",
    ] {
        assert!(warnings[0].contains(w), "{}", warnings[0]);
    }
    c.coupling.scheme = Scheme::Strong;
    let (strong, quiet) = run_plan(&c);
    assert!(quiet.is_empty(), "{quiet:?}");
    let strong_second = max_twist(&strong, n / 2, n);
    c.coupling.scheme = Scheme::Auto;
    let (auto, switched) = run_plan(&c);
    let auto_second = max_twist(&auto, n / 2, n);
    println!(
        "strong: {:.3} deg, auto: {:.3} deg in the second half",
        strong_second.to_degrees(),
        auto_second.to_degrees()
    );
    assert!(
        strong_second < 1.5 * max_twist(&strong, 0, n / 2),
        "strong grows"
    );
    assert!(
        auto_second < 1.5 * strong_second,
        "auto: {auto_second:e} rad"
    );
    assert_eq!(switched.len(), 1);
    assert!(
        switched[0].contains("linearized coupling from here on"),
        "{}",
        switched[0]
    );
    let last = auto.last().and_then(|r| r.aero.as_ref()).expect("coupled");
    assert_eq!(last.sample.iterations, 1, "auto ends linearized");
}

/// Below flutter and on the bundled cases the guard stays quiet: the paper wing's
/// heave and gust (loose, extrapolated) keep the interface residual below 7 %
/// (measured maxima 7.0e-2 and 6.2e-2), under the default threshold of 10 %.
#[test]
fn the_guard_is_quiet_on_the_bundled_loose_cases() {
    for name in ["paper-wing-heave-ground", "paper-wing-gust"] {
        let mut c = case(name);
        c.solver.t_end = 2.0;
        let (recs, warnings) = run_plan(&c);
        assert!(warnings.is_empty(), "{name}: {warnings:?}");
        let worst = recs
            .iter()
            .filter_map(|r| r.aero.as_ref().map(|a| a.sample.residual))
            .fold(0.0, f64::max);
        assert!(worst > 0.0 && worst < 0.1, "{name}: residual {worst}");
    }
}

/// The Goland-type wing at 140 m/s with the structure on generalized-alpha at the
/// aero step (rho_inf = 0.5): one structural step per aero step where Dopri5 takes
/// 162 loose and 672 strongly coupled (the highest mode is at 3.9 kHz), and the
/// unresolved modes are damped by the method instead of fed by the held load:
/// loosely coupled, the twist stays bounded (measured 0.147 / 0.128 deg in the two
/// halves, against 0.15 / 0.68 deg with Dopri5) and the guard stays quiet; strongly
/// coupled it is within 15 % of the Dopri5 strongly coupled twist (measured 0.162 vs
/// 0.183 deg in the second half: the method's phase and damping errors at
/// omega h = 0.29 on the torsion mode near flutter).
#[test]
fn generalized_alpha_at_the_aero_step_on_the_goland_wing() {
    let mut c = case("goland-wing");
    c.solver.backend = BackendConfig::GeneralizedAlpha {
        dt: None,
        rho_inf: 0.5,
        rtol: None,
        atol: None,
        project_velocities: false,
    };
    c.coupling.scheme = Scheme::Loose;
    let plan = wingdyn::case::Plan::from_case(&c).expect("plan");
    let mut loose = Vec::new();
    let ended = wingdyn::run::run(&plan, &mut loose);
    assert!(ended.stop.completed(), "{}", ended.stop);
    let n = loose.len();
    assert_eq!(ended.summary.stats.steps, n - 1, "one step per aero step");
    assert!(
        ended.summary.warnings.is_empty(),
        "{:?}",
        ended.summary.warnings
    );
    let (first, second) = (max_twist(&loose, 0, n / 2), max_twist(&loose, n / 2, n));
    assert!(second < 1.2 * first, "loose: {first:e} then {second:e} rad");
    c.coupling.scheme = Scheme::Strong;
    let (strong, _) = run_plan(&c);
    let mut reference = case("goland-wing");
    reference.coupling.scheme = Scheme::Strong;
    let (dopri, _) = run_plan(&reference);
    let (a, b) = (max_twist(&strong, n / 2, n), max_twist(&dopri, n / 2, n));
    println!(
        "twist, second half: generalized-alpha {:.4} deg, dopri5 {:.4} deg (strong)",
        a.to_degrees(),
        b.to_degrees()
    );
    assert!((a - b).abs() < 0.15 * b, "{a:e} vs {b:e} rad");
}

/// The Goland-type wing at 140 m/s, linearized coupling: one load solve per aero
/// step (a second Newton step only where the Jacobian of the loads was just
/// computed, and after steps whose first Newton step left an interface residual
/// above 3e-4) and the twist
/// stays bounded where loose coupling's grows, at strong coupling's amplitude on the
/// same structural backend (linearized coupling takes strong coupling's fixed point
/// in one Newton step). Reference: strong coupling of the same case and backend.
/// Measured (largest twist, second half): 0.183 vs 0.183 deg with Dopri5, 0.162 vs
/// 0.162 deg with generalized-alpha at the aero step (loose coupling with Dopri5:
/// 0.68 deg); 3 of 154 aero steps with a second load solve. Bounds: within 1 %, the
/// guard quiet, at most 5 % of the aero steps with a second load solve.
#[test]
fn linearized_coupling_keeps_the_goland_wing_bounded_at_one_solve_per_step() {
    for backend in [None, Some("generalized-alpha")] {
        let mut c = case("goland-wing");
        if let Some(b) = backend {
            c.solver.backend = BackendConfig::from_name(b, (1e-6, 1e-9), 1e-4).expect("backend");
        }
        c.coupling.scheme = Scheme::Strong;
        let (strong, _) = run_plan(&c);
        let n = strong.len();
        let reference = max_twist(&strong, n / 2, n);
        c.coupling.scheme = Scheme::Linearized;
        let (recs, warnings) = run_plan(&c);
        let twist = max_twist(&recs, n / 2, n);
        println!(
            "linearized ({backend:?}): {:.4} deg vs strong {:.4} deg",
            twist.to_degrees(),
            reference.to_degrees()
        );
        assert!(
            (twist / reference - 1.0).abs() < 0.01,
            "{twist:e} vs {reference:e} rad"
        );
        assert!(warnings.is_empty(), "{warnings:?}");
        let iterations: Vec<usize> = recs
            .iter()
            .filter_map(|r| r.aero.as_ref())
            .map(|a| a.sample.iterations)
            .collect();
        let second = iterations.iter().filter(|&&i| i > 1).count();
        println!(
            "  {second} of {} aero steps with a second load solve",
            iterations.len()
        );
        assert!(iterations.iter().all(|&i| i <= 2), "{iterations:?}");
        assert!(second * 20 <= iterations.len(), "{second} second solves");
    }
}

/// The bundled heave near the ground (4 s) and gust (3 s) at their own aero step:
/// linearized coupling against strong coupling (converged to 1e-6 in the loads), the
/// reference. Measured: largest lift difference over the largest lift 9.2e-6 and
/// 4.2e-8; tip deflection relative to the fuselage, largest difference over its
/// largest excursion from t = 0, 4.6e-4 and 1.3e-6 (loose coupling, extrapolated:
/// 3.1e-3 / 8.5e-4 in lift, 2.7e-2 / 1.5e-2 at the tip). Bounds: 1e-4 in lift and
/// 1e-3 at the tip, the agreement the coupling issue asks of a scheme at one load
/// solve per step.
#[test]
fn linearized_coupling_follows_strong_on_the_bundled_heave_and_gust() {
    for name in ["paper-wing-heave-ground", "paper-wing-gust"] {
        let mut c = case(name);
        c.coupling.scheme = Scheme::Strong;
        let (strong, _) = run_plan(&c);
        c.coupling.scheme = Scheme::Linearized;
        let (linear, warnings) = run_plan(&c);
        assert!(warnings.is_empty(), "{name}: {warnings:?}");
        let scale = |v: &[f64]| v.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        let lifts = |r: &[Record]| r.iter().map(lift).collect::<Vec<_>>();
        let (ls, ll) = (lifts(&strong), lifts(&linear));
        let lift_error = max_abs_diff(&ls, &ll) / scale(&ls);
        let tips = |r: &[Record]| {
            let z0 = tip_deflection(&r[0], &c);
            r.iter()
                .map(|x| tip_deflection(x, &c) - z0)
                .collect::<Vec<_>>()
        };
        let (ts, tl) = (tips(&strong), tips(&linear));
        let tip_error = max_abs_diff(&ts, &tl) / scale(&ts);
        println!("{name}: linearized vs strong, lift {lift_error:.2e}, tip {tip_error:.2e}");
        assert!(lift_error < 1e-4, "{name}: lift {lift_error:e}");
        assert!(tip_error < 1e-3, "{name}: tip {tip_error:e}");
    }
}
