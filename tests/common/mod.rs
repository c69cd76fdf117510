//! Models and helpers shared by several test files (each uses some of them).
#![allow(dead_code)]

/// A tree with one joint of every kind (springs on all but the weld), plus a point
/// spring and a loop-free chain:
/// ground -revolute- a -universal- b -spherical- c -prismatic- d -weld- e.
pub fn every_joint(solver: &str) -> String {
    let body = |name: &str, x: f64| {
        format!(
            r#"
[[system.bodies]]
name = "{name}"
mass = {m}
cg = [{cx}, 0.1, -0.2]
inertia = [[0.3, 0.01, 0.02], [0.01, 0.25, -0.03], [0.02, -0.03, 0.2]]
points = {{ p = [{x}, 0.0, 0.0], q = [{x1}, 0.05, -0.1] }}
vectors = {{ ex = [1.0, 0.0, 0.0], ey = [0.0, 1.0, 0.0] }}
"#,
            m = 1.0 + x,
            cx = x + 0.4,
            x1 = x + 1.0
        )
    };
    let joint = |name: &str, kind: &str, parent: &str, child: &str, extra: &str| {
        format!(
            r#"
[[system.joints]]
name = "{name}"
kind = "{kind}"
parent = "{parent}"
child = "{child}"
point = "p"
{extra}
"#
        )
    };
    let mut s = String::from("name = \"every-joint\"\ngravity = [0.0, 0.0, -9.81]\n");
    for (i, n) in ["a", "b", "c", "d", "e"].iter().enumerate() {
        s += &body(n, i as f64);
    }
    s += &joint(
        "J1",
        "revolute",
        "ground",
        "a",
        "axis = \"ey\"\nstiffness = [30.0]\ndamping = [0.5]\nrest = [0.1]",
    );
    s += &joint(
        "J2",
        "universal",
        "a",
        "b",
        "parent_axis = \"ex\"\naxis = \"ey\"\nstiffness = [20.0, 10.0]\ndamping = [0.1, 0.2]",
    );
    s += &joint(
        "J3",
        "spherical",
        "b",
        "c",
        "stiffness = [8.0, 6.0, 4.0]\ndamping = [0.05, 0.04, 0.03]\nrest = [0.1, 0.0, -0.1]",
    );
    s += &joint(
        "J4",
        "prismatic",
        "c",
        "d",
        "axis = \"ex\"\nstiffness = [50.0]\ndamping = [0.3]",
    );
    s += &joint("J5", "weld", "d", "e", "");
    s += r#"
[[system.springs]]
name = "s"
body_a = "ground"
point_a = "origin"
body_b = "e"
point_b = "q"
stiffness = 40.0
damping = 0.2
rest_length = 3.0
"#;
    s + solver
}

/// Growth rate (1/s) and frequency (Hz) of every mode the matrix pencil of
/// `wingdyn identify` finds (of order `order`, or its own choice) in the first `modes` modal amplitudes
/// of a run of `case`, after the first `skip` fraction of its records.
pub fn modal_poles(
    case: &wingdyn::case::Case,
    modes: usize,
    skip: f64,
    order: Option<usize>,
) -> Vec<(f64, f64)> {
    use wingdyn::analysis::identify::{identify, IdentifyOptions};
    use wingdyn::formulation::modes::{modes as modes_of, ModalProjection};
    let mut records: Vec<wingdyn::run::Record> = Vec::new();
    wingdyn::run::run_case(case, &mut records).expect("coupled run");
    let (model, _) = case.model().expect("model");
    let mut jc = wingdyn::formulation::JointCoordinates::new(model).expect("open chain");
    let m = modes_of(&mut jc, modes).expect("modes");
    let proj = ModalProjection::new(&mut jc, &m);
    let keep = &records[(records.len() as f64 * skip) as usize..];
    let eta: Vec<Vec<f64>> = keep.iter().map(|r| proj.amplitudes(&r.angles)).collect();
    let channels: Vec<Vec<f64>> = (0..modes)
        .map(|j| eta.iter().map(|e| e[j]).collect())
        .collect();
    let opts = IdentifyOptions {
        order,
        ..IdentifyOptions::default()
    };
    let id = identify(&channels, keep[1].t - keep[0].t, &opts).expect("identified");
    id.modes
        .iter()
        .map(|m| (m.growth_rate, m.frequency_hz))
        .collect()
}
