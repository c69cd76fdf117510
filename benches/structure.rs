//! The seed's wing, 10 s of free vibration after a released tip load (structure
//! only), with Dopri5 at rtol 1e-8: joint coordinates over the full 10 s, index-1 over
//! 1 s (its 104 x 104 augmented solve per evaluation, a sparse LU refactored each
//! time, makes it several times dearer per simulated second).
//! The real-time factor is simulated time / wall time.
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use wingdyn::case::{BackendConfig, Case};
use wingdyn::driver::run_case;
use wingdyn::formulation::FormulationKind;
use wingdyn::sim::{Record, Sink};

/// Discards records (output cost is not what is measured).
struct Discard;
impl Sink for Discard {
    fn record(&mut self, r: &Record) -> Result<(), String> {
        black_box(r.t);
        Ok(())
    }
}

fn paper_wing() -> Case {
    let text = include_str!("../cases/paper-wing.toml");
    let mut case = Case::from_toml(text).expect("bundled case");
    case.solver.backend = BackendConfig::Dopri5 {
        rtol: 1e-8,
        atol: 1e-10,
    };
    case
}

fn structure(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut g = c.benchmark_group("paper_wing_free_vibration");
    g.sample_size(10);
    let case = paper_wing();
    g.bench_function("joint_coordinates_dopri5_rtol1e-8_10s", |b| {
        b.iter(|| run_case(&case, &mut Discard).expect("run"))
    });
    let mut i1 = paper_wing();
    i1.solver.formulation = FormulationKind::Index1 {
        alpha: 0.0,
        beta: 0.0,
        projection: true,
    };
    i1.solver.t_end = 1.0;
    g.bench_function("index1_projected_dopri5_rtol1e-8_1s", |b| {
        b.iter(|| run_case(&i1, &mut Discard).expect("run"))
    });
    g.finish();
}

criterion_group!(benches, structure);
criterion_main!(benches);
