//! The seed's wing, 10 s of free vibration after a released tip load (structure
//! only), with Dopri5 at rtol 1e-8: joint coordinates over the full 10 s, index-1 over
//! 1 s (its 104 x 104 augmented solve per evaluation, a sparse LU refactored each
//! time, makes it several times dearer per simulated second).
//! The real-time factor is simulated time / wall time. Andrews' squeezer
//! (`cases/andrews-squeezer.toml`, 0.03 s) with the natural-coordinate pairs at the
//! tolerance each needs for about six correct digits (tests/squeezer.rs).
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use wingdyn::case::{BackendConfig, Case};
use wingdyn::formulation::FormulationKind;
use wingdyn::run::run_case;
use wingdyn::run::{Record, Sink};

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

/// The paper wing linearized about its static equilibrium,
/// `theta'' = -M_bar^-1 K_bar (theta - theta_eq)`, from the same released-load start:
/// the same ten modes and amplitudes, so Dopri5 takes about the same steps, but each
/// evaluation is a 10 x 10 matrix-vector product (about 30 ns). Its time is the floor
/// of the integrator's own work at this step count, whatever the structure costs.
#[derive(Clone)]
struct LinearWing {
    a: Vec<f64>,
    d: usize,
}

impl wingdyn::solver::Problem for LinearWing {
    fn dim(&self) -> usize {
        2 * self.d
    }
    fn form(&self) -> wingdyn::solver::Form {
        wingdyn::solver::Form::Explicit
    }
    fn rhs(
        &mut self,
        _t: f64,
        y: &[f64],
        f: &mut [f64],
    ) -> Result<(), wingdyn::solver::ProblemError> {
        let d = self.d;
        let (x, v) = y.split_at(d);
        f[..d].copy_from_slice(v);
        for i in 0..d {
            let row = &self.a[i * d..(i + 1) * d];
            f[d + i] = -row.iter().zip(x).map(|(a, x)| a * x).sum::<f64>();
        }
        Ok(())
    }
}

fn linear_wing() -> (LinearWing, Vec<f64>) {
    use faer::linalg::solvers::Solve;
    use wingdyn::formulation::JointCoordinates;
    let case = paper_wing();
    let (model, _) = case.model().expect("model");
    let theta0 = wingdyn::case::initial_theta(&case, &model).expect("start");
    let mut jc = JointCoordinates::new(model).expect("tree");
    let eq = wingdyn::formulation::statics::static_equilibrium(&mut jc).expect("equilibrium");
    let d = eq.len();
    let (mbar, k) = wingdyn::formulation::statics::linearization(&mut jc, &eq);
    let a = mbar.llt(faer::Side::Lower).expect("M_bar > 0").solve(&k);
    let a: Vec<f64> = (0..d * d).map(|i| a[(i / d, i % d)]).collect();
    let mut y0: Vec<f64> = theta0.iter().zip(&eq).map(|(t, e)| t - e).collect();
    y0.extend(vec![0.0; d]);
    (LinearWing { a, d }, y0)
}

/// What 1000 x real time would leave room for: the run at rtol 1e-8 with the
/// integrator alone (the linearized wing) and with the ten `sin_cos` of the joint
/// angles alone, per evaluation of the nonlinear run (111 770 evaluations).
fn floor(c: &mut Criterion) {
    use wingdyn::solver::solve;
    let mut g = c.benchmark_group("paper_wing_floor");
    g.sample_size(20);
    let t_out: Vec<f64> = (1..=1000).map(|i| i as f64 * 0.01).collect();
    let (wing, y0) = linear_wing();
    let method = wingdyn::rk::Dopri5::new(1e-8, 1e-10);
    let stats = solve(&method, wing.clone(), 0.0, &y0, &t_out, false)
        .expect("linear run")
        .stats;
    eprintln!(
        "linearized wing, Dopri5 rtol 1e-8, 10 s: {} steps, {} evaluations",
        stats.steps, stats.rhs_evals
    );
    g.bench_function("linearized_wing_dopri5_rtol1e-8_10s", |b| {
        b.iter_batched(
            || wing.clone(),
            |p| solve(&method, p, 0.0, &y0, &t_out, false).expect("run"),
            criterion::BatchSize::LargeInput,
        )
    });
    let angles: Vec<f64> = (0..10).map(|i| 0.01 * i as f64).collect();
    g.bench_function("ten_sincos_x_111770", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for e in 0..111_770u32 {
                for a in &angles {
                    let (s, c) = black_box(a + e as f64 * 1e-9).sin_cos();
                    acc += s + c;
                }
            }
            acc
        })
    });
    g.finish();
}

/// Andrews' squeezer at about six significant correct digits for each pair (the
/// tolerances of the digits table in docs/structure.md): index-1 / Dopri5 at 1e-6
/// (6.05 digits), index-3 generalized-alpha at 1e-12 (6.19), GGL / IDA at 1e-8 (6.11).
fn squeezer(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut g = c.benchmark_group("andrews_squeezer_six_digits");
    g.sample_size(10);
    let base = Case::from_toml(include_str!("../cases/andrews-squeezer.toml")).expect("case");
    let mut pairs = vec![
        (
            "index1_dopri5_rtol1e-6",
            FormulationKind::Index1 {
                alpha: 0.0,
                beta: 0.0,
                projection: true,
            },
            BackendConfig::Dopri5 {
                rtol: 1e-6,
                atol: 1e-6,
            },
        ),
        (
            "index3_generalized_alpha_rtol1e-12",
            FormulationKind::Index3,
            BackendConfig::GeneralizedAlpha {
                dt: None,
                rho_inf: 0.5,
                rtol: Some(1e-12),
                atol: Some(1e-12),
                project_velocities: false,
            },
        ),
    ];
    if cfg!(feature = "ida") {
        pairs.push((
            "ggl_ida_rtol1e-8",
            FormulationKind::Ggl,
            BackendConfig::Ida {
                rtol: 1e-8,
                atol: 1e-8,
                max_order: 5,
            },
        ));
    }
    for (name, formulation, backend) in pairs {
        let mut case = base.clone();
        case.solver.formulation = formulation;
        case.solver.backend = backend;
        g.bench_function(name, |b| {
            b.iter(|| run_case(&case, &mut Discard).expect("run"))
        });
    }
    g.finish();
}

criterion_group!(benches, structure, floor, squeezer);
criterion_main!(benches);
