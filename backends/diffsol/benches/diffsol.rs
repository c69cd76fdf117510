//! diffsol's BDF against IDA on Robertson's problem to t = 4e10 at rtol 1e-6, and
//! ESDIRK3(4) to t = 4e5: time per run and per step.
#[path = "../../ida/tests/problems/mod.rs"]
mod problems;

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::Criterion;
use problems::Robertson;
use wingdyn_diffsol::{DiffsolBdf, DiffsolSdirk};
use wingdyn_ida::Ida;
use wingdyn_solver::{Method, Stats, Stepper};

const RTOL: f64 = 1e-6;
const ATOL: f64 = 1e-12;

fn run<M: Method>(m: &M, t_end: f64) -> Stats {
    let mut s = m.init(Robertson::new(), 0.0, &Robertson::Y0).expect("init");
    s.advance_to(t_end).expect("Robertson");
    black_box(s.y()[0]);
    s.stats()
}

fn report<M: Method>(m: &M, t_end: f64) {
    let reps = 20;
    let mut stats = run(m, t_end);
    let t0 = Instant::now();
    for _ in 0..reps {
        stats = run(m, t_end);
    }
    let per_run = t0.elapsed() / reps;
    eprintln!(
        "{} robertson to {t_end:e}: {:.3} ms per run, {:.0} ns per step; {stats:?}",
        m.name(),
        per_run.as_secs_f64() * 1e3,
        per_run.as_secs_f64() * 1e9 / stats.steps as f64
    );
}

fn main() {
    report(&Ida::new(RTOL, ATOL), 4e10);
    report(&DiffsolBdf::new(RTOL, ATOL), 4e10);
    report(&DiffsolSdirk::new(RTOL, ATOL), 4e5);
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .configure_from_args();
    let mut g = c.benchmark_group("robertson_rtol1e-6");
    g.bench_function("ida_4e10", |b| b.iter(|| run(&Ida::new(RTOL, ATOL), 4e10)));
    g.bench_function("diffsol_bdf_4e10", |b| {
        b.iter(|| run(&DiffsolBdf::new(RTOL, ATOL), 4e10))
    });
    g.bench_function("diffsol_esdirk34_4e5", |b| {
        b.iter(|| run(&DiffsolSdirk::new(RTOL, ATOL), 4e5))
    });
    g.finish();
    c.final_summary();
}
