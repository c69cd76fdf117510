//! Steady vortex-lattice results: lift slope against lifting-surface theory, ground
//! effect, and the image method's boundary condition.
//!
//! "Steady" here is `UvlmSolver::solve_steady`: the classic VLM with a flat wake 1e5 m
//! long carrying the trailing-edge circulation (Katz & Plotkin 12.3). The time-stepping
//! solver converges to it (checked in `unsteady.rs`).

mod common;

use common::{rect, steady};
use wingdyn_aero::theory::helmbold;
use wingdyn_aero::{build_mesh, GroundConfig, UvlmSolver};

const ALPHA: f64 = 1.0; // degrees: small, so sin(alpha) ~ alpha to 5e-5

fn lift_slope(ar: f64, nc: usize, ns: usize) -> f64 {
    steady(&rect(ar, nc, ns, ALPHA)).cl / ALPHA.to_radians()
}

#[test]
fn lift_slope_converges_below_helmbold_and_tends_to_two_pi() {
    // References: Helmbold's 2 pi A / (2 + sqrt(A^2 + 4)) and the 2-D value 2 pi
    // (references.md). A vortex lattice of a rectangular wing lies a few per cent below
    // Helmbold at A = 4.
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut prev_ratio = 0.0;
    for ar in [4.0, 8.0, 20.0] {
        // Mesh refinement (nc, ns) = (2, 2A), (4, 4A), (8, 8A): square panels.
        let n = ar as usize;
        let s = [
            lift_slope(ar, 2, 2 * n),
            lift_slope(ar, 4, 4 * n),
            lift_slope(ar, 8, 8 * n),
        ];
        let h = helmbold(ar);
        eprintln!(
            "AR {ar}: CL_alpha (nc x ns = 2x{}, 4x{}, 8x{}) = {:.4} {:.4} {:.4}; Helmbold {h:.4}; ratio {:.4}; /2pi {:.4}",
            2 * n, 4 * n, 8 * n, s[0], s[1], s[2], s[2] / h, s[2] / two_pi
        );
        // Convergence: each refinement changes the slope less than the previous one.
        let d1 = (s[1] - s[0]).abs();
        let d2 = (s[2] - s[1]).abs();
        assert!(d2 < d1, "AR {ar}: slopes {s:?} do not converge");
        // Below Helmbold by 0-8 %: Helmbold is itself an approximation whose error for
        // rectangular planforms is a few per cent (references.md: "a few per cent below").
        let r = s[2] / h;
        assert!(
            r < 1.0 && r > 0.92,
            "AR {ar}: CL_alpha {} vs Helmbold {h} (ratio {r})",
            s[2]
        );
        // Tends to 2 pi: the ratio to 2 pi grows with AR.
        let r2 = s[2] / two_pi;
        assert!(
            r2 > prev_ratio,
            "AR {ar}: CL_alpha / 2 pi = {r2} did not grow"
        );
        prev_ratio = r2;
    }
    // At A = 20 the slope is within 15 % of 2 pi (lifting line: 2 pi A/(A+2) = 0.91 x 2 pi).
    assert!(prev_ratio > 0.85 && prev_ratio < 1.0, "AR 20: {prev_ratio}");
}

#[test]
fn very_large_aspect_ratio_mid_span_section_reaches_two_pi() {
    // Reference: 2-D thin-airfoil theory, cl_alpha = 2 pi. At A = 1000 the mid-span strip
    // is 2-D to O(c/b); the vortex lattice reproduces 2 pi exactly in 2-D for any nc with
    // the 1/4-3/4 rule (Katz & Plotkin 11.1), so 0.5 % covers the residual 3-D effect.
    let l = steady(&rect(1000.0, 4, 20, ALPHA));
    let cl = l.strips[10].cl / ALPHA.to_radians();
    let two_pi = 2.0 * std::f64::consts::PI;
    eprintln!("AR 1000 mid-span cl_alpha / 2 pi = {:.5}", cl / two_pi);
    assert!((cl / two_pi - 1.0).abs() < 5e-3, "mid-span cl_alpha {cl}");
}

#[test]
fn induced_drag_is_positive_near_elliptic_and_independent_of_nc() {
    // Reference: lifting-line theory, CDi = CL^2 / (pi A e), e <= 1 (Munk), and for a
    // rectangular A = 4 wing e ~ 0.95-1 (Glauert's delta of a few per cent). The drag is
    // Kutta-Joukowski's at the bound segments with the trailing-system downwash, so it must
    // not depend on the chordwise count (the collocation-point variant varies by 30 %
    // between nc = 1 and 16). Uniform spanwise spacing under-resolves the tip, which
    // pushes e slightly above 1 on coarse meshes (1.04 at ns = 16, 1.00 at ns = 64):
    // hence the band [0.93, 1.02] at ns = 64 and a 2 % spread over nc.
    let mut es = Vec::new();
    for nc in [1, 4, 8] {
        let l = steady(&rect(4.0, nc, 64, 5.0));
        assert!(l.cdi > 0.0);
        let e = l.cl * l.cl / (std::f64::consts::PI * 4.0 * l.cdi);
        eprintln!(
            "AR 4 ({nc}x64), alpha 5 deg: CL {:.4}, CDi {:.5}, e {e:.4}",
            l.cl, l.cdi
        );
        assert!(e > 0.93 && e < 1.02, "span efficiency {e}");
        es.push(e);
    }
    let spread =
        es.iter().fold(0.0f64, |m, e| m.max(*e)) - es.iter().fold(2.0f64, |m, e| m.min(*e));
    assert!(spread < 0.02, "{es:?}");
}

#[test]
fn ground_effect_raises_lift_monotonically_and_vanishes_far_away() {
    // Reference: image method (Katz & Plotkin 4.x / design.md): lift rises as h/c falls
    // and tends to the free-air value as h/c grows. Far away (h/c = 50) the image wing's
    // downwash correction scales as (c/h)^2, so 0.1 % of free air is ample.
    let free = steady(&rect(4.0, 4, 16, 5.0)).cl;
    let mut prev = 0.0;
    let mut cls = Vec::new();
    for h in [2.0, 1.0, 0.5, 0.25] {
        let mut cfg = rect(4.0, 4, 16, 5.0);
        cfg.ground = Some(GroundConfig { height: h });
        let cl = steady(&cfg).cl;
        assert!(cl > prev, "h/c {h}: CL {cl} not above {prev}");
        assert!(cl > free, "h/c {h}: CL {cl} below free air {free}");
        prev = cl;
        cls.push(cl / free);
    }
    let mut cfg = rect(4.0, 4, 16, 5.0);
    cfg.ground = Some(GroundConfig { height: 50.0 });
    let far = steady(&cfg).cl;
    assert!(
        (far / free - 1.0).abs() < 1e-3,
        "h/c 50: {far} vs free {free}"
    );
    eprintln!("ground effect CL/CL_free at h/c = 2, 1, 0.5, 0.25: {cls:?}");
}

#[test]
fn ground_plane_has_no_normal_velocity() {
    // Reference: the image construction makes w = 0 on z = 0 identically (the real and
    // image velocities' z components cancel). Checked after 30 free-wake steps at h/c =
    // 0.5 at sample points spread over the ground; tolerance round-off relative to U.
    let mut cfg = rect(4.0, 4, 8, 8.0);
    cfg.ground = Some(GroundConfig { height: 0.5 });
    cfg.wake = wingdyn_aero::WakeConfig::default();
    let mesh = build_mesh(&cfg).unwrap();
    let mut solver = UvlmSolver::from_config(&cfg).unwrap();
    let vel = vec![[0.0; 3]; mesh.nodes.len()];
    let dt = solver.dt();
    for n in 0..30 {
        solver.step(n as f64 * dt, &mesh.nodes, &vel).unwrap();
    }
    let pts: Vec<[f64; 3]> = (0..50)
        .map(|k| [-1.0 + 0.2 * k as f64, -3.0 + 0.13 * k as f64, 0.0])
        .collect();
    let v = solver
        .velocity_at(&mesh.nodes, &vel, &pts, 30.0 * dt)
        .unwrap();
    let mut max_w: f64 = 0.0;
    let mut max_uv: f64 = 0.0;
    for q in &v {
        max_w = max_w.max(q[2].abs());
        max_uv = max_uv.max((q[0] - 10.0).abs().max(q[1].abs()));
    }
    assert!(
        max_uv > 1e-3,
        "the sample points should feel the wing ({max_uv})"
    );
    assert!(
        max_w < 1e-12 * 10.0,
        "normal velocity on the ground: {max_w}"
    );
}

/// The default core follows the panels, so mesh refinement converges monotonically:
/// the AR-4 lift slope at 4 x 16, 8 x 32, 16 x 64 and 32 x 128 changes by less at
/// each refinement, always in the same direction. A core fixed at 0.02 m (a fiftieth
/// of the chord) instead grows to 80 % of the finest panels' edge and lifts the slope
/// there: the change between the two finest meshes is of the other sign.
#[test]
fn lift_slope_converges_monotonically_with_the_default_core() {
    let slopes = |core: Option<f64>| -> Vec<f64> {
        [1, 2, 4, 8]
            .iter()
            .map(|&m| {
                let mut cfg = rect(4.0, 4 * m, 16 * m, ALPHA);
                if let Some(r) = core {
                    cfg.core = wingdyn_aero::CoreConfig::Vatistas { radius: Some(r) };
                }
                steady(&cfg).cl / ALPHA.to_radians()
            })
            .collect()
    };
    let relative = slopes(None);
    let fixed = slopes(Some(0.02));
    eprintln!("AR 4 CL_alpha, default core: {relative:.5?}; core 0.02 m: {fixed:.5?}");
    let steps = |s: &[f64]| -> Vec<f64> { s.windows(2).map(|w| w[1] - w[0]).collect() };
    let d = steps(&relative);
    assert!(
        d.iter().all(|x| x.signum() == d[0].signum())
            && d.windows(2).all(|w| w[1].abs() < w[0].abs()),
        "default core: {relative:?}"
    );
    let f = steps(&fixed);
    assert!(
        f.iter().any(|x| x.signum() != f[0].signum()),
        "fixed core: {fixed:?}"
    );
}
