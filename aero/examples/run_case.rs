//! Run an aero-only case file and print a summary:
//! `cargo run --release -p wingdyn-aero --example run_case -- cases/aero-ar4-impulsive.toml`
use std::time::Instant;

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: run_case CASE.toml");
        std::process::exit(2);
    };
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("{path}: {e}");
            std::process::exit(1);
        }
    };
    let result = wingdyn_aero::AeroConfig::from_case_str(&text).and_then(|cfg| {
        let t0 = Instant::now();
        wingdyn_aero::run_prescribed(&cfg).map(|h| (h, t0.elapsed()))
    });
    match result {
        Ok((h, el)) => {
            let n = h.time.len();
            let max =
                h.cl.iter()
                    .skip(1)
                    .fold(f64::NEG_INFINITY, |m, c| m.max(*c));
            let min = h.cl.iter().skip(1).fold(f64::INFINITY, |m, c| m.min(*c));
            println!(
                "{path}: {n} steps of {:.4} s in {:.2} s; CL final {:.4}, min {:.4}, max {:.4}; CDi final {:.5}; Cm final {:.4}; wake rows {}",
                h.dt,
                el.as_secs_f64(),
                h.cl[n - 1],
                min,
                max,
                h.cdi[n - 1],
                h.cm[n - 1],
                h.wake.last().map_or(0, |w| w.rows)
            );
        }
        Err(e) => {
            eprintln!("{path}: {e}");
            std::process::exit(1);
        }
    }
}
