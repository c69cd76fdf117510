//! Error and time of the treecode against the direct sum, per tolerance, on a random
//! segment cloud and on rolled-up free wakes (with and without ground images):
//! `cargo run --release -p wingdyn-aero --example treecode [grid]`.
//! With `grid`, every (theta, order) pair instead of the tolerance table.

#[path = "../tests/common/vortex_sets.rs"]
mod vortex_sets;

use std::time::Instant;

use vortex_sets::{ar4_wake, random_cloud, VortexSet};
use wingdyn_aero::kernels::{evaluations, Core, Velocities};
use wingdyn_aero::summation::{
    expansion_evaluations, velocity_sum_mirrored, Summation, TreeParams,
};

fn errors(a: &Velocities, b: &Velocities) -> (f64, f64) {
    let (mut d2, mut n2, mut dmax, mut nmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..a.u.len() {
        let d = (a.u[i] - b.u[i]).powi(2) + (a.v[i] - b.v[i]).powi(2) + (a.w[i] - b.w[i]).powi(2);
        let n = b.u[i].powi(2) + b.v[i].powi(2) + b.w[i].powi(2);
        d2 += d;
        n2 += n;
        dmax = dmax.max(d.sqrt());
        nmax = nmax.max(n.sqrt());
    }
    ((d2 / n2).sqrt(), dmax / nmax)
}

fn timed(s: Summation, core: Core, set: &VortexSet) -> (Velocities, f64) {
    let t0 = Instant::now();
    let mut v = Velocities::zeros(set.pts.len());
    velocity_sum_mirrored(s, core, &set.segs, &set.pts, set.copies, &mut v);
    (v, t0.elapsed().as_secs_f64())
}

fn main() {
    let grid = std::env::args().any(|a| a == "grid");
    if std::env::args().any(|a| a == "loads") {
        loads();
        return;
    }
    let only =
        std::env::args().find_map(|a| a.strip_prefix("set=").and_then(|v| v.parse::<usize>().ok()));
    let builders: [&dyn Fn() -> VortexSet; 4] = [
        &|| random_cloud(20000, 10000, 7),
        &|| ar4_wake(16, 160, None),
        &|| ar4_wake(16, 160, Some(0.5)),
        &|| ar4_wake(32, 320, None),
    ];
    let sets: Vec<VortexSet> = builders
        .iter()
        .enumerate()
        .filter(|(k, _)| only.is_none_or(|o| o == *k))
        .map(|(_, b)| b())
        .collect();
    if std::env::args().any(|a| a == "profile") {
        // The tree alone, repeated (for a profiler).
        let t0 = Instant::now();
        for _ in 0..400 {
            timed(Summation::tree(1e-4), sets[0].core, &sets[0]);
        }
        println!("{:.4} s per tree sum", t0.elapsed().as_secs_f64() / 400.0);
        return;
    }
    for set in &sets {
        let (direct, td) = timed(Summation::Direct, set.core, set);
        println!(
            "\n{}: {} segments, {} points; direct {:.4} s",
            set.name,
            set.segs.len(),
            set.pts.len(),
            td
        );
        println!(
            "{:>10} {:>6} {:>5} {:>10} {:>10} {:>9} {:>7}",
            "tolerance", "theta", "order", "err 2-norm", "err max", "tree s", "speedup"
        );
        let mut runs: Vec<(f64, Summation)> = Vec::new();
        if grid {
            for theta in [0.3, 0.4, 0.5, 0.6, 0.7] {
                for order in 2..=8 {
                    runs.push((f64::NAN, Summation::Tree(TreeParams { theta, order })));
                }
            }
        } else {
            for tol in [1e-2, 1e-3, 1e-4, 1e-5, 1e-6] {
                runs.push((tol, Summation::tree(tol)));
            }
        }
        for (tol, s) in runs {
            let Summation::Tree(p) = s else { continue };
            let (k0, x0) = (evaluations(), expansion_evaluations());
            let (v, tt) = timed(s, set.core, set);
            let (dk, dx) = (evaluations() - k0, expansion_evaluations() - x0);
            let (e2, emax) = errors(&v, &direct);
            println!(
                "{:>10.0e} {:>6} {:>5} {:>10.2e} {:>10.2e} {:>9.4} {:>7.1} {:>12} {:>12}",
                tol,
                p.theta,
                p.order,
                e2,
                emax,
                tt,
                td / tt,
                dk,
                dx
            );
        }
    }
}

/// Loads of whole free-wake runs with each tolerance against the direct sum.
fn loads() {
    for (ns, steps, ground) in [
        (16, 160, None),
        (16, 160, Some(0.5)),
        (16, 320, None),
        (32, 320, None),
    ] {
        let mut cfg = vortex_sets::ar4_config(ns, steps, ground);
        let t0 = Instant::now();
        let direct = wingdyn_aero::run_prescribed(&cfg).unwrap();
        let td = t0.elapsed().as_secs_f64();
        println!("\nAR4 4x{ns}, {steps} steps, ground {ground:?}: direct {td:.2} s");
        for tol in [1e-2, 1e-3, 1e-4, 1e-5, 1e-6] {
            cfg.summation = wingdyn_aero::SummationConfig::Tree { tolerance: tol };
            let t0 = Instant::now();
            let h = match wingdyn_aero::run_prescribed(&cfg) {
                Ok(h) => h,
                Err(e) => {
                    println!("  tol {tol:.0e}: {e}");
                    continue;
                }
            };
            let tt = t0.elapsed().as_secs_f64();
            let scale = |x: &[f64]| x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let diff = |a: &[f64], b: &[f64]| {
                a.iter()
                    .zip(b)
                    .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
                    / scale(b)
            };
            println!(
                "  tol {tol:.0e}: {tt:.2} s ({:.1}x), max |dCL| / max |CL| {:.2e}, dCm {:.2e}",
                td / tt,
                diff(&h.cl, &direct.cl),
                diff(&h.cm, &direct.cm)
            );
        }
    }
}
