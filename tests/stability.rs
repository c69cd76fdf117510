//! The linear stability analysis: its branch roots against the dense eigenvalues of
//! the whole coupled state space, and `wingdyn stability` end to end (table, JSON,
//! HDF5, plot) with its refusals of bad input.
mod common;

use std::process::Command;

use wingdyn::analysis::stability::{parse_speeds, sweep, Discrete, ModelBuilder};
use wingdyn::case::{Case, Plan};
use wingdyn::case::{CaseFile, Overrides};

fn wingdyn(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run wingdyn")
}

fn section_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/typical-section.toml"
    ))
    .expect("bundled case")
}

/// The typical section on a 4 x 8 lattice with a 40-row wake (388 states in all),
/// small enough for the dense eigenvalues.
fn small_section() -> Case {
    let text = section_text()
        .replace("\nnc = 8", "\nnc = 4")
        .replace("\nns = 16", "\nns = 8")
        .replace("max_rows = 240", "max_rows = 40")
        .replace("\ndt = 0.0025", "\ndt = 0.005")
        .replace("output_dt = 0.0025", "output_dt = 0.005");
    Case::from_toml(&text).expect("valid case")
}

/// The branch roots (the p-k iteration on the structure with the aero states
/// eliminated by the wake's geometric series) are eigenvalues of the full coupled
/// discrete system: each within 1e-9 of one of its 388 dense eigenvalues (the
/// iteration stops at 1e-10 in z; the dense eigenvalues carry round-off of ~1e-12).
#[test]
fn branch_roots_are_eigenvalues_of_the_whole_coupled_system() {
    let case = small_section();
    let plan = Plan::from_case(&case).expect("plan");
    let (Some(s), Some(a)) = (plan.structure(), plan.coupled_aero()) else {
        panic!("a coupled case");
    };
    let builder = ModelBuilder::new(s, a, 2, None).expect("builder");
    let (u, rho) = builder.case_flow();
    let model = builder.at(u, rho).expect("model");
    let disc = Discrete::new(&model, u, rho).expect("structure");
    let dense = disc.dense_eigenvalues(&model).expect("dense");
    assert_eq!(dense.len(), 4 + model.aero_states);
    for start in &disc.in_vacuo {
        let root = disc.root(&model, *start);
        assert!(root.converged);
        let gap = dense
            .iter()
            .map(|z| (z - root.z).norm())
            .fold(f64::INFINITY, f64::min);
        eprintln!(
            "root z = {} (zeta {:.4}): nearest dense eigenvalue {gap:.1e} away",
            root.z,
            root.damping_ratio()
        );
        assert!(
            gap < 1e-9,
            "root {} is {gap:e} from the dense eigenvalues",
            root.z
        );
    }
    // And no dense eigenvalue outside the unit circle that the branches missed.
    let unstable = dense.iter().filter(|z| z.norm() > 1.0 + 1e-9).count();
    let unstable_branches = disc
        .in_vacuo
        .iter()
        .filter(|s| disc.root(&model, **s).z.norm() > 1.0 + 1e-9)
        .count();
    assert_eq!(unstable, 2 * unstable_branches, "conjugate pairs");
}

#[test]
fn speed_lists_and_ranges_parse_and_bad_ones_are_refused() {
    assert_eq!(
        parse_speeds("10:20:5").expect("range"),
        vec![10.0, 15.0, 20.0]
    );
    assert_eq!(parse_speeds("1:2:0.1").expect("range").len(), 11);
    assert_eq!(parse_speeds("30,40.5").expect("list"), vec![30.0, 40.5]);
    for (bad, says) in [
        ("", "comma-separated"),
        ("10:5:1", "LAST >= FIRST"),
        ("10:20:0", "STEP > 0"),
        ("10:20", "three numbers"),
        ("-5,10", "positive"),
        ("0", "positive"),
        ("20,10", "increasing"),
        ("abc", "comma-separated"),
        ("1:1e9:1", "at most"),
    ] {
        let e = parse_speeds(bad).expect_err(bad).to_string();
        assert!(e.contains("--speed") && e.contains(says), "{bad}: {e}");
    }
}

/// (The file and the plot need the `plot` feature, which brings `hdf5`.)
#[cfg(feature = "plot")]
#[test]
fn stability_writes_table_json_file_and_plot() {
    let dir = std::env::temp_dir().join(format!("wingdyn-stability-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let h5 = dir.join("ts.h5");
    let png = dir.join("ts.png");
    let (h5s, pngs) = (h5.to_str().expect("utf-8"), png.to_str().expect("utf-8"));
    let o = wingdyn(&[
        "stability",
        "cases/typical-section.toml",
        "--speed",
        "48:60:2",
        "--modes",
        "2",
        "-o",
        h5s,
        "--plot",
        pngs,
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("flutter onset: branch 2"), "{out}");
    assert!(png.exists() && h5.exists());
    // Not overwritten without --force.
    let again = wingdyn(&[
        "stability",
        "cases/typical-section.toml",
        "--speed",
        "50",
        "-o",
        h5s,
    ]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    let j = wingdyn(&[
        "stability",
        "cases/typical-section.toml",
        "--speed",
        "48:60:2",
        "--modes",
        "2",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).expect("JSON");
    let sweep = &v["sweeps"][0];
    assert_eq!(sweep["speeds"].as_array().map(Vec::len), Some(7));
    assert_eq!(sweep["branches"].as_array().map(Vec::len), Some(2));
    let c = &sweep["crossings"][0];
    assert_eq!(c["kind"], "flutter");
    let speed = c["speed"].as_f64().expect("speed");
    assert!((52.0..56.0).contains(&speed), "{speed}");
    {
        let f = hdf5::File::open(&h5).expect("open");
        let g = f.group("stability").expect("/stability");
        let speeds: Vec<f64> = g
            .dataset("speeds")
            .expect("speeds")
            .read_raw()
            .expect("read");
        assert_eq!(speeds.len(), 7);
        let ev = g.dataset("eigenvalues").expect("eigenvalues");
        assert_eq!(ev.shape(), vec![7, 2, 2]);
        let vec = g.dataset("eigenvectors").expect("eigenvectors");
        assert_eq!(vec.shape(), vec![7, 2, 4, 2]);
        let cs: Vec<f64> = g
            .dataset("crossings/speed")
            .expect("crossings")
            .read_raw()
            .expect("read");
        assert!((cs[0] - speed).abs() < 1e-9);
        assert!(g.dataset("reference/nodes").is_ok());
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Each bad input is refused before any work, naming the flag and what is allowed.
#[test]
fn bad_stability_input_is_refused_by_name() {
    for (args, says) in [
        (vec!["--speed=-3"], "--speed"),
        (vec!["--speed", "50", "--modes", "9"], "--modes"),
        (vec!["--speed", "50", "--modes", "0"], "--modes"),
        (vec!["--speed", "50", "--density", "0"], "--density"),
        (vec!["--speed", "50", "--wake-rows", "0"], "--wake-rows"),
        (vec!["--speed", "50", "--height", "1.0"], "--height"),
        (vec!["--speed", "50", "--height=-1"], "--height"),
    ] {
        let mut all = vec!["stability", "cases/typical-section.toml"];
        all.extend(args.iter());
        let o = wingdyn(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} ran");
        assert!(err.contains(says), "{args:?}: {err}");
    }
    for (case, says) in [
        ("cases/cantilever.toml", "coupled case"),
        ("cases/aero-ar4-impulsive.toml", "coupled case"),
    ] {
        let o = wingdyn(&["stability", case, "--speed", "50"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(says), "{case}: {err}");
    }
}

/// A lattice too large for the dense wake matrices is refused with the estimate.
#[test]
fn a_wake_too_large_for_the_analysis_is_refused() {
    let o = wingdyn(&[
        "stability",
        "cases/typical-section.toml",
        "--speed",
        "50",
        "--wake-rows",
        "2000000",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("--wake-rows") && err.contains("GB"), "{err}");
}

/// Past the divergence speed there is no static aeroelastic shape: a clear error.
#[test]
fn no_reference_past_divergence_is_an_error() {
    let o = wingdyn(&[
        "stability",
        "cases/paper-wing-heave-ground.toml",
        "--speed",
        "1500",
        "--modes",
        "2",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("no static aeroelastic equilibrium at 1500 m/s"),
        "{err}"
    );
}

/// The `[stability]` table is checked with the case (`wingdyn check` refuses what the
/// command would), each error naming its field.
#[test]
fn the_stability_table_is_checked_with_the_case() {
    let goland = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/goland-wing.toml"
    ))
    .expect("bundled case");
    let plan_of = |text: &str| {
        Case::from_toml(text)
            .map_err(|e| e.to_string())
            .and_then(|c| Plan::from_case(&c).map(|_| ()).map_err(|e| e.to_string()))
    };
    plan_of(&goland).expect("the bundled table is valid");
    for (from, to, says) in [
        (
            "speeds = \"110:160:2.5\"",
            "speeds = \"160:110:2.5\"",
            "stability.speeds",
        ),
        (
            "speeds = \"110:160:2.5\"",
            "speeds = [120.0, 110.0]",
            "stability.speeds",
        ),
        ("modes = 4", "modes = 400", "stability.modes"),
        ("modes = 4", "modes = 0", "stability.modes"),
        ("\"free\"]", "\"ground\"]", "stability.heights"),
        (
            "heights = [0.4572,",
            "heights = [-1.0,",
            "stability.heights",
        ),
        (
            "modes = 4",
            "modes = 4\ndensities = [0.0]",
            "stability.densities",
        ),
        ("modes = 4", "modes = 4\nmach = 0.3", "mach"),
    ] {
        let text = goland.replace(from, to);
        assert_ne!(text, goland, "{from}");
        let e = plan_of(&text).expect_err(to);
        assert!(e.contains(says), "{to}: {e}");
    }
    let section = section_text() + "\n[stability]\nheights = [1.0]\n";
    let e = plan_of(&section).expect_err("heights on a [system]");
    assert!(
        e.contains("stability.heights") && e.contains("[system]"),
        "{e}"
    );
    let cantilever = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/cantilever.toml"
    ))
    .expect("bundled case")
        + "\n[stability]\nmodes = 2\n";
    let e = plan_of(&cantilever).expect_err("no air");
    assert!(e.contains("stability") && e.contains("[aero]"), "{e}");
}

/// The bundled Goland-type case's table runs as written: five sweeps, flutter at
/// each, falling towards the ground (docs/stability.md's table).
#[test]
fn the_bundled_table_sweeps_heights() {
    let o = wingdyn(&[
        "stability",
        "cases/goland-wing.toml",
        "--json",
        "--modes",
        "2",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let sweeps = v["sweeps"].as_array().expect("sweeps");
    assert_eq!(sweeps.len(), 5);
    let flutter: Vec<f64> = sweeps
        .iter()
        .map(|s| {
            s["crossings"][0]["speed"]
                .as_f64()
                .expect("a flutter speed")
        })
        .collect();
    eprintln!("flutter speeds by height: {flutter:?}");
    assert!(flutter[0] < flutter[1] && flutter[1] < flutter[2] && flutter[2] < flutter[4]);
    assert!(
        (flutter[3] / flutter[4] - 1.0).abs() < 0.01,
        "h/c = 4 within 1 % of free air"
    );
}

/// The bundled paper wing (cases/paper-wing-heave-ground.toml without its heave, a
/// 29-row prescribed wake, strong coupling, 6 s) released from its static shape under
/// gravity into the steady air load, so that it rings about its static aeroelastic
/// shape near the ground: the damping and frequency of its first two modes by
/// `wingdyn identify` (after 1 s) against the linear analysis about that shape, at
/// 70, 100 and 130 m/s. The bounds are 0.003 in zeta and 0.5 % in frequency;
/// measured within 3e-5 and 0.01 % (the ring's amplitude, a few cm at the tip, keeps
/// it linear), so the test holds 5e-4 and 0.1 %.
#[test]
fn linear_analysis_matches_the_paper_wing_near_the_ground() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/paper-wing-heave-ground.toml"
    ))
    .expect("bundled case")
    .replace(
        "[motion]\nkind = \"heave\"\namplitude = 0.1\nomega = 6.283185307179586\nphase = 1.5707963267948966\n",
        "",
    )
    .replace("kind = \"free\"\nfreeze_after = 20", "kind = \"prescribed\"\nmax_rows = 29")
    .replace("scheme = \"loose\"\nextrapolate = true", "scheme = \"strong\"")
    .replace("t_end = 4.0", "t_end = 6.0")
    .replace("wake_every = 1", "wake_every = 0");
    let base = Case::from_toml(&text).expect("valid case");
    assert!(
        matches!(base.motion, wingdyn::model::Motion::Fixed),
        "heave removed"
    );
    let at = |u: f64| -> Case {
        let mut file = CaseFile::Structure(base.clone());
        Overrides {
            speed: Some(u),
            ..Overrides::default()
        }
        .apply(&mut file)
        .expect("--speed");
        match file {
            CaseFile::Structure(c) => c,
            CaseFile::Aerodynamic(_) => unreachable!("coupled"),
        }
    };
    let speeds = [70.0, 100.0, 130.0];
    let marched: Vec<Vec<(f64, f64)>> = std::thread::scope(|s| {
        let runs: Vec<_> = speeds
            .iter()
            .map(|&u| {
                let c = at(u);
                s.spawn(move || common::modal_poles(&c, 2, 1.0 / 6.0, None))
            })
            .collect();
        runs.into_iter().map(|r| r.join().expect("run")).collect()
    });
    let plan = Plan::from_case(&base).expect("plan");
    let (Some(st), Some(ae)) = (plan.structure(), plan.coupled_aero()) else {
        panic!("a coupled case");
    };
    let builder = ModelBuilder::new(st, ae, 6, None).expect("builder");
    let (result, _) = sweep(&builder, &speeds, 1.225, &|| ()).expect("sweep");
    assert!(
        result.per_speed_reference,
        "4 degrees of incidence: a loaded reference"
    );
    for (point, found) in result.points.iter().zip(&marched) {
        for r in &point.roots[..2] {
            let (g, f) = found
                .iter()
                .copied()
                .min_by(|a, b| {
                    (a.1 - r.frequency_hz())
                        .abs()
                        .total_cmp(&(b.1 - r.frequency_hz()).abs())
                })
                .expect("an identified mode");
            let zeta = -g / g.hypot(2.0 * std::f64::consts::PI * f);
            eprintln!(
                "{} m/s: linear zeta {:.5} f {:.4} Hz; marched zeta {zeta:.5} f {f:.4} Hz",
                point.speed,
                r.damping_ratio(),
                r.frequency_hz()
            );
            assert!(
                (zeta - r.damping_ratio()).abs() < 5e-4,
                "zeta at {} m/s",
                point.speed
            );
            assert!(
                (f / r.frequency_hz() - 1.0).abs() < 1e-3,
                "frequency at {} m/s",
                point.speed
            );
        }
    }
}
