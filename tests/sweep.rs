//! `wingdyn sweep` and `wingdyn merge` as processes (docs/sweeps.md): a local sweep
//! whose merged summaries equal the same points run one by one with `wingdyn run`,
//! resuming after a killed and a failed point, SIGINT, points refused before any
//! run, bad parameters, folders holding something else, and the Slurm scripts.
#![cfg(all(feature = "hdf5", unix))]
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn wingdyn(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(args)
        .output()
        .expect("start wingdyn")
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wingdyn-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn bundled(name: &str) -> String {
    format!("{}/cases/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn s(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// The gust case shortened to 1.2 s: the gust (front 40 m ahead at 70 m/s) arrives
/// at 0.54 s, so every gradient loads the wing within the run.
const GUST_SHORT: &str = "solver.t_end=1.2";

fn read(file: &Path, name: &str) -> Vec<f64> {
    let f = hdf5::File::open(file).expect("open");
    f.dataset(name)
        .expect(name)
        .read_raw::<f64>()
        .expect("read")
}

fn column(file: &Path, name: &str, col: usize) -> Vec<f64> {
    let f = hdf5::File::open(file).expect("open");
    let a = f.dataset(name).expect(name).read_2d::<f64>().expect("read");
    a.column(col).to_vec()
}

fn strings(file: &Path, name: &str) -> Vec<String> {
    let f = hdf5::File::open(file).expect("open");
    f.dataset(name)
        .expect(name)
        .read_raw::<hdf5::types::VarLenUnicode>()
        .expect("read")
        .iter()
        .map(|v| v.as_str().to_string())
        .collect()
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

fn min(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

/// Three gradients swept locally give, point by point, the lift, root bending
/// moment and tip displacement extremes of three separate `wingdyn run`s of the
/// case edited by hand (the same numbers exactly: the same program on the same case
/// is deterministic), and the merged file links to each point's file.
#[test]
fn merged_summaries_equal_the_single_runs() {
    let d = dir("three");
    let sweep_dir = d.join("sweep");
    let o = wingdyn(&[
        "sweep",
        &bundled("paper-wing-gust"),
        "--set",
        "aero.gust.gradient=9,30,60",
        "--set",
        GUST_SHORT,
        "-o",
        &s(&sweep_dir),
        "--jobs",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let merged = sweep_dir.join("sweep.h5");
    assert_eq!(strings(&merged, "sweep/status"), ["completed"; 3]);
    assert_eq!(
        read(&merged, "sweep/parameters/aero.gust.gradient"),
        [9.0, 30.0, 60.0]
    );
    let base = std::fs::read_to_string(bundled("paper-wing-gust")).expect("case");
    for (k, h) in ["9.0", "30.0", "60.0"].iter().enumerate() {
        let case = d.join(format!("single-{k}.toml"));
        let edited = base
            .replace("gradient = 30.0", &format!("gradient = {h}"))
            .replace("t_end = 3.0", "t_end = 1.2");
        assert!(edited.contains(&format!("gradient = {h}")) && edited.contains("t_end = 1.2"));
        std::fs::write(&case, edited).expect("write");
        let out = d.join(format!("single-{k}.h5"));
        let o = wingdyn(&["run", &s(&case), "-o", &s(&out), "--quiet"]);
        assert!(o.status.success(), "{}", text(&o));
        let lift = read(&out, "aero/lift");
        let root = column(&out, "structure/joint_loads", 0);
        let tip = column(&out, "structure/tip", 2);
        let tip: Vec<f64> = tip.iter().map(|z| z - tip[0]).collect();
        for (q, want_max, want_min) in [
            ("lift", max(&lift), min(&lift)),
            ("root_bending_moment", max(&root), min(&root)),
            ("tip_displacement", max(&tip), min(&tip)),
        ] {
            let got_max = read(&merged, &format!("sweep/summary/{q}/max"))[k];
            let got_min = read(&merged, &format!("sweep/summary/{q}/min"))[k];
            assert_eq!((got_max, got_min), (want_max, want_min), "point {k} {q}");
        }
        let linked = read(&merged, &format!("sweep/points/00{k}/aero/lift"));
        assert_eq!(linked, lift, "the link of point {k} reads its history");
    }
    // The gust loads the wing more the longer it is, up to this range: the
    // envelope is not flat (the summaries see the gust, not the steady state).
    let peaks = read(&merged, "sweep/summary/lift/max");
    let start = read(&merged, "sweep/summary/lift/start");
    assert!(
        peaks.iter().zip(&start).all(|(p, s)| p > &(s * 1.05)),
        "{peaks:?} vs {start:?}"
    );
}

/// A point killed mid-run (its `.partial` left, no file) and a point whose file says
/// it failed are rerun; complete points are kept as they are.
#[test]
fn a_rerun_resumes_killed_and_failed_points_only() {
    let d = dir("resume");
    let sweep_dir = d.join("sweep");
    let args = [
        "sweep",
        &bundled("paper-wing-gust"),
        "--set",
        "aero.gust.gradient=9,30,60",
        "--set",
        "solver.t_end=0.6",
        "-o",
        &s(&sweep_dir),
        "--quiet",
    ];
    let o = wingdyn(&args);
    assert!(o.status.success(), "{}", text(&o));
    let points = sweep_dir.join("points");
    let kept = std::fs::metadata(points.join("000.h5"))
        .and_then(|m| m.modified())
        .expect("mtime");
    // Point 1 killed: what SIGKILL leaves is the partial file and no final file.
    std::fs::remove_file(points.join("001.h5")).expect("remove");
    std::fs::write(points.join("001.h5.partial"), b"killed mid-run").expect("write");
    // Point 2 failed: its file says so.
    {
        let f = hdf5::File::open_rw(points.join("002.h5")).expect("open");
        let a = f.attr("status").expect("status");
        a.write_scalar(
            &"failed"
                .parse::<hdf5::types::VarLenUnicode>()
                .expect("text"),
        )
        .expect("write");
    }
    let o = wingdyn(&["merge", &s(&sweep_dir)]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        strings(&sweep_dir.join("sweep.h5"), "sweep/status"),
        ["completed", "running or killed", "failed"]
    );
    let o = wingdyn(&args[..args.len() - 1]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("ran 2 points (1 already complete)"),
        "{}",
        text(&o)
    );
    assert_eq!(
        strings(&sweep_dir.join("sweep.h5"), "sweep/status"),
        ["completed"; 3]
    );
    assert!(!points.join("001.h5.partial").exists());
    let now = std::fs::metadata(points.join("000.h5"))
        .and_then(|m| m.modified())
        .expect("mtime");
    assert_eq!(kept, now, "a complete point is not rerun");
    // The same sweep given the folder alone resumes it too (nothing left to run).
    let o = wingdyn(&["sweep", &s(&sweep_dir)]);
    assert!(
        o.status.success() && text(&o).contains("ran 0 points (3 already complete)"),
        "{}",
        text(&o)
    );
}

/// SIGINT stops the running points after their step (valid files, `interrupted`),
/// starts no more, merges what there is and exits 130; the rerun completes them.
#[test]
fn sigint_stops_the_points_and_a_rerun_finishes_them() {
    let d = dir("sigint");
    let sweep_dir = d.join("sweep");
    let case = bundled("paper-wing-heave-ground");
    let args = vec![
        "sweep".to_string(),
        case,
        "--set".into(),
        "solver.t_end=12,11.9,11.8".into(),
        "-o".into(),
        s(&sweep_dir),
        "--jobs".into(),
        "2".into(),
        "--quiet".into(),
    ];
    let mut child = Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(&args)
        .spawn()
        .expect("start");
    // Wait until both running points have written their first records.
    let points = sweep_dir.join("points");
    let t0 = std::time::Instant::now();
    while !(points.join("000.h5.partial").exists() && points.join("001.h5.partial").exists()) {
        assert!(t0.elapsed().as_secs() < 30, "the points did not start");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // The files exist before the 40 spin-up steps are done; the first record follows
    // (about 0.3 s on an idle machine, more under load). A run of 12 s takes about
    // 3.7 s (4 s took 0.7 s, short enough for both points to finish before the
    // interrupt on a fast machine).
    std::thread::sleep(std::time::Duration::from_millis(800));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(kill.success());
    let status = child.wait().expect("wait");
    assert_eq!(status.code(), Some(130));
    let merged = sweep_dir.join("sweep.h5");
    let st = strings(&merged, "sweep/status");
    assert_eq!(st[..2], ["interrupted", "interrupted"], "{st:?}");
    assert_eq!(st[2], "pending", "no point starts after the interrupt");
    // The interrupted files are valid and hold what was run.
    assert!(!read(&points.join("000.h5"), "time").is_empty());
    let o = Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(&args)
        .output()
        .expect("rerun");
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(strings(&merged, "sweep/status"), ["completed"; 3]);
}

/// One invalid point (a negative speed) refuses the whole sweep before anything
/// runs, naming the point and the field; no folder is written.
#[test]
fn an_invalid_point_refuses_the_sweep_before_any_run() {
    let d = dir("invalid");
    let sweep_dir = d.join("sweep");
    let o = wingdyn(&[
        "sweep",
        &bundled("paper-wing-gust"),
        "--set",
        "aero.flow.speed=70,-5",
        "-o",
        &s(&sweep_dir),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let t = text(&o);
    assert!(
        t.contains("aero.flow.speed = -5") && t.contains("speed > 0"),
        "{t}"
    );
    assert!(
        !sweep_dir.exists(),
        "nothing is written for a refused sweep"
    );
}

/// Bad parameters and folders: each a clear error naming the parameter or folder.
#[test]
fn bad_parameters_and_folders_are_named() {
    let d = dir("bad");
    let case = bundled("paper-wing-gust");
    let other = d.join("other");
    for (set, says) in [
        ("aero.flow.sped=70", "aero.flow.sped: names no field"),
        (
            "aero.surface.nc=4.5",
            "allowed: integer, as the case has (4)",
        ),
        ("aero.gust.gradient=abc", "aero.gust.gradient"),
        ("aero.gust.gradient=9:107:0", "step 0"),
        ("aero.gust.gradient=107:9:10", "step 10"),
        ("aero.gust.gradient=", "empty value"),
        (
            "solver.t_end=0.001:5:0.001",
            "5000 points; allowed: at most 1000 without --force",
        ),
        ("wing.bodies.x=1", "wing.bodies.x"),
    ] {
        let o = wingdyn(&["sweep", &case, "--set", set, "-o", &s(&other)]);
        assert_eq!(o.status.code(), Some(1), "{set}: {}", text(&o));
        assert!(text(&o).contains(says), "{set}: {}", text(&o));
        assert!(!other.join("sweep.toml").exists(), "{set}");
    }
    // A folder holding something else, and one holding another sweep.
    let busy = d.join("busy");
    std::fs::create_dir_all(&busy).expect("dir");
    std::fs::write(busy.join("notes.txt"), "mine").expect("write");
    let o = wingdyn(&["sweep", &case, "--set", "solver.t_end=0.1", "-o", &s(&busy)]);
    assert!(text(&o).contains("holds no sweep"), "{}", text(&o));
    let first = d.join("first");
    let o = wingdyn(&[
        "sweep",
        &case,
        "--set",
        "solver.t_end=0.1",
        "-o",
        &s(&first),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = wingdyn(&[
        "sweep",
        &case,
        "--set",
        "solver.t_end=0.2",
        "-o",
        &s(&first),
    ]);
    assert!(text(&o).contains("holds another sweep"), "{}", text(&o));
    let o = wingdyn(&["sweep", &s(&first), "--point", "7"]);
    assert!(
        text(&o).contains("--point: 7; allowed: 0 to 0"),
        "{}",
        text(&o)
    );
}

/// `--slurm` writes an array over the points not complete, one point per task with
/// zero-padded logs, the case's memory estimate, and a merge job; nothing runs.
#[test]
fn slurm_scripts_cover_the_incomplete_points() {
    let d = dir("slurm");
    let sweep_dir = d.join("sweep");
    let o = wingdyn(&[
        "sweep",
        &bundled("paper-wing-gust"),
        "--set",
        "aero.gust.gradient=9,30,60,107",
        "-o",
        &s(&sweep_dir),
        "--slurm",
        "--partition",
        "short",
        "--max-running",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let array = std::fs::read_to_string(sweep_dir.join("slurm/points.sbatch")).expect("array");
    for want in [
        "#SBATCH --array=0-3%2",
        "#SBATCH --partition=short",
        "points/%3a.log",
        "--point \"$SLURM_ARRAY_TASK_ID\"",
        "#SBATCH --mem=",
    ] {
        assert!(array.contains(want), "no {want} in\n{array}");
    }
    let merge = std::fs::read_to_string(sweep_dir.join("slurm/merge.sbatch")).expect("merge");
    assert!(merge.contains(" merge "), "{merge}");
    let submit = std::fs::read_to_string(sweep_dir.join("slurm/submit.sh")).expect("submit");
    assert!(submit.contains("--dependency=afterany:"), "{submit}");
    assert!(
        !sweep_dir.join("points/000.h5").exists(),
        "--slurm runs nothing here"
    );
}
