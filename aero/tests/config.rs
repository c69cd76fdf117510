//! Configuration parsing, validation and run-time faults.

mod common;

use common::rect;
use wingdyn_aero::{
    build_mesh, run_prescribed, AeroConfig, AeroError, ChordConfig, CoreConfig, GroundConfig,
    GustConfig, MotionConfig, SolverSettings, SurfaceDims, UvlmSolver, WakeConfig,
};

fn field_of(e: AeroError) -> String {
    match e {
        AeroError::InvalidField { field, .. } => field,
        other => panic!("expected InvalidField, got {other:?}"),
    }
}

#[test]
fn every_bundled_case_parses_validates_and_runs() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if !(name.starts_with("aero-") && name.ends_with(".toml")) {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let mut cfg = AeroConfig::from_case_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        cfg.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
        // A few steps of each (the full runs are the lead's `wingdyn run`).
        cfg.time.t_end = None;
        cfg.time.steps = Some(3);
        let h = run_prescribed(&cfg).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(h.cl.iter().all(|c| c.is_finite()), "{name}");
        n += 1;
    }
    assert!(n >= 8, "found only {n} aero cases");
}

#[test]
fn tables_and_defaults_round_trip() {
    let text = r#"
        [surface]
        chord = { kind = "table", eta = [0.0, 0.5, 1.0], chord = [2.0, 1.5, 0.8] }
        span = 10.0
        sweep_deg = 25.0
        camber = { kind = "naca4", max_camber = 0.02, position = 0.4 }
        chord_spacing = "cosine"
        span_spacing = "cosine"
        [core]
        kind = "lamb-oseen"
        radius = 0.01
        [wake]
        kind = "prescribed"
        max_rows = 30
        [gust]
        kind = "sinusoidal"
        amplitude = 1.0
        wavelength = 20.0
    "#;
    let cfg = AeroConfig::from_toml_str(text).unwrap();
    cfg.validate().unwrap();
    assert_eq!(cfg.flow.density, 1.225);
    assert_eq!(cfg.wake.max_rows(), Some(30));
    assert_eq!(cfg.wake.shed_fraction(), 0.25);
    let back = toml::to_string(&cfg).unwrap();
    assert_eq!(AeroConfig::from_toml_str(&back).unwrap(), cfg);
    // Cambered, swept, cosine-spaced mesh runs and lifts at zero incidence (camber).
    let mut c = cfg.clone();
    c.time.steps = Some(5);
    c.surface.ns = 12;
    let h = run_prescribed(&c).unwrap();
    assert!(h.cl[4] > 0.05);
}

#[test]
fn unknown_fields_and_kinds_are_parse_errors() {
    for text in [
        "[surface]\nspam = 1.0\n",
        "[core]\nkind = \"rankine\"\nradius = 0.1\n",
        "[wake]\nkind = \"free\"\nfreeze = 3\n",
        "[flow]\nspeed = \"fast\"\n",
    ] {
        match AeroConfig::from_toml_str(text) {
            Err(AeroError::Parse { message }) => assert!(!message.is_empty()),
            other => panic!("{text}: expected a parse error, got {other:?}"),
        }
    }
}

#[test]
fn bad_values_are_rejected_naming_the_field() {
    let base = rect(4.0, 4, 8, 5.0);
    type Edit = Box<dyn Fn(&mut AeroConfig)>;
    let cases: Vec<(&str, Edit)> = vec![
        (
            "surface.chord.root",
            Box::new(|c| {
                c.surface.chord = ChordConfig::Linear {
                    root: 0.0,
                    tip: 1.0,
                }
            }),
        ),
        (
            "surface.chord.tip",
            Box::new(|c| {
                c.surface.chord = ChordConfig::Linear {
                    root: 1.0,
                    tip: -1.0,
                }
            }),
        ),
        ("surface.span", Box::new(|c| c.surface.span = 0.0)),
        ("surface.span", Box::new(|c| c.surface.span = f64::NAN)),
        ("surface.nc", Box::new(|c| c.surface.nc = 0)),
        ("surface.ns", Box::new(|c| c.surface.ns = 0)),
        (
            "surface.incidence_deg",
            Box::new(|c| c.surface.incidence_deg = 45.0),
        ),
        (
            "surface.pitch_axis",
            Box::new(|c| c.surface.pitch_axis = 1.5),
        ),
        ("flow.speed", Box::new(|c| c.flow.speed = 0.0)),
        // 1/2 rho U^2 underflows to 0 or overflows: the coefficients would be inf.
        ("flow.speed", Box::new(|c| c.flow.speed = 1e-300)),
        ("flow.speed", Box::new(|c| c.flow.speed = 1e200)),
        ("flow.density", Box::new(|c| c.flow.density = -1.0)),
        ("time.dt", Box::new(|c| c.time.dt = Some(0.0))),
        ("time.dt", Box::new(|c| c.time.dt = Some(-0.01))),
        ("time.steps", Box::new(|c| c.time.steps = Some(0))),
        (
            "time.steps",
            Box::new(|c| {
                c.time.steps = Some(3);
                c.time.t_end = Some(1.0);
            }),
        ),
        (
            "core.radius",
            Box::new(|c| c.core = CoreConfig::Vatistas { radius: Some(0.0) }),
        ),
        (
            "core.radius",
            Box::new(|c| c.core = CoreConfig::CutOff { radius: Some(-0.1) }),
        ),
        (
            "ground.height",
            Box::new(|c| c.ground = Some(GroundConfig { height: -1.0 })),
        ),
        // Surface below the ground plane: 10 deg incidence puts the trailing edge
        // 0.75 sin(10 deg) = 0.13 m below the pitch axis at 0.1 m.
        (
            "ground.height",
            Box::new(|c| {
                c.surface.incidence_deg = 10.0;
                c.ground = Some(GroundConfig { height: 0.1 });
            }),
        ),
        (
            "gust.gradient",
            Box::new(|c| {
                c.gust = GustConfig::OneMinusCosine {
                    gradient: 5.0,
                    u_ref: Some(17.07),
                    alleviation: Some(1.0),
                    altitude: 0.0,
                    profile: None,
                    x0: 0.0,
                    allow_any_gradient: false,
                }
            }),
        ),
        (
            "gust.gradient",
            Box::new(|c| {
                c.gust = GustConfig::OneMinusCosine {
                    gradient: 120.0,
                    u_ref: Some(17.07),
                    alleviation: Some(1.0),
                    altitude: 0.0,
                    profile: None,
                    x0: 0.0,
                    allow_any_gradient: false,
                }
            }),
        ),
        (
            "gust.alleviation",
            Box::new(|c| {
                c.gust = GustConfig::OneMinusCosine {
                    gradient: 30.0,
                    u_ref: Some(17.07),
                    alleviation: Some(1.5),
                    altitude: 0.0,
                    profile: None,
                    x0: 0.0,
                    allow_any_gradient: false,
                }
            }),
        ),
        (
            "gust.wavelength",
            Box::new(|c| {
                c.gust = GustConfig::Sinusoidal {
                    amplitude: 1.0,
                    wavelength: 0.0,
                    x0: 0.0,
                }
            }),
        ),
        (
            "wake.shed_fraction",
            Box::new(|c| {
                c.wake = WakeConfig::Free {
                    max_rows: None,
                    freeze_after: None,
                    shed_fraction: 2.0,
                }
            }),
        ),
        (
            "wake.max_rows",
            Box::new(|c| {
                c.wake = WakeConfig::Prescribed {
                    max_rows: Some(0),
                    shed_fraction: 0.25,
                }
            }),
        ),
        (
            "motion.omega",
            Box::new(|c| {
                c.motion = MotionConfig::Harmonic {
                    heave_amplitude: 0.1,
                    pitch_amplitude_deg: 0.0,
                    pitch_phase_deg: 0.0,
                    omega: None,
                    reduced_frequency: None,
                    pivot: None,
                }
            }),
        ),
        (
            "motion.time",
            Box::new(|c| {
                c.motion = MotionConfig::Table {
                    time: vec![0.0, 0.0],
                    heave: vec![0.0, 0.1],
                    pitch_deg: vec![],
                    pivot: None,
                }
            }),
        ),
        (
            "motion.heave",
            Box::new(|c| {
                c.motion = MotionConfig::Table {
                    time: vec![0.0, 1.0],
                    heave: vec![0.0],
                    pitch_deg: vec![],
                    pivot: None,
                }
            }),
        ),
        ("loads.ref_area", Box::new(|c| c.loads.ref_area = Some(0.0))),
    ];
    for (field, edit) in cases {
        let mut c = base.clone();
        edit(&mut c);
        let err = c.validate().expect_err(field);
        let msg = err.to_string();
        assert_eq!(field_of(err), field, "{msg}");
        // The same check guards the runner.
        assert!(run_prescribed(&c).is_err());
    }
    // A gradient outside 9-107 m is accepted when explicitly allowed.
    let mut c = base.clone();
    c.gust = GustConfig::OneMinusCosine {
        gradient: 2.0,
        u_ref: Some(17.07),
        alleviation: Some(1.0),
        altitude: 0.0,
        profile: None,
        x0: 0.0,
        allow_any_gradient: true,
    };
    c.validate().unwrap();
}

#[test]
fn wing_crossing_the_ground_is_a_typed_error_with_the_time() {
    // Flat wing at h = 0.2 m heaving with h0 = 0.3 m, omega = 6 rad/s: the wing reaches
    // the ground when 0.3 sin(omega t) = -0.2, i.e. at t* = (pi + asin(2/3)) / omega.
    let mut c = rect(4.0, 4, 8, 0.0);
    c.ground = Some(GroundConfig { height: 0.2 });
    c.motion = MotionConfig::Harmonic {
        heave_amplitude: 0.3,
        pitch_amplitude_deg: 0.0,
        pitch_phase_deg: 0.0,
        omega: Some(6.0),
        reduced_frequency: None,
        pivot: None,
    };
    c.time.steps = Some(200);
    let t_star = (std::f64::consts::PI + (2.0f64 / 3.0).asin()) / 6.0;
    match run_prescribed(&c) {
        Err(AeroError::GroundCrossing { what, time, z, .. }) => {
            assert_eq!(what, "wing");
            assert!(z <= 0.0);
            // First step at or after t*: within one step of it.
            let dt = c.time.dt.unwrap_or(0.025);
            assert!(
                time >= t_star - 1e-12 && time < t_star + dt,
                "t = {time}, t* = {t_star}"
            );
        }
        other => panic!("expected GroundCrossing, got {other:?}"),
    }
}

#[test]
fn wake_crossing_the_ground_is_a_typed_error_with_the_time() {
    // A downward gust of 5 m/s blows the free wake (shed 0.1 m above the ground) into the
    // plane within a few steps; the error names the wake and a time after the gust start.
    let mut c = rect(4.0, 4, 8, 0.0);
    c.ground = Some(GroundConfig { height: 0.1 });
    c.wake = WakeConfig::default();
    c.gust = GustConfig::SharpEdged {
        amplitude: -5.0,
        x0: 0.0,
    };
    c.time.steps = Some(100);
    match run_prescribed(&c) {
        Err(AeroError::GroundCrossing { what, time, .. }) => {
            assert_eq!(what, "wake");
            assert!(time > 0.0 && time < 1.0, "{time}");
        }
        other => panic!("expected GroundCrossing, got {other:?}"),
    }
}

#[test]
fn coincident_panels_give_a_singular_matrix_error() {
    // Two identical surfaces on top of each other: their rows of the influence matrix are
    // equal, so the matrix is singular; the solver must say so instead of returning NaN.
    let cfg = rect(4.0, 2, 4, 5.0);
    let mesh = build_mesh(&cfg).unwrap();
    let set = SolverSettings::from_config(&cfg).unwrap();
    let dims = vec![SurfaceDims { nc: 2, ns: 4 }; 2];
    let mut solver = UvlmSolver::new(set, dims).unwrap();
    let mut nodes = mesh.nodes.clone();
    nodes.extend_from_slice(&mesh.nodes);
    let vel = vec![[0.0; 3]; nodes.len()];
    match solver.step(0.0, &nodes, &vel) {
        Err(AeroError::SingularMatrix { time, .. }) => assert_eq!(time, 0.0),
        other => panic!("expected SingularMatrix, got {other:?}"),
    }
}

#[test]
fn step_inputs_are_checked() {
    let cfg = rect(4.0, 2, 4, 5.0);
    let mesh = build_mesh(&cfg).unwrap();
    let mut solver = UvlmSolver::from_config(&cfg).unwrap();
    let vel = vec![[0.0; 3]; mesh.nodes.len()];
    assert!(matches!(
        solver.step(0.0, &mesh.nodes[1..], &vel),
        Err(AeroError::WrongLength { .. })
    ));
    let mut bad = mesh.nodes.clone();
    bad[3][1] = f64::NAN;
    assert!(matches!(
        solver.step(0.0, &bad, &vel),
        Err(AeroError::NonFinite { .. })
    ));
    let flat = vec![[0.0; 3]; mesh.nodes.len()];
    assert!(matches!(
        solver.step(0.0, &flat, &vel),
        Err(AeroError::DegeneratePanel { .. })
    ));
    solver.step(0.0, &mesh.nodes, &vel).unwrap();
    // The next step must come dt later.
    assert!(matches!(
        solver.step(0.5 * solver.dt(), &mesh.nodes, &vel),
        Err(AeroError::TimeOrder { .. })
    ));
    solver.step(solver.dt(), &mesh.nodes, &vel).unwrap();
}
