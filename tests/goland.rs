//! The Goland-type cantilever (cases/goland-wing.toml) flutters at a speed that
//! converges with the chordwise lattice.
mod common;

use wingdyn::case::{Case, CaseFile, Initial, Overrides};
use wingdyn::coupling::Scheme;
use wingdyn_aero::TimeConfig;

/// The bundled wing at `nc` chordwise panels and aero step c / (nc U), flying at
/// `speed` with no incidence and a flat wake 30 chords long, strongly coupled,
/// started moving in its first mode.
fn goland(nc: usize, speed: f64) -> Case {
    let path = format!("{}/cases/goland-wing.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path).expect("bundled case");
    let mut c = Case::from_toml(&text).expect("valid bundled case");
    let a = c.aero.as_mut().expect("[aero]");
    let chord = 1.8288;
    a.surface.nc = nc;
    a.surface.incidence_deg = 0.0;
    a.wake =
        toml::from_str(&format!("kind = \"prescribed\"\nmax_rows = {}", 30 * nc)).expect("wake");
    let dt = chord / (nc as f64 * a.flow.speed);
    a.time = TimeConfig {
        dt: Some(dt),
        ..TimeConfig::default()
    };
    c.solver.output_dt = chord / (4.0 * a.flow.speed);
    c.solver.t_end = 250.0 * c.solver.output_dt;
    c.coupling.scheme = Scheme::Strong;
    c.coupling.spin_up = 0;
    c.coupling.wake_every = 0;
    c.initial = Initial::ModalVelocity {
        mode: 1,
        rate: 0.01,
    };
    let mut file = CaseFile::Structure(c);
    Overrides {
        speed: Some(speed),
        ..Overrides::default()
    }
    .apply(&mut file)
    .expect("--speed");
    match file {
        CaseFile::Structure(c) => c,
        CaseFile::Aerodynamic(_) => unreachable!("coupled"),
    }
}

/// Growth rate (1/s) and frequency (Hz) of the flutter mode (the least damped of the
/// two modes with the largest amplitudes) in the first two modal amplitudes after the
/// first 30 % of the run, by the matrix pencil of `wingdyn identify` (order 8).
fn growth(case: &Case) -> (f64, f64) {
    common::modal_poles(case, 2, 0.3, Some(8))[..2]
        .iter()
        .copied()
        .fold(
            (f64::NEG_INFINITY, 0.0),
            |a, b| if b.0 > a.0 { b } else { a },
        )
}

/// Flutter speed (m/s) and frequency (Hz) of the lattice with `nc` chordwise panels:
/// growth rates at `lo` and `hi` m/s (two runs in parallel), interpolated to zero.
fn flutter_speed(nc: usize, lo: f64, hi: f64) -> (f64, f64) {
    let (g_lo, g_hi) = std::thread::scope(|s| {
        let a = s.spawn(|| growth(&goland(nc, lo)));
        let b = growth(&goland(nc, hi));
        (a.join().expect("run"), b)
    });
    eprintln!("{nc} x 16: {lo} m/s: {g_lo:?}, {hi} m/s: {g_hi:?} (1/s, Hz)");
    let ((g_lo, f_lo), (g_hi, f_hi)) = (g_lo, g_hi);
    assert!(
        g_lo < 0.0 && g_hi > 0.0,
        "{nc} x 16 does not flutter between {lo} and {hi} m/s"
    );
    let x = g_lo / (g_lo - g_hi);
    (lo + x * (hi - lo), f_lo + x * (f_hi - f_lo))
}

/// Reference: the UVLM's own convergence with the chordwise panels. With 16 spanwise
/// panels, the flutter speed moves by 6.4 % from 4 to 8 chordwise panels (133.4 to
/// 141.9 m/s, docs/stability.md) and by 1.3 % from 8 to 12 (143.8 m/s): with
/// uniform chordwise panels the flutter speed converges about as nc^-2 (the linear
/// analysis's study to 24 panels in docs/stability.md), 4 panels 7.8 % below the
/// limit. The test asserts the 8 -> 12 change below 2 % (the bound,
/// which the 4 -> 8 step does not meet) and the flutter frequency near 11 Hz (Goland's
/// 11.25 Hz by strip theory; torsion at 14.2 Hz instead of Goland's 15.2 Hz lowers
/// both).
#[test]
fn goland_flutter_speed_converges_with_the_chordwise_lattice() {
    let (u8, f8) = flutter_speed(8, 135.0, 145.0);
    let (u12, f12) = flutter_speed(12, 135.0, 145.0);
    eprintln!("flutter: 8 x 16 {u8:.2} m/s {f8:.3} Hz, 12 x 16 {u12:.2} m/s {f12:.3} Hz");
    assert!((u12 / u8 - 1.0).abs() < 0.02, "{u8} vs {u12} m/s");
    assert!(
        u12 > u8,
        "the flutter speed rises with the chordwise panels"
    );
    for f in [f8, f12] {
        assert!((f / 11.0 - 1.0).abs() < 0.05, "flutter frequency {f} Hz");
    }
}

/// The linear analysis against the time marching it linearizes, on the 4 x 16
/// lattice at zero incidence (a 120-row prescribed wake, strong coupling), at
/// 110, 125 and 140 m/s. The first two aeroelastic modes by the matrix pencil of
/// `wingdyn identify` on the modal amplitudes (order 8) against the linear roots of
/// the same branches (matched by frequency). The bounds: zeta within 0.003,
/// frequency within 0.5 %.
#[test]
fn linear_analysis_matches_the_time_marching() {
    use wingdyn::analysis::stability::{Discrete, ModelBuilder};
    let speeds = [110.0, 125.0, 140.0];
    let marched: Vec<Vec<(f64, f64)>> = std::thread::scope(|s| {
        let runs: Vec<_> = speeds
            .iter()
            .map(|&u| s.spawn(move || common::modal_poles(&goland(4, u), 2, 0.3, Some(8))))
            .collect();
        runs.into_iter().map(|r| r.join().expect("run")).collect()
    });
    let case = goland(4, 125.0);
    let plan = wingdyn::case::Plan::from_case(&case).expect("plan");
    let (Some(st), Some(ae)) = (plan.structure(), plan.coupled_aero()) else {
        panic!("a coupled case");
    };
    let builder = ModelBuilder::new(st, ae, 6, None).expect("builder");
    let (u0, rho) = builder.case_flow();
    let model = builder.at(u0, rho).expect("model");
    assert!(!model.loaded, "no steady load at zero incidence");
    for (&u, found) in speeds.iter().zip(&marched) {
        let disc = Discrete::new(&model, u, rho).expect("structure");
        for start in &disc.in_vacuo[..2] {
            let r = disc.root(&model, *start);
            let (g, f) = found
                .iter()
                .copied()
                .min_by(|a, b| {
                    (a.1 - r.frequency_hz())
                        .abs()
                        .total_cmp(&(b.1 - r.frequency_hz()).abs())
                })
                .expect("an identified mode");
            let w = 2.0 * std::f64::consts::PI * f;
            let zeta = -g / g.hypot(w);
            eprintln!(
                "{u} m/s: linear zeta {:.5} f {:.4} Hz; marched zeta {zeta:.5} f {f:.4} Hz",
                r.damping_ratio(),
                r.frequency_hz()
            );
            assert!((zeta - r.damping_ratio()).abs() < 3e-3, "zeta at {u} m/s");
            assert!(
                (f / r.frequency_hz() - 1.0).abs() < 5e-3,
                "frequency at {u} m/s"
            );
        }
    }
}
