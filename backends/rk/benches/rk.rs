//! Explicit Runge-Kutta on the Arenstorf orbit (Hairer, Norsett & Wanner, Solving
//! ODEs I, II.0): one period of the restricted three-body orbit, a standard non-stiff
//! test with sharp accelerations near the moon. Throughput is right-hand-side
//! evaluations per second.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use wingdyn_rk::{Dopri5, Rk4};
use wingdyn_solver::{solve, Form, Method, Problem, ProblemError};

const MU: f64 = 0.012277471;
const PERIOD: f64 = 17.065_216_560_157_96;
const Y0: [f64; 4] = [0.994, 0.0, 0.0, -2.001_585_106_379_082_5];

struct Arenstorf;
impl Problem for Arenstorf {
    fn dim(&self) -> usize {
        4
    }
    fn form(&self) -> Form {
        Form::Explicit
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        let mu1 = 1.0 - MU;
        let d1 = ((y[0] + MU).powi(2) + y[1] * y[1]).powf(1.5);
        let d2 = ((y[0] - mu1).powi(2) + y[1] * y[1]).powf(1.5);
        f[0] = y[2];
        f[1] = y[3];
        f[2] = y[0] + 2.0 * y[3] - mu1 * (y[0] + MU) / d1 - MU * (y[0] - mu1) / d2;
        f[3] = y[1] - 2.0 * y[2] - mu1 * y[1] / d1 - MU * y[1] / d2;
        Ok(())
    }
}

fn bench_method<M: Method>(c: &mut Criterion, name: &str, m: M) {
    let evals = solve(&m, Arenstorf, 0.0, &Y0, &[PERIOD], false)
        .expect("Arenstorf")
        .stats
        .rhs_evals;
    let mut g = c.benchmark_group("arenstorf");
    g.throughput(Throughput::Elements(evals as u64));
    g.bench_function(name, |b| {
        b.iter(|| solve(&m, Arenstorf, 0.0, black_box(&Y0), &[PERIOD], false).expect("Arenstorf"))
    });
    g.finish();
}

fn arenstorf(c: &mut Criterion) {
    bench_method(c, "dopri5_rtol1e-8", Dopri5::new(1e-8, 1e-8));
    bench_method(c, "rk4_dt1e-4", Rk4::new(1e-4));
}

criterion_group!(benches, arenstorf);
criterion_main!(benches);
