//! Bad input gets an error naming the field, the value and what is allowed.
use nalgebra::{Matrix3, Vector3};
use wingdyn::case::Case;
use wingdyn::formulation::JointCoordinates;
use wingdyn::model::{Body, Joint, JointAngle, JointCoord, SlotKind, SlotSum, ROOT};

fn paper_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/paper-wing.toml"
    ))
    .unwrap()
}

fn error_of(text: &str) -> String {
    match Case::from_toml(text).and_then(|c| c.model().map(|_| c).map_err(Into::into)) {
        Ok(_) => panic!("accepted bad input"),
        Err(e) => e.to_string(),
    }
}

fn assert_mentions(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "error `{msg}` does not mention `{p}`");
    }
}

#[test]
fn every_bundled_case_parses_and_builds() {
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/cases")).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if name.starts_with("aero-") || path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let case = Case::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        case.model().unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn unknown_field_is_named() {
    let t = paper_text().replace("semi_span = 16.46", "semi_span = 16.46\nsemispan = 3.0");
    assert_mentions(&error_of(&t), &["semispan"]);
}

#[test]
fn nonpositive_end_time_and_tolerances() {
    let t = paper_text().replace("t_end = 10.0", "t_end = 0.0");
    assert_mentions(&error_of(&t), &["solver.t_end", "0", "> 0"]);
    // The floor is the one the methods apply (`Tolerances::new`): 100 machine
    // epsilons, so a case that validates also starts.
    let t = paper_text().replace("rtol = 1e-8", "rtol = -1e-8");
    assert_mentions(
        &error_of(&t),
        &["solver.backend.rtol", "-0.00000001", ">= 2.2e-14"],
    );
    let t = paper_text().replace("rtol = 1e-8", "rtol = 1e-15");
    assert_mentions(
        &error_of(&t),
        &[
            "solver.backend.rtol",
            "0.000000000000001",
            "100 machine epsilons",
        ],
    );
}

#[test]
fn missing_bodies_and_masses() {
    let t = paper_text().replace("bodies = 6", "bodies = 0");
    assert_mentions(&error_of(&t), &["wing.bodies", "0"]);
    let t = paper_text().replace("mass = [1685.0,", "mass = [-1685.0,");
    assert_mentions(&error_of(&t), &["wing.mass.mass[0]", "-1685", "> 0"]);
    let t = paper_text().replace("mass = [1685.0, 1581.0,", "mass = [1581.0,");
    assert_mentions(
        &error_of(&t),
        &["wing.mass", "5 masses", "one of each per body (6)"],
    );
}

#[test]
fn inertia_must_be_positive_definite_and_satisfy_triangle_inequality() {
    let t = paper_text().replace("[5354.0, 8427.0, 12542.0]", "[5354.0, 8427.0, 20000.0]");
    assert_mentions(
        &error_of(&t),
        &["bodies.body0.inertia", "triangle inequality"],
    );
    let t = paper_text().replace("[5354.0, 8427.0, 12542.0]", "[-5354.0, 8427.0, 12542.0]");
    assert_mentions(
        &error_of(&t),
        &["bodies.body0.inertia", "positive definite"],
    );
}

#[test]
fn bad_geometry_of_a_body() {
    let kinds = [
        SlotKind::Point,
        SlotKind::Point,
        SlotKind::Vector,
        SlotKind::Vector,
    ];
    let i = Matrix3::identity();
    // Coincident basic points.
    let q = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    let e = Body::new("b", 0, [1, 2, 3], &kinds, &q, 1.0, Vector3::zeros(), i).unwrap_err();
    assert_mentions(&e.to_string(), &["bodies.b.points", "coincident"]);
    // Parallel vectors.
    let q = [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0];
    let e = Body::new("b", 0, [1, 2, 3], &kinds, &q, 1.0, Vector3::zeros(), i).unwrap_err();
    assert_mentions(&e.to_string(), &["bodies.b", "parallel"]);
}

#[test]
fn bad_motion_and_ranges() {
    let t = paper_text().replace(
        "[initial]",
        "[motion]\nkind = \"heave\"\namplitude = 0.1\nomega = -2.0\n\n[initial]",
    );
    assert_mentions(&error_of(&t), &["motion.omega", "-2", ">= 0"]);
    // A rigid motion: each component is checked under its own name.
    let t = paper_text().replace(
        "[initial]",
        "[motion]\nkind = \"rigid\"\npitch = { kind = \"table\", t = [0.0, 1.0, 0.5], s = [0.0, 0.1, 0.0] }\n\n[initial]",
    );
    assert_mentions(
        &error_of(&t),
        &["motion.pitch.t", "[0.0, 1.0, 0.5]", "strictly increasing"],
    );
    let t = paper_text().replace(
        "[initial]",
        "[motion]\nkind = \"rigid\"\nroll = { kind = \"sine\", amplitude = 0.1, omega = -1.0 }\n\n[initial]",
    );
    assert_mentions(&error_of(&t), &["motion.roll.omega", "-1", ">= 0"]);
    let t = paper_text().replace(
        "[initial]",
        "[motion]\nkind = \"rigid\"\nsurge = { kind = \"ramp\", rate = 1.0 }\n\n[initial]",
    );
    assert_mentions(&error_of(&t), &["surge"]);
    let t = paper_text().replace("box_width_fraction = 0.5", "box_width_fraction = 1.5");
    assert_mentions(&error_of(&t), &["wing.stiffness.box_width_fraction", "1.5"]);
    let t = paper_text().replace("height = 2.7", "height = -1.0");
    assert_mentions(&error_of(&t), &["wing.height", "-1"]);
}

/// A closed kinematic loop asked of the joint-coordinate formulation: the error names
/// the formulations that can run it.
#[test]
fn closed_loop_is_refused_by_joint_coordinates() {
    let text = paper_text();
    let case = Case::from_toml(&text).unwrap();
    let (mut model, _) = case.model().unwrap();
    // Close a loop: a second joint into body 3 from the root.
    let mut extra: Joint = model.joints[2].clone();
    extra.name = "loop".into();
    extra.parent = ROOT;
    extra.coords = vec![
        JointCoord::Angle(JointAngle {
            a: SlotSum::slot(0),
            b: SlotSum::slot(1),
            axis: SlotSum::slot(2),
        }),
        JointCoord::Angle(JointAngle {
            a: SlotSum::slot(0),
            b: SlotSum::slot(1),
            axis: SlotSum::slot(2),
        }),
    ];
    model.joints.push(extra);
    let e = JointCoordinates::new(model)
        .err()
        .expect("refused")
        .to_string();
    assert_mentions(
        &e,
        &["joints.loop", "closed loop", "index-1", "ggl", "index-3"],
    );
}

fn pendulum_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/double-pendulum.toml"
    ))
    .unwrap()
}

/// `[system]` input: every error names the field, the value and what is allowed.
#[test]
fn system_unknown_fields_and_wing_or_system() {
    let t = pendulum_text().replace(
        "name = \"upper\"\nmass",
        "name = \"upper\"\nmasss = 1.0\nmass",
    );
    assert_mentions(&error_of(&t), &["masss"]);
    let t = pendulum_text().replace(
        "kind = \"revolute\"\nparent = \"upper\"",
        "kind = \"revolute\"\nspring = 1.0\nparent = \"upper\"",
    );
    assert_mentions(&error_of(&t), &["spring"]);
    let t = pendulum_text().replace(
        "kind = \"revolute\"\nparent = \"upper\"",
        "kind = \"hinge\"\nparent = \"upper\"",
    );
    assert_mentions(&error_of(&t), &["hinge", "revolute"]);
    let text = pendulum_text();
    let start = text.find("[[system.bodies]]").unwrap();
    let end = text.find("[solver]").unwrap();
    let both = format!("{}\n{}", paper_text(), &text[start..end]);
    assert_mentions(
        &error_of(&both),
        &["wing / system", "both", "exactly one of [wing]"],
    );
    let neither = format!("{}{}", &text[..start], &text[end..]);
    assert_mentions(
        &error_of(&neither),
        &["wing / system / aero", "none of them", "[wing] or [system]"],
    );
    let t = pendulum_text().replace(
        "[solver]",
        "[initial]\nkind = \"released-tip-load\"\nforce = [0.0, 0.0, 1.0]\n\n[solver]",
    );
    assert_mentions(
        &error_of(&t),
        &["initial.kind", "released-tip-load", "[wing]"],
    );
}

#[test]
fn system_joint_naming_missing_body_point_or_vector() {
    let t = pendulum_text().replace("parent = \"upper\"", "parent = \"uper\"");
    assert_mentions(
        &error_of(&t),
        &["joints.elbow.parent", "uper", "upper, lower", "ground"],
    );
    let t = pendulum_text().replace("parent_point = \"tip\"", "parent_point = \"knee\"");
    assert_mentions(
        &error_of(&t),
        &["joints.elbow.parent_point", "knee", "pivot, tip"],
    );
    let t = pendulum_text().replace("parent_point = \"tip\"", "parent_point = \"pivot\"");
    assert_mentions(
        &error_of(&t),
        &["joints.elbow.parent_point", "pivot", "at the joint point"],
    );
    let t = pendulum_text().replacen("axis = \"axis\"", "axis = \"spin\"", 2);
    assert_mentions(
        &error_of(&t),
        &["joints.shoulder.axis", "spin", "unit vector", "axis"],
    );
    let t = pendulum_text().replace("child = \"lower\"", "child = \"ground\"");
    assert_mentions(
        &error_of(&t),
        &["joints.elbow.child", "ground", "only be a parent"],
    );
    let t = pendulum_text().replace("initial = [1.5707963267948966]", "initial = [1.0, 2.0]");
    assert_mentions(
        &error_of(&t),
        &["joints.shoulder.initial", "2 values", "(1)"],
    );
    let t = pendulum_text().replace("initial = [1.5707963267948966]", "stiffness = [-3.0]");
    assert_mentions(&error_of(&t), &["joints.shoulder.stiffness", "-3", ">= 0"]);
}

#[test]
fn system_bad_bodies() {
    let t = pendulum_text().replacen("mass = 1.0", "mass = -1.0", 1);
    assert_mentions(&error_of(&t), &["bodies.upper.mass", "-1", "> 0"]);
    let t = pendulum_text().replacen("mass = 1.0", "mass = 0.0", 1);
    assert_mentions(&error_of(&t), &["bodies.upper.mass", "0", "> 0"]);
    let t = pendulum_text().replacen(
        "principal_inertia = [0.08333333333333333, 0.08333333333333333, 0.001]",
        "principal_inertia = [0.08333333333333333, -0.08333333333333333, 0.001]",
        1,
    );
    assert_mentions(
        &error_of(&t),
        &["bodies.upper.inertia", "positive definite"],
    );
    let t = pendulum_text().replacen(
        "principal_inertia = [0.08333333333333333, 0.08333333333333333, 0.001]",
        "principal_inertia = [0.01, 0.01, 0.05]",
        1,
    );
    assert_mentions(
        &error_of(&t),
        &["bodies.upper.inertia", "triangle inequality"],
    );
    let t = pendulum_text().replacen(
        "principal_inertia = [0.08333333333333333, 0.08333333333333333, 0.001]",
        "inertia = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\nprincipal_inertia = [1.0, 1.0, 1.0]",
        1,
    );
    assert_mentions(
        &error_of(&t),
        &["bodies.upper.inertia", "both", "exactly one"],
    );
    let t = pendulum_text().replacen("tip = [0.0, 0.0, -1.0]", "tip = [0.0, 0.0, 0.0]", 1);
    assert_mentions(
        &error_of(&t),
        &["bodies.upper.points", "coincident", "pivot", "tip"],
    );
    let t = pendulum_text().replacen("axis = [1.0, 0.0, 0.0]", "axis = [2.0, 0.0, 0.0]", 1);
    assert_mentions(
        &error_of(&t),
        &["bodies.upper.vectors.axis", "length 2", "unit vector"],
    );
    let t = pendulum_text().replacen(
        "axis = [1.0, 0.0, 0.0]",
        "axis = [1.0, 0.0, 0.0], back = [-1.0, 0.0, 0.0]",
        1,
    );
    assert_mentions(
        &error_of(&t),
        &["bodies.upper.vectors", "parallel", "axis", "back"],
    );
    let t = pendulum_text().replacen("name = \"lower\"", "name = \"upper\"", 1);
    assert_mentions(&error_of(&t), &["system.bodies[1].name", "upper", "unique"]);
}

#[test]
fn system_bad_springs_and_loads() {
    let spring = "[[system.springs]]\nname = \"s\"\nbody_a = \"ground\"\npoint_a = \"origin\"\nbody_b = \"lower\"\npoint_b = \"tip\"\nstiffness = -5.0\n\n[solver]";
    let t = pendulum_text().replace("[solver]", spring);
    assert_mentions(&error_of(&t), &["springs.s.stiffness", "-5", ">= 0"]);
    let t = pendulum_text().replace(
        "[solver]",
        &spring.replace("\"tip\"", "\"toe\"").replace("-5.0", "5.0"),
    );
    assert_mentions(&error_of(&t), &["springs.s.point_b", "toe", "pivot, tip"]);
    let load = "[[system.loads]]\nkind = \"torque\"\nname = \"motor\"\njoint = \"elbow\"\ndof = 1\ntorque = 1.0\n\n[solver]";
    let t = pendulum_text().replace("[solver]", load);
    assert_mentions(&error_of(&t), &["loads.motor.dof", "1", "0 ..< 1"]);
    let t = pendulum_text().replace(
        "[solver]",
        &load.replace(
            "dof = 1",
            "time = { kind = \"sine\", amplitude = 1.0, frequency = -2.0 }",
        ),
    );
    assert_mentions(
        &error_of(&t),
        &["loads.motor.time.frequency", "-2", ">= 0 Hz"],
    );
    let t = pendulum_text().replace("[solver]", &load.replace("elbow", "knee"));
    assert_mentions(
        &error_of(&t),
        &["loads.motor.joint", "knee", "shoulder, elbow"],
    );
}

/// A closed loop in `[system]` asked of joint coordinates: refused with an error
/// naming the formulations that can run it.
#[test]
fn system_closed_loop_is_refused_by_joint_coordinates() {
    let extra = "[[system.joints]]\nname = \"pin\"\nkind = \"spherical\"\nparent = \"ground\"\nchild = \"lower\"\npoint = \"tip\"\n\n[solver]";
    let t = pendulum_text().replace("[solver]", extra);
    let case = Case::from_toml(&t).unwrap();
    let (model, _) = case.model().unwrap();
    let e = JointCoordinates::new(model)
        .err()
        .expect("refused")
        .to_string();
    assert_mentions(
        &e,
        &["joints.pin", "closed loop", "index-1", "ggl", "index-3"],
    );
}

/// The formulation kinds parse under the names docs/cases.md gives (`index-1`,
/// `index-3`) and the unhyphenated ones; a wrong kind lists what is allowed.
#[test]
fn formulation_kinds_parse_as_documented() {
    use wingdyn::formulation::FormulationKind;
    for (kind, expect) in [
        ("index-1", "index-1"),
        ("index1", "index-1"),
        ("index-3", "index-3"),
        ("index3", "index-3"),
        ("ggl", "ggl"),
        ("joint-coordinates", "joint-coordinates"),
    ] {
        let t = paper_text().replace(
            "formulation = { kind = \"joint-coordinates\" }",
            &format!("formulation = {{ kind = \"{kind}\" }}"),
        );
        let case = Case::from_toml(&t).unwrap_or_else(|e| panic!("{kind}: {e}"));
        assert_eq!(case.solver.formulation.name(), expect);
        if kind == "index-1" {
            assert!(matches!(
                case.solver.formulation,
                FormulationKind::Index1 {
                    projection: true,
                    ..
                }
            ));
        }
    }
    let t = paper_text().replace(
        "formulation = { kind = \"joint-coordinates\" }",
        "formulation = { kind = \"index-2\" }",
    );
    assert_mentions(&error_of(&t), &["index-2", "index-1", "index-3"]);
}

fn cart_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/driven-cart-pendulum.toml"
    ))
    .unwrap()
}

/// `[[system.drives]]`: the body, point, components and signals are checked when the
/// model is built; a drive on a coordinate the joints cannot move (or one set twice)
/// when the run starts, naming the drive's component.
#[test]
fn system_bad_drives() {
    let drive = "body = \"cart\"\npoint = \"center\"\nx = { kind = \"sine\", amplitude = 0.2, omega = 6.283185307179586 }";
    let with = |new: &str| cart_text().replace(drive, new);
    assert_mentions(
        &error_of(&with(
            "body = \"ground\"\npoint = \"origin\"\nx = { kind = \"zero\" }",
        )),
        &["drives.shaker.body", "ground", "[motion]"],
    );
    assert_mentions(
        &error_of(&with("body = \"cart\"\npoint = \"center\"")),
        &["drives.shaker", "no component", "x, y, z"],
    );
    assert_mentions(
        &error_of(&with(
            "body = \"cart\"\npoint = \"top\"\nx = { kind = \"zero\" }",
        )),
        &["drives.shaker.point", "\"top\"", "center"],
    );
    assert_mentions(
        &error_of(&with(
            "body = \"wheel\"\npoint = \"center\"\nx = { kind = \"zero\" }",
        )),
        &["drives.shaker.body", "\"wheel\"", "cart, bob"],
    );
    assert_mentions(
        &error_of(&with(
            "body = \"cart\"\npoint = \"center\"\nx = { kind = \"sine\", amplitude = 0.2, omega = -1.0 }",
        )),
        &["drives.shaker.x", "omega"],
    );
    assert_mentions(
        &error_of(&with(
            "body = \"cart\"\npoint = \"center\"\nx = { kind = \"table\", t = [0.0, 2.0, 1.0], s = [0.0, 0.1, 0.2] }",
        )),
        &["drives.shaker.x", "increasing"],
    );
    assert_mentions(
        &error_of(&with(
            "body = \"cart\"\npoint = \"center\"\nx = { kind = \"zero\" }\nspeed = 3.0",
        )),
        &["speed"],
    );
    let twice = cart_text().replace(
        "[solver]",
        "[[system.drives]]\nname = \"shaker\"\nbody = \"bob\"\npoint = \"tip\"\nz = { kind = \"zero\" }\n\n[solver]",
    );
    assert_mentions(&error_of(&twice), &["system.drives[1].name", "unique"]);
    // The rail runs along x: the cart's z is not free, and x set twice is redundant.
    for (new, field) in [
        ("z = { kind = \"zero\" }", "drives.again.z"),
        ("x = { kind = \"zero\" }", "drives."),
    ] {
        let t = cart_text().replace(
            "[solver]",
            &format!(
                "[[system.drives]]\nname = \"again\"\nbody = \"cart\"\npoint = \"center\"\n{new}\n\n[solver]"
            ),
        );
        let case = Case::from_toml(&t).expect("parses");
        let err = wingdyn::run::run_case(&case, &mut Vec::<wingdyn::run::Record>::new())
            .err()
            .map(|e| e.to_string())
            .unwrap_or_else(|| panic!("accepted {new}"));
        assert_mentions(&err, &[field, "cannot move", "each set once"]);
    }
}

/// Generalized-alpha needs a step in a structural case (a coupled one takes the aero
/// step) or both tolerances of an adaptive step, and a spectral radius in [0, 1].
#[test]
fn generalized_alpha_options() {
    let t = paper_text().replace(
        "backend = { kind = \"dopri5\", rtol = 1e-8, atol = 1e-10 }",
        "backend = { kind = \"generalized-alpha\" }",
    );
    assert_mentions(&error_of(&t), &["solver.backend.dt", "absent", "aero step"]);
    let t = paper_text().replace(
        "backend = { kind = \"dopri5\", rtol = 1e-8, atol = 1e-10 }",
        "backend = { kind = \"generalized-alpha\", dt = 1e-3, rho_inf = 1.5 }",
    );
    assert_mentions(
        &error_of(&t),
        &["solver.backend.rho_inf", "1.5", "0 <= rho_inf <= 1"],
    );
    // The adaptive step takes both tolerances, with the rules of the other backends.
    let t = paper_text().replace(
        "backend = { kind = \"dopri5\", rtol = 1e-8, atol = 1e-10 }",
        "backend = { kind = \"generalized-alpha\", dt = 1e-3, rtol = 1e-6 }",
    );
    assert_mentions(
        &error_of(&t),
        &["solver.backend.atol", "absent", "rtol is given"],
    );
    let t = paper_text().replace(
        "backend = { kind = \"dopri5\", rtol = 1e-8, atol = 1e-10 }",
        "backend = { kind = \"generalized-alpha\", rtol = 0.0, atol = 1e-9 }",
    );
    assert_mentions(&error_of(&t), &["solver.backend.rtol", ">= 2.2e-14"]);
    // The velocity projection is for the index-3 DAE (the paper wing runs on joint
    // coordinates, whose natural coordinates meet the constraints identically).
    let t = paper_text().replace(
        "backend = { kind = \"dopri5\", rtol = 1e-8, atol = 1e-10 }",
        "backend = { kind = \"generalized-alpha\", dt = 1e-3, project_velocities = true }",
    );
    assert_mentions(
        &error_of(&t),
        &[
            "solver.backend.project_velocities",
            "joint-coordinates",
            "index-3",
        ],
    );
}

/// ALI3-P takes the index-3 formulation, a step in a structural case and a penalty
/// weight in its documented range.
#[test]
fn ali3p_options() {
    let with = |backend: &str, formulation: &str| {
        paper_text()
            .replace(
                "backend = { kind = \"dopri5\", rtol = 1e-8, atol = 1e-10 }",
                backend,
            )
            .replace(
                "formulation = { kind = \"joint-coordinates\" }",
                formulation,
            )
    };
    let index3 = "formulation = { kind = \"index-3\" }";
    let t = with(
        "backend = { kind = \"ali3p\", dt = 1e-3 }",
        "formulation = { kind = \"joint-coordinates\" }",
    );
    assert_mentions(
        &error_of(&t),
        &["solver.backend.kind", "joint-coordinates", "index-3"],
    );
    let t = with("backend = { kind = \"ali3p\" }", index3);
    assert_mentions(&error_of(&t), &["solver.backend.dt", "absent", "aero step"]);
    let t = with(
        "backend = { kind = \"ali3p\", dt = 1e-3, penalty = 1e7 }",
        index3,
    );
    assert_mentions(
        &error_of(&t),
        &["solver.backend.penalty", "10000000", "1e1 ..= 1e4"],
    );
}

/// Sizes and counts are bounded before anything is allocated: records, bodies,
/// panels, aero steps and spin-up steps beyond the documented limits, and a tip load
/// that is not finite, are refused with the field, the value and the limit (never a
/// capacity overflow, an allocation abort or a load silently dropped).
#[test]
fn sizes_counts_and_non_finite_loads_are_refused_up_front() {
    let read = |n: &str| {
        std::fs::read_to_string(format!("{}/cases/{n}.toml", env!("CARGO_MANIFEST_DIR")))
            .expect("bundled")
    };
    let plan_error = |text: &str| match Case::from_toml(text) {
        Err(e) => e.to_string(),
        Ok(c) => wingdyn::case::Plan::from_case(&c)
            .err()
            .map(|e| e.to_string())
            .expect("refused"),
    };
    let cantilever = read("cantilever");
    let section = read("typical-section");
    let goland = read("goland-wing");
    let cases: Vec<(String, &[&str])> = vec![
        (
            cantilever.replace("t_end = 2.0", "t_end = 1e300"),
            &[
                "solver.t_end / solver.output_dt",
                "1e300 s",
                "at most 1e7 records",
            ],
        ),
        (
            cantilever.replace("bodies = 24", "bodies = 100000"),
            &["wing.bodies", "100000", "1 ..= 500"],
        ),
        (
            cantilever.replace("force = [0.0, 0.0, 1000.0]", "force = [0.0, 0.0, nan]"),
            &["initial.force[2]", "NaN", "finite"],
        ),
        (
            section.replace("nc = 8", "nc = 4611686018427387904"),
            &["surface.nc x surface.ns", "at most 10000 panels"],
        ),
        (
            section.replace("\ndt = 0.0025", "\ndt = 1e-300"),
            &[
                "solver.t_end",
                "aero steps of 1e-300 s",
                "at most 1e6 aero steps",
            ],
        ),
        (
            goland.replace("spin_up = 20", "spin_up = 100000000"),
            &["coupling.spin_up", "100000000", "0 ..= 1e6"],
        ),
    ];
    for (text, words) in cases {
        let e = plan_error(&text);
        for w in words {
            assert_mentions(&e, &[w]);
        }
    }
}

/// A field under a kind that has no place for it (a unit kind such as `ggl`,
/// `static` or `fixed` takes none) is refused by name instead of dropped.
#[test]
fn fields_a_kind_does_not_take_are_refused() {
    let cantilever = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/cantilever.toml"
    ))
    .unwrap();
    for (text, field) in [
        (
            cantilever.replace(
                "formulation = { kind = \"joint-coordinates\" }",
                "formulation = { kind = \"ggl\", tolerance = 1e-3 }",
            ),
            "solver.formulation.tolerance",
        ),
        (
            cantilever.replace("kind = \"released-tip-load\"", "kind = \"static\""),
            "initial.force",
        ),
        (
            format!("{cantilever}\n[motion]\nkind = \"fixed\"\namplitude = 0.1\n"),
            "motion.amplitude",
        ),
    ] {
        let e = match wingdyn::case::CaseFile::parse(&text) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("{field} accepted"),
        };
        assert_mentions(&e, &[field, "would be ignored"]);
    }
}

/// A case whose estimated memory (the lattice's influence matrices and the wake at
/// full length, docs/cases.md) exceeds what the machine has available is refused
/// before anything is allocated, naming the run length (the wake dominates here) and
/// the figures. 5000 spanwise panels over 1e6 steps need about 1.9 TB: more than any
/// machine this runs on.
#[test]
fn a_case_larger_than_the_machines_memory_is_refused_naming_the_field() {
    let plan_error = |text: &str| {
        let file = wingdyn::case::CaseFile::parse(text).expect("parses");
        wingdyn::case::Plan::build(file, text, "big")
            .err()
            .map(|e| e.to_string())
            .expect("refused")
    };
    let aero = "[aero.surface]\nspan = 4.0\nnc = 1\nns = 5000\n[aero.time]\nsteps = 1000000\n";
    assert_mentions(
        &plan_error(aero),
        &[
            "aero.time.steps",
            "1000000 aero steps of wake",
            "MB",
            "available",
            "max_rows",
        ],
    );
    let coupled = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/paper-wing-heave-ground.toml"
    ))
    .unwrap()
    .replace("ns = 12", "ns = 2500")
    .replace("radius = 0.05", "radius = 0.005")
    .replace("t_end = 4.0", "t_end = 25000.0");
    assert_mentions(
        &plan_error(&coupled),
        &["solver.t_end", "aero steps of wake", "MB"],
    );
}
