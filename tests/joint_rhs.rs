//! The joint-coordinate right-hand side assembled body by body (rigid-body inertias,
//! Newton-Euler bias terms, wrenches carried down the tree) against the dense
//! reference `R^T M R`, `R^T (Q - M (R' theta' + s'))` at random states.
//!
//! Reference: `JointCoordinates::reduced` / `rhs_reference`, the natural-coordinate
//! path (dense `R`, the constant mass matrix `M`, `Q` from `Model::forces`). Both are
//! exact expressions of the same quantities, so they differ by rounding only: each
//! entry is a sum of about 100 products (57 coordinates x 2 in `R^T M R`, the slots of
//! a subtree in `R^T Q`) of terms up to the largest entry in size, which bounds the
//! difference by about 100 x 1.1e-16 = 1e-14 of the largest entry; the Cholesky solve
//! of the 10 x 10 system multiplies that by at most its condition number in the
//! direction of the error. 1e-12 of the largest entry (and of the largest
//! acceleration) leaves room for both.
use wingdyn::case::Case;
use wingdyn::formulation::JointCoordinates;
use wingdyn::model::Model;
use wingdyn_solver::Problem;

mod common;

fn model_of(name: &str) -> Model {
    let path = format!("{}/cases/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let case = Case::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
    case.model().unwrap_or_else(|e| panic!("{name}: {e}")).0
}

/// A small deterministic generator (xorshift64*), values in [-1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        2.0 * (u as f64 / (1u64 << 53) as f64) - 1.0
    }
}

fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0, |a, b| a.max(b.abs()))
}

/// Largest relative differences (mass matrix, generalized force, acceleration) over
/// `states` random states at each of `times`, with random external forces on every
/// coordinate (air loads as the coupling sets them: they reach point and vector
/// slots alike).
fn agreement(mut model: Model, angle: f64, rate: f64, times: &[f64], states: usize) -> [f64; 3] {
    let d = model.ndof();
    let n = model.nq();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let scale = model.bodies.iter().map(|b| b.mass).fold(0.0, f64::max) * 10.0;
    model.external = (0..n).map(|_| scale * rng.next()).collect();
    let mut jc = JointCoordinates::new(model).expect("open tree");
    assert!(jc.is_bodywise(), "no body-by-body path");
    let mut worst = [0.0f64; 3];
    for &t in times {
        for _ in 0..states {
            let y: Vec<f64> = (0..2 * d)
                .map(|i| if i < d { angle } else { rate } * rng.next())
                .collect();
            let (th, thd) = y.split_at(d);
            let (m_ref, g_ref) = jc.reduced(th, thd, t);
            let (m_fast, g_fast) = jc.reduced_bodywise(th, thd, t).expect("fast path");
            let m_scale = max_abs(
                (0..d)
                    .flat_map(|i| (0..d).map(move |j| (i, j)))
                    .map(|(i, j)| m_ref[(i, j)]),
            );
            let dm = max_abs(
                (0..d)
                    .flat_map(|i| (0..d).map(move |j| (i, j)))
                    .map(|(i, j)| m_fast[(i, j)] - m_ref[(i, j)]),
            );
            let dg = max_abs(g_fast.iter().zip(&g_ref).map(|(a, b)| a - b));
            let mut f_ref = vec![0.0; 2 * d];
            let mut f_fast = vec![0.0; 2 * d];
            jc.rhs_reference(t, &y, &mut f_ref).expect("reference rhs");
            jc.rhs(t, &y, &mut f_fast).expect("fast rhs");
            assert_eq!(f_fast[..d], f_ref[..d]);
            let df = max_abs(f_fast.iter().zip(&f_ref).map(|(a, b)| a - b));
            worst[0] = worst[0].max(dm / m_scale);
            worst[1] = worst[1].max(dg / max_abs(g_ref.iter().copied()));
            worst[2] = worst[2].max(df / max_abs(f_ref[d..].iter().copied()));
        }
    }
    worst
}

/// `springs`: how many joint spring-dampers the fast path applies in joint
/// coordinates (all of them in these models).
fn check(name: &str, model: Model, springs: usize, angle: f64, rate: f64, times: &[f64]) {
    let jc = JointCoordinates::new(model.clone()).expect("open tree");
    assert_eq!(
        jc.joint_space_springs(),
        springs,
        "{name}: joint-space springs"
    );
    let [dm, dg, df] = agreement(model, angle, rate, times, 20);
    println!(
        "{name}: R^T M R {dm:.1e}, g {dg:.1e}, theta'' {df:.1e} (relative to the largest entry)"
    );
    assert!(dm < 1e-12, "{name}: mass matrix {dm:e}");
    assert!(dg < 1e-12, "{name}: generalized force {dg:e}");
    assert!(df < 1e-12, "{name}: acceleration {df:e}");
}

#[test]
fn paper_wing() {
    check(
        "paper-wing",
        model_of("paper-wing.toml"),
        10,
        0.3,
        3.0,
        &[0.0, 0.37],
    );
}

/// The fuselage heaves, `z = 2.7 m + 0.1 m cos(2 pi t)`: at t = 0.1 s, 0.37 s and
/// 0.6 s its acceleration (about 3.2, -2.7 and 3.2 m/s^2) and velocity are nonzero.
#[test]
fn paper_wing_heave() {
    let model = model_of("paper-wing-heave-ground.toml");
    let pose = model.root_pose(0.37);
    let (v, a) = (pose.v.z, pose.a.z);
    assert!(v.abs() > 0.1 && a.abs() > 1.0, "heave {v} m/s, {a} m/s^2");
    check(
        "paper-wing-heave-ground",
        model,
        10,
        0.3,
        3.0,
        &[0.1, 0.37, 0.6],
    );
}

/// The wing on a fuselage that pitches, rolls and yaws about an offset centre while it
/// translates (`[motion] kind = "rigid"`): the root's angular velocity and
/// acceleration enter the recursion.
#[test]
fn paper_wing_rigid_root_motion() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/paper-wing.toml"
    ))
    .expect("case")
    .replace(
        "[initial]",
        "[motion]\nkind = \"rigid\"\ncenter = [1.0, 0.5, 2.7]\n\
         x = { kind = \"sine\", amplitude = 0.2, omega = 3.0 }\n\
         z = { kind = \"sine\", amplitude = 0.1, omega = 6.0 }\n\
         roll = { kind = \"sine\", amplitude = 0.05, omega = 2.0 }\n\
         pitch = { kind = \"sine\", amplitude = 0.1, omega = 5.0, phase = 0.3 }\n\
         yaw = { kind = \"ramp\", rate = 0.2 }\n\n[initial]",
    );
    let case = wingdyn::case::Case::from_toml(&text).expect("rigid-motion case");
    let model = case.model().expect("model").0;
    let pose = model.root_pose(0.37);
    assert!(pose.w.norm() > 0.1 && pose.alpha.norm() > 0.5);
    check("paper-wing-rigid-root", model, 10, 0.3, 3.0, &[0.1, 0.37]);
}

#[test]
fn double_pendulum() {
    check(
        "double-pendulum",
        model_of("double-pendulum.toml"),
        0,
        3.0,
        5.0,
        &[0.0, 0.5],
    );
}

/// Away from the Cardan singularity (theta2 = +-90 deg): angles up to 1 rad.
#[test]
fn spherical_pendulum() {
    check(
        "spherical-pendulum",
        model_of("spherical-pendulum.toml"),
        0,
        1.0,
        5.0,
        &[0.0, 0.5],
    );
}

/// The prismatic joint, with the step load switched on at 0.5 s (t = 0.7 s).
#[test]
fn slider_spring() {
    check(
        "slider-spring",
        model_of("slider-spring.toml"),
        0,
        0.3,
        2.0,
        &[0.0, 0.7],
    );
}

/// A tree with one joint of every kind (revolute, universal, spherical, prismatic,
/// weld; `tests/common`), full inertia tensors, damped joint springs with a rest
/// angle on the revolute, universal, spherical (its three Cardan angles) and
/// prismatic joints, a point-to-point spring-damper to the ground.
#[test]
fn every_joint_kind() {
    let text = common::every_joint(
        r#"
[solver]
formulation = { kind = "joint-coordinates" }
backend = { kind = "dopri5", rtol = 1e-9, atol = 1e-11 }
t_end = 1.0
output_dt = 0.01
"#,
    );
    let case = Case::from_toml(&text).expect("every-joint case");
    let model = case.model().expect("every-joint model").0;
    check("every-joint", model, 7, 0.5, 2.0, &[0.0]);
}
