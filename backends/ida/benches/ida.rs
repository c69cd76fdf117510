//! IDA on Robertson's problem to t = 4e10 at rtol 1e-6: time per run and per step,
//! and the share of the time spent in the residual / Jacobian callbacks (the
//! problem's own functions plus the wrapper's marshalling) against IDA's own work.
#[path = "../tests/problems/mod.rs"]
mod problems;

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::Criterion;
use problems::Robertson;
use wingdyn_ida::Ida;
use wingdyn_solver::{DenseMatrix, Method, Problem, Stepper};

const RTOL: f64 = 1e-6;
const ATOL: f64 = 1e-12;
const T_END: f64 = 4e10;

fn run() -> wingdyn_solver::Stats {
    let mut s = Ida::new(RTOL, ATOL)
        .init(Robertson::new(), 0.0, &Robertson::Y0)
        .expect("init");
    s.advance_to(T_END).expect("Robertson");
    black_box(s.y()[0]);
    s.stats()
}

/// One timed run with the callback clocks on, and the problem's functions called
/// directly as often as IDA called them, to split the time into problem, wrapper
/// and IDA.
fn overhead_report() {
    let reps = 20;
    let mut total = Duration::ZERO;
    let mut stats = run();
    for _ in 0..reps {
        let t0 = Instant::now();
        stats = run();
        total += t0.elapsed();
    }
    let total = total / reps;
    let mut s = Ida::new(RTOL, ATOL)
        .init(Robertson::new(), 0.0, &Robertson::Y0)
        .expect("init");
    s.enable_timing(true);
    let t0 = Instant::now();
    s.advance_to(T_END).expect("Robertson");
    let timed_total = t0.elapsed();
    let tm = s.timing().expect("timing");
    // The problem's functions alone, as many calls as IDA made.
    let mut p = Robertson::new();
    let (y, yp) = ([0.5, 1e-6, 0.5], [-0.01, 1e-8, 0.0]);
    let mut r = [0.0; 3];
    let mut j = DenseMatrix::zeros(3, 3);
    let t1 = Instant::now();
    for k in 0..tm.residual_calls {
        p.residual(k as f64, black_box(&y), black_box(&yp), &mut r)
            .unwrap();
        black_box(&r);
    }
    let direct_res = t1.elapsed();
    let t2 = Instant::now();
    for k in 0..tm.jacobian_calls {
        p.residual_jacobian(k as f64, black_box(&y), black_box(&yp), 1e3, &mut j)
            .unwrap();
        black_box(&j);
    }
    let direct_jac = t2.elapsed();
    let per = |d: Duration, n: usize| d.as_secs_f64() * 1e9 / n.max(1) as f64;
    eprintln!("ida robertson to 4e10, rtol {RTOL:e}, atol {ATOL:e}: {stats:?}");
    eprintln!(
        "  run {:.3} ms, {:.0} ns per step, {} LU setups",
        total.as_secs_f64() * 1e3,
        per(total, stats.steps),
        s.linear_setups()
    );
    eprintln!(
        "  timed run {:.3} ms: residual callbacks {} x {:.0} ns (problem {:.0} ns inside, \
         {:.0} ns called directly), Jacobian callbacks {} x {:.0} ns (problem {:.0} ns \
         inside, {:.0} ns directly)",
        timed_total.as_secs_f64() * 1e3,
        tm.residual_calls,
        per(tm.residual_total, tm.residual_calls),
        per(tm.residual_problem, tm.residual_calls),
        per(direct_res, tm.residual_calls),
        tm.jacobian_calls,
        per(tm.jacobian_total, tm.jacobian_calls),
        per(tm.jacobian_problem, tm.jacobian_calls),
        per(direct_jac, tm.jacobian_calls),
    );
    let cb = tm.residual_total + tm.jacobian_total;
    let prob = direct_res + direct_jac;
    eprintln!(
        "  callbacks {:.1} % of the timed run; problem functions alone {:.1} % of an untimed \
         run; IDA + wrapper the remaining {:.1} %",
        100.0 * cb.as_secs_f64() / timed_total.as_secs_f64(),
        100.0 * prob.as_secs_f64() / total.as_secs_f64(),
        100.0 * (1.0 - prob.as_secs_f64() / total.as_secs_f64()),
    );
}

fn main() {
    overhead_report();
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .configure_from_args();
    c.bench_function("ida_robertson_4e10_rtol1e-6", |b| b.iter(run));
    c.final_summary();
}
