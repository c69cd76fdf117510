//! Wall-clock timing of the AR 4 reference case (4 x 16 panels, alpha 5 deg, U = 10 m/s,
//! dt = c/(4U)) for the performance notes: `cargo run --release --example timing`.
use std::time::Instant;
use wingdyn_aero::{run_prescribed, AeroConfig, GroundConfig, WakeConfig};

fn case(steps: usize, wake: WakeConfig, ground: Option<f64>) -> AeroConfig {
    let mut cfg = AeroConfig::default();
    cfg.surface.span = 4.0;
    cfg.surface.nc = 4;
    cfg.surface.ns = 16;
    cfg.surface.incidence_deg = 5.0;
    cfg.time.dt = Some(1.0 / 40.0);
    cfg.time.steps = Some(steps);
    cfg.wake = wake;
    cfg.ground = ground.map(|height| GroundConfig { height });
    cfg.output.wake_every = 0;
    cfg
}

fn time(cfg: &AeroConfig, reps: usize) -> (f64, f64) {
    let mut best = f64::INFINITY;
    let mut cl = 0.0;
    for _ in 0..reps {
        let t0 = Instant::now();
        let h = run_prescribed(cfg).expect("run");
        best = best.min(t0.elapsed().as_secs_f64());
        cl = *h.cl.last().unwrap_or(&0.0);
    }
    (best, cl)
}

fn main() {
    println!(
        "kernel ISA: {}, threads: {}",
        wingdyn_aero::kernels::kernel_isa(),
        rayon::current_num_threads()
    );
    let presc = WakeConfig::Prescribed {
        max_rows: None,
        shed_fraction: 0.25,
    };
    let (t, cl) = time(&case(160, presc.clone(), None), 5);
    println!("prescribed 160 steps: {t:.4} s (CL {cl:.4})");
    let (t, cl) = time(&case(160, presc, Some(0.5)), 5);
    println!("prescribed + ground h/c 0.5, 160 steps: {t:.4} s (CL {cl:.4})");
    for steps in [40, 80, 160, 320] {
        let (t, cl) = time(
            &case(steps, WakeConfig::default(), None),
            if steps > 200 { 1 } else { 2 },
        );
        println!("free {steps} steps: {t:.3} s (CL {cl:.4})");
    }
    let (t, cl) = time(&case(160, WakeConfig::default(), Some(0.5)), 1);
    println!("free + ground h/c 0.5, 160 steps: {t:.3} s (CL {cl:.4})");
    let frozen = WakeConfig::Free {
        max_rows: None,
        freeze_after: Some(40),
        shed_fraction: 0.25,
    };
    let (t, cl) = time(&case(160, frozen, None), 2);
    println!("free, frozen after 40 rows, 160 steps: {t:.3} s (CL {cl:.4})");
}
