//! The linear stability analysis of the Goland-type wing (cases/goland-wing.toml at
//! zero incidence, so one model serves every speed): building the linear model
//! (modes, lattice shapes, the linearized UVLM on them) at 4 x 16 and 16 x 16 panels
//! with a 10-chord wake, one speed's roots (six branches), and the 30-speed sweep
//! of the 16 x 16 lattice.
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use wingdyn::analysis::stability::{sweep, Discrete, ModelBuilder};
use wingdyn::case::{Case, Plan};

fn goland(nc: usize) -> Plan {
    let text = include_str!("../cases/goland-wing.toml")
        .replace("\nnc = 4", &format!("\nnc = {nc}"))
        .replace(
            "\ndt = 0.003265714285714286",
            &format!("\ndt = {}", 1.8288 / (nc as f64 * 140.0)),
        )
        .replace("incidence_deg = 1.0", "incidence_deg = 0.0");
    Plan::from_case(&Case::from_toml(&text).expect("case")).expect("plan")
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("stability");
    g.sample_size(10);
    for nc in [4, 16] {
        let plan = goland(nc);
        let (Some(s), Some(a)) = (plan.structure(), plan.coupled_aero()) else {
            panic!("coupled");
        };
        let builder = ModelBuilder::new(s, a, 6, None).expect("builder");
        let (u, rho) = builder.case_flow();
        g.bench_function(format!("build_model_{nc}x16"), |b| {
            b.iter(|| black_box(builder.at(u, rho).expect("model")))
        });
        let model = builder.at(u, rho).expect("model");
        g.bench_function(format!("roots_one_speed_{nc}x16"), |b| {
            b.iter(|| {
                let disc = Discrete::new(&model, 140.0, rho).expect("structure");
                black_box(
                    disc.in_vacuo
                        .iter()
                        .map(|l| disc.root(&model, *l))
                        .collect::<Vec<_>>(),
                )
            })
        });
        if nc == 16 {
            let speeds: Vec<f64> = (0..30).map(|k| 100.0 + 2.5 * k as f64).collect();
            g.bench_function("sweep_30_speeds_16x16", |b| {
                b.iter(|| black_box(sweep(&builder, &speeds, rho, &|| ()).expect("sweep")))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
