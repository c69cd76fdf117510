//! Helpers shared by the integration tests.
#![allow(dead_code)]

use wingdyn_aero::{AeroConfig, StepLoads, UvlmSolver, WakeConfig};

/// Rectangular flat wing, chord 1 m, U = 10 m/s, prescribed wake, no wake output.
pub fn rect(ar: f64, nc: usize, ns: usize, alpha_deg: f64) -> AeroConfig {
    let mut cfg = AeroConfig::default();
    cfg.surface.span = ar;
    cfg.surface.nc = nc;
    cfg.surface.ns = ns;
    cfg.surface.incidence_deg = alpha_deg;
    cfg.wake = WakeConfig::Prescribed {
        max_rows: None,
        shed_fraction: 0.25,
    };
    cfg.output.wake_every = 0;
    cfg
}

/// Steady vortex-lattice solution with a flat wake 1e5 m long.
pub fn steady(cfg: &AeroConfig) -> StepLoads {
    let mesh = wingdyn_aero::build_mesh(cfg).unwrap();
    UvlmSolver::from_config(cfg)
        .unwrap()
        .solve_steady(&mesh.nodes, 1e5)
        .unwrap()
}

/// Amplitude and phase of y(t) = A sin(omega t + phase) + ... by Fourier projection over
/// the last `n` samples (a whole number of periods).
pub fn harmonic_fit(t: &[f64], y: &[f64], omega: f64, n: usize) -> (f64, f64) {
    let m = t.len();
    let (mut a, mut b) = (0.0, 0.0);
    for k in m - n..m {
        a += y[k] * (omega * t[k]).sin();
        b += y[k] * (omega * t[k]).cos();
    }
    a *= 2.0 / n as f64;
    b *= 2.0 / n as f64;
    ((a * a + b * b).sqrt(), b.atan2(a))
}
pub mod vortex_sets;
