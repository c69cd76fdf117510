//! `wingdyn check` builds the plan `wingdyn run` builds: whatever `check` accepts,
//! `run` starts, and whatever it refuses, `run` refuses with the same message. The
//! case kind is decided by one rule with a message for each wrong combination, and a
//! command-line flag that does not apply to a case's kind is refused.
use std::path::PathBuf;
use std::process::{Command, Output};

use wingdyn::case::{CaseFile, Overrides, Plan, PlanKind};
use wingdyn::run::{PrescribedRecord, Record, Sink};

fn wingdyn(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run wingdyn")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wingdyn-plan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

/// Each case (name, text, words) is refused, by the parser or the plan, with an
/// error holding every one of its words.
fn assert_refused(cases: &[(&str, String, &[&str])]) {
    for (name, text, words) in cases {
        let err = match CaseFile::parse(text) {
            Err(e) => e.to_string(),
            Ok(file) => Plan::build(file, text, name)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_else(|| panic!("{name} accepted")),
        };
        for w in words.iter() {
            assert!(err.contains(w), "{name}: {err}");
        }
    }
}

fn bundled() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("cases/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    v
}

/// Takes the first record, then asks to stop: the run has started.
#[derive(Default)]
struct FirstStep(usize);

impl Sink for FirstStep {
    fn record(&mut self, _r: &Record) -> Result<(), String> {
        self.0 += 1;
        Ok(())
    }
    /// After the first record (the spin-up of a coupled case runs to its end).
    fn stop_requested(&self) -> bool {
        self.0 >= 1
    }
}

impl Sink<PrescribedRecord> for FirstStep {
    fn record(&mut self, _r: &PrescribedRecord) -> Result<(), String> {
        self.0 += 1;
        Ok(())
    }
    fn stop_requested(&self) -> bool {
        true
    }
}

/// Every bundled case: `check` accepts it, and its plan runs its first step (the
/// run is interrupted after it, not failed).
#[test]
fn check_accepts_and_run_starts_every_bundled_case() {
    let cases = bundled();
    assert!(cases.len() >= 18, "{} bundled cases", cases.len());
    for path in cases {
        let p = path.to_str().expect("utf-8");
        let o = wingdyn(&["check", p]);
        assert!(o.status.success(), "check {p}: {}", stderr(&o));
        let (file, text) = CaseFile::read(p).expect("parses");
        let plan = Plan::build(file, &text, "test").expect("plan");
        let mut sink = FirstStep::default();
        let ended = match &plan.kind {
            PlanKind::Prescribed(pp) => wingdyn::run::run_prescribed(pp, &mut sink).0,
            _ => wingdyn::run::run(&plan, &mut sink),
        };
        assert_eq!(ended.stop.status(), "interrupted", "{p}: {}", ended.stop);
        assert_eq!(sink.0, 1, "{p}");
    }
}

/// Invalid variants of bundled cases: `check` and `run` both refuse them, before any
/// step, with the same message, which names the field.
#[test]
fn check_and_run_refuse_the_same_cases_with_the_same_message() {
    let read = |n: &str| {
        std::fs::read_to_string(format!("{}/cases/{n}.toml", env!("CARGO_MANIFEST_DIR")))
            .expect("bundled")
    };
    let wing = read("paper-wing");
    let coupled = read("paper-wing-heave-ground");
    let cart = read("driven-cart-pendulum");
    let variants: Vec<(&str, String, &str)> = vec![
        // Below the tolerance floor the methods apply (100 machine epsilons).
        (
            "rtol",
            wing.replace("rtol = 1e-8", "rtol = 1e-15"),
            "solver.backend.rtol",
        ),
        (
            "pair",
            wing.replace(
                "formulation = { kind = \"joint-coordinates\" }",
                "formulation = { kind = \"ggl\" }",
            )
            .replace("kind = \"dopri5\"", "kind = \"diffsol-bdf\""),
            "solver.backend.kind",
        ),
        (
            "output-dt",
            coupled.replace("output_dt = 0.025", "output_dt = 0.03"),
            "solver.output_dt",
        ),
        (
            "t-end",
            coupled.replace("t_end = 4.0", "t_end = 4.01"),
            "solver.t_end",
        ),
        (
            "joint-coordinates-with-drives",
            cart.replace("kind = \"index-1\"", "kind = \"joint-coordinates\""),
            "drives",
        ),
        (
            "unknown-field",
            wing.replace("[wing]\n", "[wing]\nspan_typo = 3\n"),
            "span_typo",
        ),
    ];
    for (name, text, field) in variants {
        let path = tmp(&format!("{name}.toml"));
        std::fs::write(&path, &text).expect("write");
        let p = path.to_str().expect("utf-8");
        let check = wingdyn(&["check", p]);
        let out = tmp(&format!("{name}.h5"));
        let run = wingdyn(&["run", p, "--quiet", "-o", out.to_str().expect("utf-8")]);
        assert!(!check.status.success(), "check accepted {name}");
        assert!(!run.status.success(), "run accepted {name}");
        assert_eq!(stderr(&check), stderr(&run), "{name}");
        assert!(stderr(&check).contains(field), "{name}: {}", stderr(&check));
        assert!(!out.exists(), "{name}: run wrote a file before refusing");
    }
}

/// Each wrong combination of tables has its own message.
#[test]
fn wrong_table_combinations_say_what_they_found() {
    let read = |n: &str| {
        std::fs::read_to_string(format!("{}/cases/{n}.toml", env!("CARGO_MANIFEST_DIR")))
            .expect("bundled")
    };
    let coupled = read("paper-wing-heave-ground");
    let system = read("shaken-pendulum");
    // The coupled case without its [wing] (and its subtables).
    let no_wing: String = {
        let start = coupled.find("[wing]").expect("wing");
        let end = coupled.find("[motion]").expect("motion");
        format!("{}{}", &coupled[..start], &coupled[end..])
    };
    let aero: String = coupled[coupled.find("[aero").expect("aero")..].to_string();
    let with_system = format!("{system}\n{aero}");
    let both = format!(
        "{system}\n{}",
        &coupled[coupled.find("[wing]").expect("wing")..coupled.find("[motion]").expect("m")]
    );
    let cases: Vec<(&str, String, &[&str])> = vec![
        (
            "aero-without-wing",
            no_wing,
            &["wing", "[solver]", "aerodynamics-only"],
        ),
        ("wing-and-system", both, &["wing / system", "both"]),
        (
            "aero-with-system",
            with_system,
            &["coupling.bodies", "absent", "[system] bodies"],
        ),
        (
            "nothing",
            "name = \"x\"\n".to_string(),
            &["none of them", "[aero] alone"],
        ),
    ];
    assert_refused(&cases);
}

/// Flags a case's kind does not take are refused with the reason; those it takes
/// change the case before it is validated (--t-end on an aerodynamics-only case
/// sets its length, --free-air removes its ground plane).
#[test]
fn flags_apply_to_the_case_kind_or_are_refused() {
    for (case, flag, words) in [
        (
            "aero-ar4-impulsive",
            &["--formulation", "ggl"][..],
            &["--formulation", "aerodynamics-only"][..],
        ),
        (
            "aero-ar4-impulsive",
            &["--backend", "ida"],
            &["--backend", "aerodynamics-only"],
        ),
        (
            "aero-ar4-impulsive",
            &["--coupling", "strong"],
            &["--coupling", "coupled"],
        ),
        (
            "paper-wing",
            &["--free-air"],
            &["--free-air", "no air loads"],
        ),
        (
            "paper-wing",
            &["--coupling", "strong"],
            &["--coupling", "no air loads"],
        ),
        (
            "paper-wing",
            &["--speed", "50"],
            &["--speed", "no air loads"],
        ),
        (
            "aero-ar4-impulsive",
            &["--speed", "50"],
            &["--speed", "coupled"],
        ),
        (
            "typical-section",
            &["--speed=0"],
            &["--speed", "= 0", "a finite speed > 0 m/s"],
        ),
    ] {
        let path = format!("cases/{case}.toml");
        let mut args = vec!["run", path.as_str(), "--quiet"];
        args.extend_from_slice(flag);
        let o = wingdyn(&args);
        assert!(!o.status.success(), "{case} {flag:?} accepted");
        for w in words {
            assert!(stderr(&o).contains(w), "{case} {flag:?}: {}", stderr(&o));
        }
    }
    let text = std::fs::read_to_string(format!(
        "{}/cases/aero-ar4-heave-k0.3-h0.25.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("bundled");
    let mut file = CaseFile::parse(&text).expect("parses");
    Overrides {
        t_end: Some(0.5),
        free_air: true,
        ..Overrides::default()
    }
    .apply(&mut file)
    .expect("applies");
    let plan = Plan::build(file, &text, "t").expect("plan");
    let PlanKind::Prescribed(p) = &plan.kind else {
        panic!("aerodynamics-only");
    };
    assert!(p.case.aero.ground.is_none());
    // Steps of dt to cover 0.5 s: the first at t = 0.
    assert_eq!(p.steps, (0.5 / p.dt - 1e-9).ceil() as usize);
    assert!(plan.name.ends_with("(free air)"), "{}", plan.name);
}

/// `--speed` keeps the wake panels' length: the aero step and the output interval
/// scale with 1 / U, and the run keeps its length in whole output intervals.
#[test]
fn speed_scales_the_aero_step_and_keeps_the_run_length() {
    let path = format!("{}/cases/typical-section.toml", env!("CARGO_MANIFEST_DIR"));
    let (mut file, text) = CaseFile::read(&path).expect("case");
    let CaseFile::Structure(before) = file.clone() else {
        panic!("coupled");
    };
    Overrides {
        speed: Some(57.0),
        ..Overrides::default()
    }
    .apply(&mut file)
    .expect("applies");
    let plan = Plan::build(file, &text, "t").expect("plan");
    let (s, a) = (
        plan.structure().expect("structure"),
        plan.coupled_aero().expect("coupled"),
    );
    let (u0, dt0) = (
        before.aero.as_ref().expect("aero").flow.speed,
        before.aero.as_ref().expect("aero").time.dt.expect("dt"),
    );
    // Exact algebra up to round-off in the products.
    assert!((a.dt * 57.0 - dt0 * u0).abs() < 1e-15);
    assert!((s.case.solver.output_dt - before.solver.output_dt * u0 / 57.0).abs() < 1e-15);
    assert_eq!(a.output_every, 1);
    let records = (before.solver.t_end / s.case.solver.output_dt).round();
    assert!((s.case.solver.t_end - records * s.case.solver.output_dt).abs() < 1e-12);
    assert_eq!(a.steps, (s.case.solver.t_end / a.dt).round() as usize);
    assert!(plan.name.ends_with("(57 m/s)"), "{}", plan.name);
}

/// The bodies that carry the lattice of a `[system]` case are checked by name, and
/// the span stations of a chain of them by count, order, and cover of the lattice; a
/// coupling scheme that does not fit the formulation is refused.
#[test]
fn surface_bodies_and_schemes_are_checked() {
    let read = |n: &str| {
        std::fs::read_to_string(format!("{}/cases/{n}.toml", env!("CARGO_MANIFEST_DIR")))
            .expect("bundled")
    };
    let section = read("typical-section");
    let with = |line: &str| section.replace("bodies = [\"wing\"]", line);
    let wing =
        read("paper-wing-heave-ground").replace("[coupling]", "[coupling]\nbodies = [\"x\"]");
    let cases: Vec<(&str, String, &[&str])> = vec![
        (
            "unknown body",
            with("bodies = [\"wng\"]"),
            &[
                "coupling.bodies[0]",
                "\"wng\"",
                "a body of [system]",
                "carriage, wing",
            ],
        ),
        (
            "twice",
            with("bodies = [\"wing\", \"wing\"]"),
            &["coupling.bodies[1]", "listed once"],
        ),
        (
            "chain without stations",
            with("bodies = [\"carriage\", \"wing\"]"),
            &["coupling.span_stations", "0 stations", "3 stations"],
        ),
        (
            "stations out of order",
            with("bodies = [\"carriage\", \"wing\"]\nspan_stations = [0.0, 10.0, 5.0]"),
            &[
                "coupling.span_stations[2]",
                "5",
                "greater than the one before",
            ],
        ),
        (
            "lattice beyond the stations",
            with("bodies = [\"carriage\", \"wing\"]\nspan_stations = [0.0, 4.0, 8.0]"),
            &["aero lattice node", "inside the structure's span [0, 8] m"],
        ),
        (
            "bodies with [wing]",
            wing,
            &[
                "coupling.bodies / coupling.span_stations",
                "given with [wing]",
            ],
        ),
        (
            "linearized on natural coordinates",
            section
                .replace("scheme = \"strong\"", "scheme = \"linearized\"")
                .replace("kind = \"joint-coordinates\"", "kind = \"index-1\""),
            &[
                "coupling.scheme",
                "linearized with the index-1 formulation",
                "joint-coordinates",
            ],
        ),
        (
            "no Jacobian refresh",
            with("bodies = [\"wing\"]\njacobian_every = 0"),
            &["coupling.jacobian_every", ">= 1"],
        ),
        (
            "no Newton step",
            with("bodies = [\"wing\"]\nnewton_steps = 0"),
            &[
                "coupling.newton_steps",
                "0",
                "1 ..= coupling.max_iterations (30)",
            ],
        ),
        (
            "a negative Newton residual",
            with("bodies = [\"wing\"]\nnewton_residual = -1e-3"),
            &["coupling.newton_residual", "-0.001", "a finite number >= 0"],
        ),
        (
            "a refresh residual of zero",
            with("bodies = [\"wing\"]\njacobian_residual = 0.0"),
            &["coupling.jacobian_residual", "a finite number > 0"],
        ),
    ];
    assert_refused(&cases);
}
