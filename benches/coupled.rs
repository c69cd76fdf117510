//! The seed's wing near the ground (cases/paper-wing-heave-ground.toml): 2 s of
//! simulated time, loose coupling, joint coordinates with Dopri5, the default mesh
//! (4 x 12 panels with the mirror half and the ground image), with the full free wake
//! and with the far-wake options: rows older than 20 steps frozen (convected with the
//! free stream, no mutual induction), and the wake truncated at 40 rows. Before the
//! timings it prints the wall time per step against the number of wake rows and the
//! change of the peak lift each option makes. A second group runs the Goland-type
//! wing (cases/goland-wing.toml, 0.5 s at 140 m/s) loosely, linearized and strongly
//! coupled, with Dopri5 and with generalized-alpha at the aero step.
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use wingdyn::case::Case;
use wingdyn::run::run_case;
use wingdyn::run::{Record, Sink};
use wingdyn_aero::WakeConfig;

/// Keeps lift, wake rings and wall time per record.
#[derive(Default)]
struct Trace(Vec<(f64, f64, usize, f64)>);
impl Sink for Trace {
    fn record(&mut self, r: &Record) -> Result<(), String> {
        let a = r.aero.as_ref().map(|a| a.sample).unwrap_or_default();
        self.0.push((r.t, a.lift, a.wake_rings, r.wall));
        black_box(r.t);
        Ok(())
    }
}

fn case(wake: &str) -> Case {
    let text = include_str!("../cases/paper-wing-heave-ground.toml");
    let mut c = Case::from_toml(text).expect("bundled case");
    c.solver.t_end = 2.0;
    if let Some(a) = &mut c.aero {
        a.wake = toml::from_str::<WakeConfig>(wake).expect("wake");
    }
    c
}

const OPTIONS: [(&str, &str); 3] = [
    ("full_free_wake", "kind = \"free\""),
    ("freeze_after_20", "kind = \"free\"\nfreeze_after = 20"),
    ("max_rows_40", "kind = \"free\"\nmax_rows = 40"),
];

fn report() {
    let mut base_peak = f64::NAN;
    for (name, wake) in OPTIONS {
        let mut t = Trace::default();
        let s = run_case(&case(wake), &mut t).expect("run");
        let peak = t.0.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max);
        if base_peak.is_nan() {
            base_peak = peak;
        }
        println!(
            "{name}: wall {:.2} s for 2 s ({} aero steps + 40 spin-up), peak lift {peak:.1} N ({:+.3} % vs full free wake)",
            s.wall,
            t.0.len() - 1,
            100.0 * (peak / base_peak - 1.0)
        );
        // Wall time per step over stretches of 20 steps, against the wake rows.
        let per: Vec<String> =
            t.0.windows(21)
                .step_by(20)
                .map(|w| {
                    let (a, b) = (w[0], w[20]);
                    format!("{} rows: {:.1} ms/step", b.2 / 12, 1e3 * (b.3 - a.3) / 20.0)
                })
                .collect();
        println!("  {}", per.join(", "));
    }
}

fn coupled(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    report();
    let mut g = c.benchmark_group("paper_wing_heave_ground_2s");
    g.sample_size(10);
    for (name, wake) in OPTIONS {
        let cs = case(wake);
        g.bench_function(name, |b| {
            b.iter(|| run_case(&cs, &mut Trace::default()).expect("run"))
        });
    }
    g.finish();
}

fn goland(scheme: wingdyn::coupling::Scheme, backend: Option<&str>) -> Case {
    let text = include_str!("../cases/goland-wing.toml");
    let mut c = Case::from_toml(text).expect("bundled case");
    c.coupling.scheme = scheme;
    c.coupling.wake_every = 0;
    if let Some(b) = backend {
        c.solver.backend =
            wingdyn::case::BackendConfig::from_name(b, (1e-6, 1e-9), 1e-4).expect("backend");
    }
    c
}

fn coupling_schemes(c: &mut Criterion) {
    use wingdyn::coupling::Scheme;
    faer::set_global_parallelism(faer::Par::Seq);
    let mut g = c.benchmark_group("goland_wing_0_5s");
    g.sample_size(10);
    for (name, scheme, backend) in [
        ("loose_dopri5", Scheme::Loose, None),
        ("linearized_dopri5", Scheme::Linearized, None),
        ("strong_dopri5", Scheme::Strong, None),
        ("loose_galpha", Scheme::Loose, Some("generalized-alpha")),
        (
            "linearized_galpha",
            Scheme::Linearized,
            Some("generalized-alpha"),
        ),
    ] {
        let cs = goland(scheme, backend);
        g.bench_function(name, |b| {
            b.iter(|| run_case(&cs, &mut Trace::default()).expect("run"))
        });
    }
    g.finish();
}

criterion_group!(benches, coupled, coupling_schemes);
criterion_main!(benches);
