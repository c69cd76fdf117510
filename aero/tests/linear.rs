//! The linearized UVLM against the time-marching UVLM it is built from: small
//! prescribed motions, the steady limit, its transfer function and its speed scaling.
mod common;

use faer::c64;
use wingdyn_aero::{build_mesh, AeroConfig, GroundConfig, LinearUvlm, UvlmSolver, WakeConfig};

const ROWS: usize = 40;

/// A node displacement shape of the mesh nodes.
type ShapeOf<'a> = &'a dyn Fn(&[[f64; 3]]) -> Vec<[f64; 3]>;

/// AR 4 flat wing, 4 x 8, chord 1 m, U = 10 m/s, dt = c / (nc U), a prescribed wake
/// of 40 rows (10 chords), optionally at height h (root pitch axis) above the ground.
fn wing(alpha_deg: f64, ground: Option<f64>) -> AeroConfig {
    let mut cfg = common::rect(4.0, 4, 8, alpha_deg);
    cfg.wake = WakeConfig::Prescribed {
        max_rows: Some(ROWS),
        shed_fraction: 0.25,
    };
    cfg.ground = ground.map(|height| GroundConfig { height });
    cfg
}

fn heave(n: usize) -> Vec<[f64; 3]> {
    vec![[0.0, 0.0, 1.0]; n]
}

/// Nose-up rotation about the spanwise line through (0.25 m, z0).
fn pitch(nodes: &[[f64; 3]], z0: f64) -> Vec<[f64; 3]> {
    nodes
        .iter()
        .map(|p| [p[2] - z0, 0.0, -(p[0] - 0.25)])
        .collect()
}

fn rotated(nodes: &[[f64; 3]], z0: f64, angle: f64) -> Vec<[f64; 3]> {
    let (s, c) = angle.sin_cos();
    nodes
        .iter()
        .map(|p| {
            let (x, z) = (p[0] - 0.25, p[2] - z0);
            [0.25 + c * x + s * z, p[1], z0 - s * x + c * z]
        })
        .collect()
}

/// Largest deviation of the linear model's node z forces from the time marching's
/// over a harmonic motion of amplitude `amp` (m, or rad) of `shape` at reduced
/// frequency 0.3, started from the steady reference after ROWS steps at rest;
/// relative to the largest z force deviation.
fn harmonic_mismatch(cfg: &AeroConfig, shape_of: ShapeOf, amp: f64) -> f64 {
    let (full, linear) = harmonic_responses(cfg, shape_of, amp);
    relative_gap(&full, &linear)
}

/// As [`harmonic_mismatch`], against the odd part of the time marching's response,
/// (F(amp) - F(-amp)) / 2: the even (second-order) terms cancel, leaving the first
/// order and the third.
fn odd_part_mismatch(cfg: &AeroConfig, shape_of: ShapeOf, amp: f64) -> f64 {
    let (plus, linear) = harmonic_responses(cfg, shape_of, amp);
    let (minus, _) = harmonic_responses(cfg, shape_of, -amp);
    let odd: Vec<Vec<f64>> = plus
        .iter()
        .zip(&minus)
        .map(|(p, m)| p.iter().zip(m).map(|(a, b)| 0.5 * (a - b)).collect())
        .collect();
    relative_gap(&odd, &linear)
}

fn relative_gap(full: &[Vec<f64>], linear: &[Vec<f64>]) -> f64 {
    let (mut worst, mut largest) = (0.0f64, 0.0f64);
    for (f, l) in full.iter().zip(linear) {
        for (a, b) in f.iter().zip(l) {
            worst = worst.max((a - b).abs());
            largest = largest.max(a.abs());
        }
    }
    worst / largest
}

/// Node z force deviations per step, by the time marching and by the linear model.
type Responses = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// The node z force deviations from the reference, per step, of the time marching
/// and of the linear model, over the harmonic motion of [`harmonic_mismatch`].
fn harmonic_responses(cfg: &AeroConfig, shape_of: ShapeOf, amp: f64) -> Responses {
    let mesh = build_mesh(cfg).unwrap();
    let mut solver = UvlmSolver::from_config(cfg).unwrap();
    let shape = shape_of(&mesh.nodes);
    let lin = solver
        .linearize(&mesh.nodes, std::slice::from_ref(&shape), ROWS)
        .unwrap();
    let dt = solver.dt();
    let still = vec![[0.0; 3]; mesh.nodes.len()];
    let mut reference = Vec::new();
    for n in 0..ROWS {
        reference = solver
            .step(n as f64 * dt, &mesh.nodes, &still)
            .unwrap()
            .node_forces;
    }
    let omega = 2.0 * 0.3 * cfg.flow.speed; // k = omega c / (2 U), c = 1 m
    let mut x = lin.rest();
    let (mut full_z, mut lin_z) = (Vec::new(), Vec::new());
    for n in 0..120 {
        let tau = n as f64 * dt;
        let (a, ad) = (amp * (omega * tau).sin(), amp * omega * (omega * tau).cos());
        let nodes: Vec<[f64; 3]> = mesh
            .nodes
            .iter()
            .zip(&shape)
            .map(|(p, s)| [p[0] + a * s[0], p[1] + a * s[1], p[2] + a * s[2]])
            .collect();
        let vel: Vec<[f64; 3]> = shape
            .iter()
            .map(|s| [ad * s[0], ad * s[1], ad * s[2]])
            .collect();
        let full = solver.step((ROWS + n) as f64 * dt, &nodes, &vel).unwrap();
        let linear = lin.node_forces(&lin.step(&mut x, &[a, ad]));
        full_z.push(
            full.node_forces
                .iter()
                .zip(&reference)
                .map(|(f, r)| f[2] - r[2])
                .collect(),
        );
        lin_z.push(linear.iter().map(|l| l[2]).collect());
    }
    (full_z, lin_z)
}

#[test]
fn small_motions_follow_the_time_marching_in_free_air() {
    // About a reference without lift the flat wing's z forces are odd in the motion
    // in free air, so the linear model's error is of third order: 1e-4 c of heave
    // or 1e-4 rad of pitch leave it below 1e-6 of the response (the target).
    let cfg = wing(0.0, None);
    let heave_err = harmonic_mismatch(&cfg, &|n| heave(n.len()), 1e-4);
    let pitch_err = harmonic_mismatch(&cfg, &|n| pitch(n, 0.0), 1e-4);
    eprintln!("free air: heave {heave_err:.2e}, pitch {pitch_err:.2e}");
    assert!(heave_err < 1e-6, "heave: {heave_err:e}");
    assert!(pitch_err < 1e-6, "pitch: {pitch_err:e}");
}

#[test]
fn small_motions_follow_the_time_marching_near_the_ground() {
    // Near the ground (h/c = 0.5) lift is not odd in heave (the wing nearer the
    // ground lifts more), so the mismatch is of second order: proportional to the
    // amplitude, which shows the model exact to first order; 1e-4 c leaves it below
    // 1e-4 of the response, and halving the amplitude halves it (within 10 %).
    let cfg = wing(0.0, Some(0.5));
    let e1 = harmonic_mismatch(&cfg, &|n| heave(n.len()), 1e-4);
    let e2 = harmonic_mismatch(&cfg, &|n| heave(n.len()), 0.5e-4);
    eprintln!("h/c 0.5: heave {e1:.2e} (half amplitude {e2:.2e})");
    assert!(e1 < 1e-4, "heave near the ground: {e1:e}");
    let ratio = e1 / e2;
    assert!(
        (ratio - 2.0).abs() < 0.2,
        "error ratio {ratio} for half the amplitude"
    );
    let p = harmonic_mismatch(&cfg, &|n| pitch(n, 0.5), 1e-4);
    eprintln!("h/c 0.5: pitch {p:.2e}");
    assert!(p < 1e-4, "pitch near the ground: {p:e}");
}

#[test]
fn small_motions_follow_the_first_order_of_the_time_marching_near_the_ground() {
    // The odd part of the time marching's response to +-1e-4 c (or rad) near the
    // ground (h/c = 0.5) is its first-order response plus third-order terms: the
    // linear model equals it to 1e-6 of the response (the target), which the
    // whole response, carrying the physics' second order, cannot show.
    let cfg = wing(0.0, Some(0.5));
    let h = odd_part_mismatch(&cfg, &|n| heave(n.len()), 1e-4);
    let p = odd_part_mismatch(&cfg, &|n| pitch(n, 0.5), 1e-4);
    eprintln!("h/c 0.5, odd part: heave {h:.2e}, pitch {p:.2e}");
    assert!(h < 1e-6, "heave: {h:e}");
    assert!(p < 1e-6, "pitch: {p:e}");
}

/// Lift per radian of incidence: by the linear model's steady response (z = 1) and
/// by central differences of the steady references at +-1e-4 rad (each the discrete
/// steady state of the time marching).
fn lift_slopes(ground: Option<f64>) -> (f64, f64) {
    let cfg = wing(0.0, ground);
    let mesh = build_mesh(&cfg).unwrap();
    let solver = UvlmSolver::from_config(&cfg).unwrap();
    let z0 = ground.unwrap_or(0.0);
    let shapes = [heave(mesh.nodes.len()), pitch(&mesh.nodes, z0)];
    let lin = solver.linearize(&mesh.nodes, &shapes, ROWS).unwrap();
    let h = lin
        .project(&shapes)
        .transfer(c64::new(1.0, 0.0), lin.speed, lin.density);
    let linear = h[(0, 1)].re;
    let lift = |a: f64| -> f64 {
        let m = solver
            .linearize(&rotated(&mesh.nodes, z0, a), &[], ROWS)
            .unwrap();
        m.forces0.iter().skip(2).step_by(3).sum()
    };
    let d = 1e-4;
    (linear, (lift(d) - lift(-d)) / (2.0 * d))
}

#[test]
fn steady_lift_slope_and_ground_ratio_equal_the_nonlinear_ones() {
    // Central differences over +-1e-4 rad carry a relative error of order 1e-8 (the
    // slope's change over the interval), so 1e-6 tests the construction.
    let (lin_free, nl_free) = lift_slopes(None);
    let (lin_gnd, nl_gnd) = lift_slopes(Some(0.5));
    let q_s = 0.5 * 1.225 * 100.0 * 4.0;
    assert!(
        (lin_free / nl_free - 1.0).abs() < 1e-6,
        "{lin_free} vs {nl_free}"
    );
    assert!(
        (lin_gnd / nl_gnd - 1.0).abs() < 1e-6,
        "{lin_gnd} vs {nl_gnd}"
    );
    let ratio = (lin_gnd / lin_free) / (nl_gnd / nl_free);
    assert!((ratio - 1.0).abs() < 1e-6, "ground-effect ratio {ratio}");
    // And they are the wing's: Helmbold's CL_alpha = 2 pi A / (2 + sqrt(A^2 + 4)) =
    // 3.885 for A = 4 (the steady tests hold the VLM to it); 3 % allows for the
    // 40-row wake and the 4 x 8 lattice.
    let cla = lin_free / q_s;
    let helmbold = 2.0 * std::f64::consts::PI * 4.0 / (2.0 + 20.0f64.sqrt());
    assert!(
        (cla / helmbold - 1.0).abs() < 0.03,
        "CL_alpha {cla} vs {helmbold}"
    );
    assert!(lin_gnd > 1.1 * lin_free);
}

#[test]
fn the_reference_is_where_the_time_marching_settles() {
    // At 3 deg the time marching at rest with the 40-row wake settles on the
    // reference's lift; 400 steps let the starting vortex leave the truncated wake.
    let cfg = wing(3.0, Some(0.75));
    let mesh = build_mesh(&cfg).unwrap();
    let mut solver = UvlmSolver::from_config(&cfg).unwrap();
    let lin = solver.linearize(&mesh.nodes, &[], ROWS).unwrap();
    let still = vec![[0.0; 3]; mesh.nodes.len()];
    let mut lift = 0.0;
    for n in 0..400 {
        lift = solver
            .step(n as f64 * solver.dt(), &mesh.nodes, &still)
            .unwrap()
            .lift;
    }
    let reference: f64 = lin.forces0.iter().skip(2).step_by(3).sum();
    assert!(
        (lift / reference - 1.0).abs() < 1e-9,
        "{lift} vs {reference}"
    );
}

/// The linear model's time response to u_n = Re(u z^n), from rest, for |z| > 1 (the
/// forced response outgrows the model's decaying transients), against H(z) u z^n.
#[test]
fn transfer_function_is_the_time_response_to_z_to_the_n() {
    let cfg = wing(4.0, Some(0.6));
    let mesh = build_mesh(&cfg).unwrap();
    let solver = UvlmSolver::from_config(&cfg).unwrap();
    let shapes = [heave(mesh.nodes.len()), pitch(&mesh.nodes, 0.6)];
    let lin = solver.linearize(&mesh.nodes, &shapes, ROWS).unwrap();
    let proj = lin.panel_projection(&shapes);
    let z = c64::from_polar(1.08, 0.4);
    let u = [
        c64::new(0.3, 0.1),
        c64::new(-0.2, 0.5),
        c64::new(1.0, 0.0),
        c64::new(0.0, 0.7),
    ];
    let (mut xr, mut xi) = (lin.rest(), lin.rest());
    let steps = 400;
    let mut zn = c64::new(1.0, 0.0);
    let mut q = [c64::new(0.0, 0.0); 2];
    for _ in 0..steps {
        let un: Vec<c64> = u.iter().map(|v| v * zn).collect();
        let fr = lin.step(&mut xr, &un.iter().map(|v| v.re).collect::<Vec<_>>());
        let fi = lin.step(&mut xi, &un.iter().map(|v| v.im).collect::<Vec<_>>());
        for k in 0..2 {
            q[k] = (0..fr.len())
                .map(|i| c64::new(proj[(k, i)] * fr[i], proj[(k, i)] * fi[i]))
                .sum();
        }
        zn *= z;
    }
    zn /= z;
    let h = lin.project(&shapes).transfer(z, lin.speed, lin.density);
    for k in 0..2 {
        let predicted: c64 = (0..4).map(|j| h[(k, j)] * u[j] * zn).sum();
        let err = (predicted - q[k]).norm() / q[k].norm();
        assert!(err < 1e-8, "output {k}: {err:e}");
    }
}

#[test]
fn a_model_built_at_one_speed_serves_another() {
    // dt = c / (nc U): in reduced time the discrete equations do not depend on U, so
    // the model built at 10 m/s and scaled equals the one built at 25 m/s (and at
    // another density) to the differences' accuracy.
    let base = wing(2.0, Some(0.8));
    let mut fast = base.clone();
    fast.flow.speed = 25.0;
    fast.flow.density = 0.9;
    let build = |cfg: &AeroConfig| -> (LinearUvlm, Vec<Vec<[f64; 3]>>) {
        let mesh = build_mesh(cfg).unwrap();
        let shapes = vec![heave(mesh.nodes.len()), pitch(&mesh.nodes, 0.8)];
        let lin = UvlmSolver::from_config(cfg)
            .unwrap()
            .linearize(&mesh.nodes, &shapes, ROWS)
            .unwrap();
        (lin, shapes)
    };
    let (slow, shapes) = build(&base);
    let (quick, _) = build(&fast);
    assert!((slow.dt / quick.dt - 2.5).abs() < 1e-12);
    for z in [
        c64::new(1.0, 0.0),
        c64::from_polar(0.97, 0.3),
        c64::from_polar(1.02, 1.1),
    ] {
        let scaled = slow.project(&shapes).transfer(z, 25.0, 0.9);
        let direct = quick.project(&shapes).transfer(z, 25.0, 0.9);
        let size = (0..2)
            .flat_map(|i| (0..4).map(move |j| (i, j)))
            .fold(0.0f64, |m, (i, j)| m.max(direct[(i, j)].norm()));
        for i in 0..2 {
            for j in 0..4 {
                let e = (scaled[(i, j)] - direct[(i, j)]).norm() / size;
                assert!(e < 1e-7, "H[{i},{j}] at z = {z}: {e:e}");
            }
        }
    }
}
