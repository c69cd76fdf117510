//! The treecode against the direct sum it replaces: on a random segment cloud and on
//! free wakes the solver rolls up itself (with ground images), at every tolerance it
//! accepts; the convergence of its expansion with the order; the loads of a free-wake
//! run; the range checks of its tolerance.
//!
//! The reference is the direct Biot-Savart sum (kernels::velocity_sum, itself tested
//! against Katz & Plotkin's closed forms in tests/kernels.rs). The error measure is the
//! relative 2-norm over all targets, the quantity `summation.tolerance` bounds.

mod common;

use common::vortex_sets::{ar4_config, ar4_wake, random_cloud, VortexSet};
use wingdyn_aero::kernels::{velocity_sum as direct, Velocities};
use wingdyn_aero::summation::{
    expansion_evaluations, velocity_sum_mirrored, Summation, TreeParams,
};
use wingdyn_aero::{run_prescribed, AeroConfig, AeroError, SummationConfig};

fn relative_error(a: &Velocities, b: &Velocities) -> f64 {
    let (mut d, mut n) = (0.0, 0.0);
    for i in 0..b.u.len() {
        d += (a.u[i] - b.u[i]).powi(2) + (a.v[i] - b.v[i]).powi(2) + (a.w[i] - b.w[i]).powi(2);
        n += b.u[i].powi(2) + b.v[i].powi(2) + b.w[i].powi(2);
    }
    (d / n).sqrt()
}

/// The treecode's velocities on `set` and the number of expansion evaluations it made.
fn tree(set: &VortexSet, s: Summation) -> (Velocities, u64) {
    let before = expansion_evaluations();
    let mut v = Velocities::zeros(set.pts.len());
    velocity_sum_mirrored(s, set.core, &set.segs, &set.pts, set.copies, &mut v);
    (v, expansion_evaluations() - before)
}

fn reference(set: &VortexSet) -> Velocities {
    let mut v = Velocities::zeros(set.pts.len());
    direct(set.core, &set.segs, &set.pts, &mut v);
    v
}

#[test]
fn every_tolerance_holds_on_random_and_wake_sets_with_images() {
    let sets = [
        random_cloud(20000, 10000, 7),
        ar4_wake(16, 160, None),
        ar4_wake(16, 160, Some(0.5)),
    ];
    let (lo, hi) = SummationConfig::TOLERANCE_RANGE;
    for set in &sets {
        let exact = reference(set);
        let mut tol = hi;
        while tol >= lo * (1.0 - 1e-9) {
            let (v, far) = tree(set, Summation::tree(tol));
            let e = relative_error(&v, &exact);
            // The far field must have been used: a silent fallback to the direct sum
            // would pass the error check without testing anything.
            assert!(far > 0, "{}: no expansions at tolerance {tol:e}", set.name);
            assert!(
                e <= tol,
                "{}: error {e:.2e} above tolerance {tol:e}",
                set.name
            );
            tol /= 10.0;
        }
    }
}

#[test]
fn expansion_error_falls_geometrically_with_the_order() {
    // At a fixed opening ratio 0.5 the truncation error of order p is of size
    // 0.5^(p + 1) (Lindsay & Krasny 2001): each two orders must gain a factor > 2.5
    // until the floor of the far field's missing core (about 1e-7 here).
    let set = ar4_wake(16, 160, None);
    let exact = reference(&set);
    let errors: Vec<f64> = (1..=6)
        .map(|order| {
            let s = Summation::Tree(TreeParams { theta: 0.5, order });
            relative_error(&tree(&set, s).0, &exact)
        })
        .collect();
    for p in 0..errors.len() - 2 {
        assert!(
            errors[p + 2] < errors[p] / 2.5,
            "orders {} and {}: errors {:.2e} and {:.2e} ({errors:?})",
            p + 1,
            p + 3,
            errors[p],
            errors[p + 2]
        );
    }
    assert!(errors[0] > 1e-3 && errors[5] < 1e-4, "{errors:?}");
}

#[test]
fn free_wake_loads_near_the_ground_equal_the_direct_sum() {
    // AR 4, 4 x 16, 160 free-wake steps at h = 0.5 c: the wake reaches 5296 segments and
    // the treecode runs from about step 45 on (the images double the points). Measured at
    // the default tolerance 1e-3:
    // 7.3e-7 on CL, 1.9e-6 on Cm; the issue asks for 1e-4.
    let mut cfg: AeroConfig = ar4_config(16, 160, Some(0.5));
    let exact = run_prescribed(&cfg).unwrap();
    cfg.summation = SummationConfig::default();
    let fast = run_prescribed(&cfg).unwrap();
    let max = |x: &[f64]| x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (name, a, b) in [("CL", &fast.cl, &exact.cl), ("Cm", &fast.cm, &exact.cm)] {
        let d = a
            .iter()
            .zip(b.iter())
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(d / max(b) < 1e-5, "{name}: {:.2e}", d / max(b));
    }
    assert!(fast.kernel_evaluations.last() < exact.kernel_evaluations.last());
}

#[test]
fn tolerance_outside_its_range_is_refused_naming_the_field() {
    for bad in ["0.5", "1e-9", "-1e-3", "nan"] {
        let text =
            format!("[surface]\nspan = 4.0\n[summation]\nkind = \"tree\"\ntolerance = {bad}\n");
        let err = AeroConfig::from_toml_str(&text)
            .unwrap()
            .validate()
            .unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, AeroError::InvalidField { .. }), "{msg}");
        assert!(
            msg.contains("summation.tolerance") && msg.contains("direct"),
            "{msg}"
        );
    }
    let direct = AeroConfig::from_toml_str("[summation]\nkind = \"direct\"\n").unwrap();
    assert_eq!(direct.summation, SummationConfig::Direct {});
    direct.validate().unwrap();
    assert!(AeroConfig::from_toml_str("[summation]\nkind = \"fmm\"\n").is_err());
    assert!(
        AeroConfig::from_toml_str("[summation]\nkind = \"direct\"\ntolerance = 1e-3\n").is_err()
    );
}

#[test]
fn normal_velocity_near_the_ground_vanishes_as_for_the_direct_sum() {
    // The wake nodes of the h = 0.5 c run closest to the ground, with their images: the
    // image method makes the folded normal velocity w(x) - w(Mx) vanish as z -> 0. The
    // treecode treats a point and its image alike (same batch, same clusters), so its
    // error in the folded w must shrink with the height as the direct sum's w does.
    let set = ar4_wake(16, 160, Some(0.5));
    let n = set.pts.len() / 2;
    let exact = reference(&set);
    let folded_w = |v: &Velocities, i: usize| v.w[i] - v.w[n + i];
    let worst = |copies: usize| {
        let (v, far) = tree(
            &VortexSet {
                copies,
                ..set.clone()
            },
            Summation::tree(1e-2),
        );
        assert!(far > 0);
        (0..n)
            .filter(|&i| set.pts.z[i] < 0.05)
            .map(|i| (folded_w(&v, i) - folded_w(&exact, i)).abs() / set.pts.z[i])
            .fold(0.0f64, f64::max)
    };
    let (paired, apart) = (worst(2), worst(1));
    eprintln!("max |error of folded w| / z: images paired {paired:.2e}, apart {apart:.2e}");
    assert!(paired < 0.5 * apart, "{paired:.2e} vs {apart:.2e}");
}
