//! Criterion benchmarks of the UVLM: kernel throughput and the AR 4 reference case
//! (4 x 16 panels, alpha 5 deg, U = 10 m/s, dt = c / (4 U), 160 steps).
//!
//! Run with `cargo bench -p wingdyn-aero`; figures are recorded in
//! docs/performance-aero.md.

#[path = "../tests/common/vortex_sets.rs"]
mod vortex_sets;

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use wingdyn_aero::kernels::{
    velocity_matrix, velocity_matrix_into, velocity_sum, Core, Points, Segments, Velocities,
};
use wingdyn_aero::summation::{velocity_sum_mirrored, Summation};
use wingdyn_aero::{run_prescribed, AeroConfig, GroundConfig, SummationConfig, WakeConfig};

fn cloud(ns: usize, np: usize) -> (Segments, Points) {
    let mut seg = Segments::default();
    for k in 0..ns {
        let f = k as f64;
        seg.push(
            [0.01 * f, (0.37 * f).sin(), 0.1 * (0.13 * f).cos()],
            [0.01 * f + 0.25, (0.37 * f).sin() + 0.2, 0.1],
            1.0,
        );
    }
    let mut pts = Points::default();
    for k in 0..np {
        let f = k as f64;
        pts.push([0.013 * f, 2.0 * (0.71 * f).cos(), 0.05 * (0.1 * f).sin()]);
    }
    (seg, pts)
}

fn kernels(c: &mut Criterion) {
    let (seg, pts) = cloud(4096, 2048);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let mut g = c.benchmark_group("kernel");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    g.throughput(Throughput::Elements((seg.len() * pts.len()) as u64));
    for (name, core) in [
        ("vatistas", Core::Vatistas { rc4: 1e-8 }),
        ("cut-off", Core::CutOff { rc2: 1e-4 }),
        ("lamb-oseen", Core::LambOseen { a: 1e4 }),
    ] {
        g.bench_function(format!("sum/{name}/1-thread"), |b| {
            b.iter(|| {
                one.install(|| {
                    let mut v = Velocities::zeros(pts.len());
                    velocity_sum(core, black_box(&seg), black_box(&pts), &mut v);
                    black_box(v.u[0])
                })
            })
        });
    }
    let core = Core::Vatistas { rc4: 1e-8 };
    g.bench_function("sum/vatistas/all-threads", |b| {
        b.iter(|| {
            let mut v = Velocities::zeros(pts.len());
            velocity_sum(core, black_box(&seg), black_box(&pts), &mut v);
            black_box(v.u[0])
        })
    });
    // Matrix form into a reused buffer (3 x 256 x 512 doubles, about the size of an
    // influence-matrix build).
    let (mseg, mpts) = cloud(256, 512);
    g.throughput(Throughput::Elements((mseg.len() * mpts.len()) as u64));
    let mut buf = velocity_matrix(core, &mseg, &mpts);
    g.bench_function("matrix/vatistas/1-thread", |b| {
        b.iter(|| {
            one.install(|| {
                velocity_matrix_into(core, black_box(&mseg), black_box(&mpts), &mut buf);
                black_box(buf.u[0])
            })
        })
    });
    g.finish();
}

/// The reference case: AR 4, 4 x 16 panels, alpha 5 deg, U = 10 m/s, dt = c/(4U).
pub fn reference_case(steps: usize, wake: WakeConfig, ground: Option<f64>) -> AeroConfig {
    let mut cfg = AeroConfig::default();
    cfg.surface.span = 4.0;
    cfg.surface.nc = 4;
    cfg.surface.ns = 16;
    cfg.surface.incidence_deg = 5.0;
    cfg.flow.speed = 10.0;
    cfg.time.dt = Some(1.0 / 40.0);
    cfg.time.steps = Some(steps);
    cfg.wake = wake;
    cfg.ground = ground.map(|height| GroundConfig { height });
    cfg.output.wake_every = 0;
    cfg
}

fn cases(c: &mut Criterion) {
    let presc = WakeConfig::Prescribed {
        max_rows: None,
        shed_fraction: 0.25,
    };
    let mut g = c.benchmark_group("ar4_160_steps");
    g.sample_size(10).measurement_time(Duration::from_secs(2));
    let p = reference_case(160, presc.clone(), None);
    g.bench_function("prescribed", |b| {
        b.iter(|| black_box(run_prescribed(&p).map(|h| h.cl[159])))
    });
    let pg = reference_case(160, presc.clone(), Some(0.5));
    g.bench_function("prescribed_ground_h0.5", |b| {
        b.iter(|| black_box(run_prescribed(&pg).map(|h| h.cl[159])))
    });
    g.finish();
    let mut g = c.benchmark_group("ar4_free_wake");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for steps in [40, 80, 160] {
        let f = reference_case(steps, WakeConfig::default(), None);
        g.bench_function(format!("free/{steps}_steps"), |b| {
            b.iter(|| black_box(run_prescribed(&f).map(|h| h.cl[steps - 1])))
        });
    }
    let mut direct = reference_case(160, WakeConfig::default(), None);
    direct.summation = SummationConfig::Direct {};
    g.bench_function("free_direct_sum/160_steps", |b| {
        b.iter(|| black_box(run_prescribed(&direct).map(|h| h.cl[159])))
    });
    let fg = reference_case(160, WakeConfig::default(), Some(0.5));
    g.bench_function("free_ground_h0.5/160_steps", |b| {
        b.iter(|| black_box(run_prescribed(&fg).map(|h| h.cl[159])))
    });
    g.finish();
}

/// The wake-node velocities of a rolled-up free wake (AR 4, 4 x 16 after 160 steps,
/// 5296 segments; at h = 0.5 c with the images, 5474 points), direct and by the
/// treecode at two tolerances, on one thread.
fn summation(c: &mut Criterion) {
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let mut g = c.benchmark_group("summation");
    g.sample_size(10).measurement_time(Duration::from_secs(4));
    for (name, set) in [
        ("ar4_160_free_air", vortex_sets::ar4_wake(16, 160, None)),
        ("ar4_160_ground", vortex_sets::ar4_wake(16, 160, Some(0.5))),
    ] {
        g.throughput(Throughput::Elements(
            (set.segs.len() * set.pts.len()) as u64,
        ));
        for (label, s) in [
            ("direct", Summation::Direct),
            ("tree_1e-3", Summation::tree(1e-3)),
            ("tree_1e-4", Summation::tree(1e-4)),
        ] {
            g.bench_function(format!("{name}/{label}/1-thread"), |b| {
                b.iter(|| {
                    one.install(|| {
                        let mut v = Velocities::zeros(set.pts.len());
                        velocity_sum_mirrored(s, set.core, &set.segs, &set.pts, set.copies, &mut v);
                        black_box(v.u[0])
                    })
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, kernels, cases, summation);
criterion_main!(benches);
