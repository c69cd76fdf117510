//! The seed's wing with the UVLM riding on its bodies (loose coupling).
use wingdyn::case::Case;
use wingdyn::coupling::{run_loose, LatticeMap};
use wingdyn::formulation::{JointCoordinates, Structural};
use wingdyn::model::Motion;
use wingdyn::sim::Record;
use wingdyn_aero::{build_mesh, AeroConfig, ChordConfig, GroundConfig, UvlmSolver, WakeConfig};
use wingdyn_rk::Dopri5;

/// The flight condition of the coupled tests: 70 m/s at sea level, 4 deg incidence,
/// the planform of the seed's wing as a half wing with its mirror image.
fn aero_config(ground: bool) -> AeroConfig {
    let mut a = AeroConfig::default();
    a.surface.chord = ChordConfig::Linear {
        root: 7.7,
        tip: 7.7 * 0.3,
    };
    a.surface.span = 32.92;
    a.surface.symmetry = true;
    a.surface.nc = 4;
    a.surface.ns = 12;
    a.surface.incidence_deg = 4.0;
    a.surface.origin = [-0.25 * 7.7, 0.0, 0.0];
    a.flow.speed = 70.0;
    a.flow.density = 1.225;
    a.wake = prescribed_wake();
    a.ground = ground.then_some(GroundConfig { height: 2.7 });
    a
}

fn prescribed_wake() -> WakeConfig {
    let text = "kind = \"prescribed\"";
    toml::from_str(text).expect("prescribed wake")
}

fn run(ground: bool, heave: f64) -> Vec<Record> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/paper-wing.toml"
    ))
    .unwrap();
    let mut case = Case::from_toml(&text).unwrap();
    case.motion = Motion::Heave {
        amplitude: heave,
        omega: 2.0 * std::f64::consts::PI * 2.0,
        phase: 0.0,
    };
    case.gravity = [0.0; 3];
    let (model, slots) = case.model().unwrap();
    let mut cfg = aero_config(ground);
    // The lattice sits on the elastic axis height of the structure.
    if !ground {
        cfg.surface.origin[2] = case.wing.as_ref().unwrap().height;
    }
    let mesh = build_mesh(&cfg).unwrap();
    let h = case.wing.as_ref().unwrap().semi_span / case.wing.as_ref().unwrap().bodies as f64;
    let stations: Vec<f64> = (0..=case.wing.as_ref().unwrap().bodies)
        .map(|i| i as f64 * h)
        .collect();
    let map = LatticeMap::new(&model, &stations, &mesh.nodes).unwrap();
    let mut aero = UvlmSolver::from_config(&cfg).unwrap();
    let mut jc = JointCoordinates::new(model).unwrap();
    let d = jc.model().ndof();
    let zero = vec![0.0; d];
    let k = jc.kinematics(&zero, &zero, 0.0).clone();
    let y0 = jc.state_from(0.0, &zero, &zero, &k.q, &k.qd);
    let _ = slots;
    let mut recs: Vec<Record> = vec![];
    let t_end = 60.0 * aero.dt();
    run_loose(
        &Dopri5::new(1e-8, 1e-10),
        jc,
        &y0,
        &mut aero,
        &map,
        t_end,
        1,
        &mut recs,
    )
    .unwrap();
    recs
}

/// Near the ground (2.7 m, h/c = 0.35 at the root) the air loads and the wing's
/// bending are larger than in free air, as the seed reports ("near ground the
/// vertical displacements of the wing are higher ... due to increasing of aerodynamic
/// loads"): mean lift, lift amplitude under a 0.1 m, 2 Hz fuselage heave, and the
/// peak root bending angle over the second half of a 1.65 s run. (The oscillating
/// part of the bending is dominated by the wing's inertia under the root
/// acceleration, about equal near and far; it is printed, not asserted.)
#[test]
fn heave_response_is_larger_near_ground() {
    let near = run(true, 0.1);
    let far = run(false, 0.1);
    let amp = |r: &[Record], f: &dyn Fn(&Record) -> f64| {
        let tail = &r[r.len() / 2..];
        let (lo, hi) = tail
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        0.5 * (hi - lo)
    };
    let lift = |r: &Record| r.aero.map_or(f64::NAN, |a| a.lift);
    let tip = |r: &Record| r.angles[0];
    let (ln, lf) = (amp(&near, &lift), amp(&far, &lift));
    let (tn, tf) = (amp(&near, &tip), amp(&far, &tip));
    println!("lift amplitude near {ln:.1} N far {lf:.1} N; root bending angle amplitude near {tn:.3e} far {tf:.3e}");
    let mean_near = near.iter().map(lift).sum::<f64>() / near.len() as f64;
    let mean_far = far.iter().map(lift).sum::<f64>() / far.len() as f64;
    println!("mean lift near {mean_near:.1} N far {mean_far:.1} N");
    assert!(ln > lf, "lift amplitude near {ln} vs far {lf}");
    let peak = |r: &[Record]| {
        r[r.len() / 2..]
            .iter()
            .map(|x| x.angles[0].abs())
            .fold(0.0, f64::max)
    };
    let (pn, pf) = (peak(&near), peak(&far));
    println!("peak root bending near {pn:.4e} rad far {pf:.4e} rad");
    assert!(pn > pf, "peak bending near {pn} vs far {pf}");
    assert!(mean_near > mean_far, "ground effect raises the mean lift");
}
