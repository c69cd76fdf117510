//! Biot-Savart kernels against closed forms, and the vectorized loops against the
//! portable scalar loop.

use wingdyn_aero::kernels::{
    normal_influence, segment_velocity, velocity_matrix, velocity_sum, Core, Points, Segments,
    Velocities,
};

const PI: f64 = std::f64::consts::PI;

#[test]
fn finite_segment_matches_the_closed_form() {
    // Reference: Katz & Plotkin eq. 2.68, v = Gamma/(4 pi h) (cos b1 - cos b2) along
    // e_segment x e_h. Segment on the x axis from -1 to 2, point at (0, 0.5, 0): the
    // velocity is along +z... (x-hat x y-hat = z-hat). Tiny core (1e-6 m) so the
    // regularization is below 1e-20 relative; tolerance 1e-13 (round-off).
    let core = Core::Vatistas { rc4: 1e-24 };
    let h: f64 = 0.5;
    let v = segment_velocity(core, [-1.0, 0.0, 0.0], [2.0, 0.0, 0.0], 2.0, [0.0, h, 0.0]);
    let cb1 = 1.0 / (1.0f64 + h * h).sqrt();
    let cb2 = -2.0 / (4.0f64 + h * h).sqrt();
    let want = 2.0 / (4.0 * PI * h) * (cb1 - cb2);
    assert!(v[0].abs() < 1e-15 && v[1].abs() < 1e-15);
    assert!((v[2] - want).abs() < 1e-13 * want, "{} vs {want}", v[2]);
    // A long segment tends to the infinite line Gamma / (2 pi h) (1e-8: L = 1e4 h).
    let v = segment_velocity(
        core,
        [-1e4, 0.0, 0.0],
        [1e4, 0.0, 0.0],
        1.0,
        [0.0, 0.0, 1.0],
    );
    assert!((v[1].abs() - 1.0 / (2.0 * PI)).abs() < 1e-8);
}

#[test]
fn cores_regularize_near_the_line() {
    // References: Vatistas (1991) n = 2, v = Gamma h / (2 pi sqrt(rc^4 + h^4)); Lamb-Oseen
    // v = Gamma/(2 pi h)(1 - exp(-1.25643 h^2/rc^2)); cut-off v = 0 for h < rc. Long
    // segment (2-D limit to 1e-8), rc = 0.1; tolerance 1e-7 relative.
    let rc: f64 = 0.1;
    let cores = [
        Core::Vatistas { rc4: rc.powi(4) },
        Core::LambOseen {
            a: 1.25643 / (rc * rc),
        },
        Core::CutOff { rc2: rc * rc },
    ];
    for h in [0.02f64, 0.1, 0.5] {
        let exact = [
            h / (2.0 * PI * (rc.powi(4) + h.powi(4)).sqrt()),
            (1.0 - (-1.25643 * h * h / (rc * rc)).exp()) / (2.0 * PI * h),
            if h > rc { 1.0 / (2.0 * PI * h) } else { 0.0 },
        ];
        for (core, want) in cores.iter().zip(exact) {
            let v = segment_velocity(*core, [-1e4, 0.0, 0.0], [1e4, 0.0, 0.0], 1.0, [0.0, h, 0.0]);
            assert!(
                (v[2] - want).abs() <= 1e-7 * want.max(1e-3),
                "{core:?} h {h}: {} vs {want}",
                v[2]
            );
        }
    }
    // On the segment and at its end points the velocity is 0, not NaN.
    for core in cores {
        for p in [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [3.0, 0.0, 0.0],
        ] {
            let v = segment_velocity(core, [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], 1.0, p);
            assert!(
                v.iter().all(|c| c.abs() < 1e-12),
                "{core:?} at {p:?}: {v:?}"
            );
        }
    }
}

fn cloud() -> (Segments, Points) {
    let mut seg = Segments::default();
    for k in 0..37 {
        let f = k as f64;
        seg.push(
            [0.1 * f, (0.7 * f).sin(), 0.2 * (0.3 * f).cos()],
            [0.1 * f + 0.3, (0.7 * f).sin() + 0.25, 0.1],
            (0.37 * f).cos(),
        );
    }
    let mut pts = Points::default();
    for k in 0..1003 {
        let f = k as f64;
        pts.push([0.004 * f, 2.0 * (0.013 * f).cos(), 0.3 * (0.11 * f).sin()]);
    }
    (seg, pts)
}

#[test]
fn summed_and_matrix_forms_agree_with_the_scalar_kernel() {
    // The vectorized loops (AVX2 with hardware square roots, AVX-512 with Newton-refined
    // reciprocal square roots, whichever the CPU has; 1003 points to exercise the
    // masked last group) must agree with the portable loop to round-off: 1e-12 relative to
    // the largest velocity.
    let (seg, pts) = cloud();
    for core in [
        Core::Vatistas { rc4: 1e-8 },
        Core::LambOseen { a: 1.25643e4 },
        Core::CutOff { rc2: 1e-4 },
    ] {
        let mut v = Velocities::zeros(pts.len());
        velocity_sum(core, &seg, &pts, &mut v);
        let m = velocity_matrix(core, &seg, &pts);
        let mut scale: f64 = 0.0;
        let mut worst: f64 = 0.0;
        let mut worst_m: f64 = 0.0;
        for p in 0..pts.len() {
            let mut r = [0.0; 3];
            let mut rm = [0.0; 3];
            for s in 0..seg.len() {
                let q = segment_velocity(
                    core,
                    [seg.ax[s], seg.ay[s], seg.az[s]],
                    [seg.bx[s], seg.by[s], seg.bz[s]],
                    seg.gamma[s],
                    [pts.x[p], pts.y[p], pts.z[p]],
                );
                let o = s * pts.len() + p;
                for k in 0..3 {
                    r[k] += q[k];
                }
                rm[0] += seg.gamma[s] * m.u[o];
                rm[1] += seg.gamma[s] * m.v[o];
                rm[2] += seg.gamma[s] * m.w[o];
            }
            let got = v.get(p);
            for k in 0..3 {
                scale = scale.max(r[k].abs());
                worst = worst.max((got[k] - r[k]).abs());
                worst_m = worst_m.max((rm[k] - r[k]).abs());
            }
        }
        assert!(
            worst < 1e-12 * scale,
            "{core:?}: summed form off by {worst}"
        );
        assert!(
            worst_m < 1e-12 * scale,
            "{core:?}: matrix form off by {worst_m}"
        );
        // Normal influence is the projection of the matrix form.
        let mut n = Points::default();
        for _ in 0..pts.len() {
            n.push([0.0, 0.6, 0.8]);
        }
        let ni = normal_influence(core, &seg, &pts, &n);
        let o = 5 * pts.len() + 17;
        assert!((ni[o] - (0.6 * m.v[o] + 0.8 * m.w[o])).abs() < 1e-14);
    }
}
