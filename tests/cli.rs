//! The `check` command: a valid case is summarized (its prescribed motion included),
//! an invalid one exits non-zero with the error naming the field.
use std::process::Command;

fn wingdyn(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run wingdyn")
}

#[test]
fn check_summarizes_the_prescribed_motion() {
    let o = wingdyn(&["check", "cases/shaken-pendulum.toml"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("degrees of freedom 1"), "{out}");
    assert!(
        out.contains("root motion: rigid about [0.0, 0.0, 0.0]: x sine 0.2 at 1.0000 Hz"),
        "{out}"
    );
}

#[test]
fn check_lists_the_drives() {
    let o = wingdyn(&["check", "cases/driven-cart-pendulum.toml"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("degrees of freedom 2 of the joints, 1 driven"),
        "{out}"
    );
    assert!(
        out.contains("drive shaker: x sine 0.2 at 1.0000 Hz"),
        "{out}"
    );
}

#[test]
fn check_names_the_bad_field() {
    let dir = std::env::temp_dir().join(format!("wingdyn-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/shaken-pendulum.toml"
    ))
    .expect("case")
    .replace("omega = 6.283185307179586", "omega = -1.0");
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).expect("write");
    let o = wingdyn(&["check", path.to_str().expect("utf-8 path")]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("motion.x.omega") && err.contains(">= 0"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `--formulation` takes the names the case files and the output use.
#[test]
fn formulation_flag_uses_the_case_file_names() {
    let out = std::env::temp_dir().join(format!("wingdyn-cli-f-{}.h5", std::process::id()));
    let o = wingdyn(&[
        "run",
        "cases/shaken-pendulum.toml",
        "--formulation",
        "index-1",
        "--t-end",
        "0.1",
        "--quiet",
        "-o",
        out.to_str().expect("utf-8 path"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = wingdyn(&[
        "run",
        "cases/shaken-pendulum.toml",
        "--formulation",
        "index-2",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("index-1") && err.contains("index-3"), "{err}");
    std::fs::remove_file(&out).ok();
}

/// The coupling guard's warning reaches stderr whether or not a progress bar is
/// drawn (here stderr is a pipe, so the bar is hidden), and the file keeps it: the
/// Goland-type wing loosely coupled at 140 m/s trips the guard at t = 0.091 s
/// (docs/coupling.md), within the 40 aero steps run here.
#[test]
fn guard_warning_reaches_stderr_and_the_file() {
    let out = std::env::temp_dir().join(format!("wingdyn-cli-guard-{}.h5", std::process::id()));
    let o = wingdyn(&[
        "run",
        "cases/goland-wing.toml",
        "--coupling",
        "loose",
        "--t-end",
        "0.13062857142857144",
        "-o",
        out.to_str().expect("utf-8 path"),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("warning: coupling guard at t = 0.0914 s"),
        "{err}"
    );
    #[cfg(feature = "hdf5")]
    {
        let f = hdf5::File::open(&out).expect("file");
        let w = f
            .group("diagnostics")
            .and_then(|g| g.attr("warnings"))
            .and_then(|a| a.read_scalar::<hdf5::types::VarLenUnicode>())
            .expect("warnings attribute");
        assert!(w.as_str().contains("Nyquist"), "{}", w.as_str());
    }
    std::fs::remove_file(&out).ok();
    std::fs::remove_file(out.with_extension("xdmf")).ok();
}

/// `wingdyn identify` on the bundled slider-spring run: after its step force the
/// block rings about its new equilibrium. Reference: the case's closed form,
/// omega_n = sqrt(k / m) = 10 rad/s and zeta = c / (2 sqrt(k m)) = 0.01, so the
/// damped frequency is 10 sqrt(1 - 1e-4) / 2 pi Hz. Tolerance 1e-5 relative
/// (frequency) and 1e-5 absolute (zeta): Dopri5 at rtol 1e-9, 400 records of a
/// linear response.
#[cfg(feature = "hdf5")]
#[test]
fn identify_finds_the_slider_springs_damping() {
    let dir = std::env::temp_dir().join(format!("wingdyn-identify-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let out = dir.join("slider.h5");
    let out = out.to_str().expect("utf-8 path");
    let o = wingdyn(&["run", "cases/slider-spring.toml", "-o", out, "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let args = [
        "identify",
        out,
        "--channel",
        "structure/joint_angles:0",
        "--from",
        "1",
    ];
    let o = wingdyn(&[&args[..], &["--json"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let mode = &v["result"]["modes"][0];
    let f = mode["frequency_hz"].as_f64().expect("frequency");
    let zeta = mode["damping_ratio"].as_f64().expect("damping");
    let want = 10.0 * (1.0 - 1e-4_f64).sqrt() / (2.0 * std::f64::consts::PI);
    assert!((f / want - 1.0).abs() < 1e-5, "{f} Hz vs {want}");
    assert!((zeta - 0.01).abs() < 1e-5, "zeta {zeta}");
    // The table names the channel; a channel that is not a history is refused.
    let o = wingdyn(&args);
    assert!(String::from_utf8_lossy(&o.stdout).contains("structure/joint_angles:0"));
    let o = wingdyn(&["identify", out, "--channel", "structure/nothing"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("structure/nothing") && err.contains("no dataset"),
        "{err}"
    );
}

/// A coupled run that fails at its first step reports its own cause, not the XDMF
/// file it could not write for lack of records (exit 1, the HDF5 file kept).
#[cfg(feature = "hdf5")]
#[test]
fn a_run_failing_at_its_start_reports_its_cause() {
    let dir = std::env::temp_dir().join(format!("wingdyn-cause-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/typical-section.toml"
    ))
    .expect("case")
    // Valid (1/2 rho U^2 is finite), but the wake panels it sheds in one step are
    // 1e150 m long and the first step's loads of order 1e300 N: the first coupled step
    // fails (in the aerodynamics where the kernel overflows to NaN, else in the
    // structure).
    .replace("speed = 50.0", "speed = 1e150");
    let case = dir.join("fast.toml");
    std::fs::write(&case, text).expect("write case");
    let out = dir.join("fast.h5");
    let o = wingdyn(&[
        "run",
        case.to_str().expect("utf-8"),
        "-o",
        out.to_str().expect("utf-8"),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("failed at t = 0"), "{err}");
    assert!(!err.contains("error: cannot write"), "{err}");
    assert!(out.exists());
}

/// An existing output file is not overwritten without `--force` (refused, the file
/// untouched), is with it, and the output never goes onto the case file.
#[cfg(feature = "hdf5")]
#[test]
fn existing_output_needs_force_and_the_case_file_is_never_written() {
    let dir = std::env::temp_dir().join(format!("wingdyn-force-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let out = dir.join("kept.h5");
    std::fs::write(&out, b"not yet a wingdyn file").expect("write");
    let o = out.to_str().expect("utf-8");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "run",
            "cases/slider-spring.toml",
            "--t-end",
            "0.1",
            "--quiet",
            "-o",
            o,
        ];
        args.extend_from_slice(extra);
        wingdyn(&args)
    };
    let refused = run(&[]);
    assert!(!refused.status.success());
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains("exists") && err.contains("--force"), "{err}");
    assert_eq!(
        std::fs::read(&out).expect("read"),
        b"not yet a wingdyn file"
    );
    let forced = run(&["--force"]);
    assert!(
        forced.status.success(),
        "{}",
        String::from_utf8_lossy(&forced.stderr)
    );
    assert!(std::fs::metadata(&out).expect("file").len() > 1000);
    let case = dir.join("case.toml");
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/cases/slider-spring.toml"),
        &case,
    )
    .expect("copy");
    let c = case.to_str().expect("utf-8");
    let onto = wingdyn(&["run", c, "--quiet", "--force", "-o", c]);
    assert!(!onto.status.success());
    assert!(String::from_utf8_lossy(&onto.stderr).contains("onto the case file"));
    assert!(std::fs::read_to_string(&case)
        .expect("case")
        .contains("slider-spring"));
}

/// A case without `[output]` writes beside the working directory under its own name
/// (here an aerodynamics-only one), and `--backend rk4` says which step it takes.
#[cfg(feature = "hdf5")]
#[test]
fn default_output_is_named_after_the_case_and_rk4_names_its_step() {
    let dir = std::env::temp_dir().join(format!("wingdyn-cli-default-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let case = dir.join("impulsive.toml");
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/cases/aero-ar4-impulsive.toml"),
        &case,
    )
    .expect("copy");
    let o = Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(["run", "impulsive.toml", "--quiet"])
        .current_dir(&dir)
        .output()
        .expect("run wingdyn");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.join("impulsive.h5").exists(), "no impulsive.h5");
    assert!(!dir.join("wingdyn.h5").exists());
    let out = dir.join("slider.h5");
    let o = wingdyn(&[
        "run",
        "cases/slider-spring.toml",
        "--backend",
        "rk4",
        "--quiet",
        "-o",
        out.to_str().expect("utf-8"),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("--backend rk4 steps at dt = 0.0001 s"),
        "{err}"
    );
    // The run's wall time to its last record in the file covers the last record's
    // own time stamp (the last block is written after it).
    let f = hdf5::File::open(&out).expect("slider.h5");
    let stamps = f
        .dataset("diagnostics/wall_time")
        .and_then(|d| d.read_raw::<f64>())
        .expect("wall_time");
    let written = f
        .group("diagnostics")
        .and_then(|g| g.attr("wall_time_written"))
        .and_then(|a| a.read_scalar::<f64>())
        .expect("wall_time_written");
    let last = stamps.last().copied().expect("records");
    assert!(
        written.is_finite() && written >= last,
        "{written} against {last}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
