//! HDF5 output of coupled runs: complete, failed and interrupted runs all leave a
//! valid file that says how the run ended (docs/output.md).
#![cfg(feature = "hdf5")]
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use wingdyn::case::{Case, CaseFile, Plan};
use wingdyn::io::runfile::{run_to_hdf5, RunOptions};
use wingdyn::model::Motion;
use wingdyn::run::Ended;

fn case_text(name: &str) -> String {
    let path = format!("{}/cases/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(path).expect("bundled case")
}

fn tmp(name: &str) -> String {
    let dir = std::env::temp_dir().join("wingdyn-tests");
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name).to_string_lossy().into_owned()
}

/// Plan `c` (read from `text`) and run it into `path`.
fn run_file(c: &Case, text: &str, path: &str, opts: &RunOptions) -> Ended {
    let plan = Plan::build(CaseFile::Structure(c.clone()), text, "test").expect("plan");
    run_to_hdf5(&plan, path, opts).expect("the file is written")
}

fn status(f: &hdf5::File) -> (String, String) {
    let read = |n: &str| -> String {
        f.attr(n)
            .and_then(|a| a.read_scalar::<hdf5::types::VarLenUnicode>())
            .map(|v| v.as_str().to_string())
            .unwrap_or_default()
    };
    (read("status"), read("stop_reason"))
}

/// A complete run: every dataset has one row per output time and the ragged wake's
/// offsets are consistent with its node and ring arrays.
#[test]
fn complete_coupled_file() {
    let text = case_text("paper-wing-heave-ground");
    let mut c = Case::from_toml(&text).expect("case");
    c.solver.t_end = 0.25;
    let path = tmp("complete.h5");
    let s = run_file(&c, &text, &path, &RunOptions::default())
        .into_result()
        .expect("run");
    assert_eq!(s.records, 11);
    let f = hdf5::File::open(&path).expect("file");
    assert_eq!(status(&f).0, "completed");
    let n = f.dataset("time").expect("time").shape()[0];
    assert_eq!(n, 11);
    for d in [
        "aero/lift",
        "aero/circulation",
        "aero/lattice/nodes",
        "aero/body_forces",
        "modal/amplitudes",
        "structure/tip",
        "structure/energy/balance",
        "diagnostics/coupling_iterations",
        "wake/time",
        "wake/rows_ns",
    ] {
        assert_eq!(f.dataset(d).expect(d).shape()[0], n, "{d}");
    }
    let off: Vec<u64> = f
        .dataset("wake/node_offsets")
        .and_then(|d| d.read_raw())
        .expect("offsets");
    let rings: Vec<u64> = f
        .dataset("wake/ring_offsets")
        .and_then(|d| d.read_raw())
        .expect("offsets");
    let rows_ns: Vec<u64> = f
        .dataset("wake/rows_ns")
        .and_then(|d| d.read_raw())
        .expect("rows");
    assert_eq!(off.len(), n + 1);
    assert_eq!(off[0], 0);
    for k in 0..n {
        let (r, ns) = (rows_ns[2 * k], rows_ns[2 * k + 1]);
        assert_eq!(off[k + 1] - off[k], (r + 1) * (ns + 1), "snapshot {k}");
        assert_eq!(rings[k + 1] - rings[k], r * ns, "snapshot {k}");
    }
    assert_eq!(
        *off.last().expect("offsets") as usize,
        f.dataset("wake/nodes").expect("nodes").shape()[0]
    );
}

/// A run that fails part-way (a lattice node reaches the ground) keeps every record
/// written before the failure in a valid file that says why it stopped.
#[test]
fn failed_coupled_run_keeps_a_valid_file() {
    let text = case_text("paper-wing-heave-ground");
    let mut c = Case::from_toml(&text).expect("case");
    c.solver.t_end = 1.0;
    c.motion = Motion::Heave {
        amplitude: 3.0,
        omega: 2.0 * std::f64::consts::PI,
        phase: std::f64::consts::PI,
    };
    let path = tmp("failed.h5");
    let e = run_file(&c, &text, &path, &RunOptions::default());
    assert_eq!(e.stop.status(), "failed", "{}", e.stop);
    let f = hdf5::File::open(&path).expect("a valid file");
    let (st, why) = status(&f);
    assert_eq!(st, "failed");
    assert!(why.contains("ground plane"), "{why}");
    let t: Vec<f64> = f.dataset("time").and_then(|d| d.read_raw()).expect("time");
    assert!(t.len() > 2 && *t.last().expect("t") < 0.5, "{t:?}");
    assert_eq!(f.dataset("aero/lift").expect("lift").shape()[0], t.len());
}

/// An interrupt request stops the run after the current step: status
/// `interrupted`. Requested before the start, it stops the wake's spin-up after its
/// first step, before the record at t = 0: the file opens with no records.
#[test]
fn interrupted_run_says_so() {
    let text = case_text("paper-wing-gust");
    let c = Case::from_toml(&text).expect("case");
    let path = tmp("interrupted.h5");
    let opts = RunOptions {
        progress: false,
        stop: Some(Arc::new(AtomicBool::new(true))),
        replace_stale: false,
    };
    let e = run_file(&c, &text, &path, &opts);
    assert_eq!(e.stop.exit_code(), 130, "{}", e.stop);
    let f = hdf5::File::open(&path).expect("a valid file");
    assert_eq!(status(&f).0, "interrupted");
    assert_eq!(f.dataset("time").expect("time").shape()[0], 0);
}

/// `/structure/tip` of a `[system]` case is the last body's outboard point, not a
/// slot of the ground: for the typical section, the wing's elastic axis at the tip,
/// (0, 16, 0) m at rest, moving with the plunge. Reference: the case's geometry and
/// the plunge joint coordinate in the same file (exact: the wing translates with the
/// carriage and the axis point lies on the pitch axis).
#[test]
fn the_tip_of_a_system_case_is_its_last_bodys_point() {
    let text = case_text("typical-section").replace("t_end = 2.0", "t_end = 0.1");
    let c = Case::from_toml(&text).expect("case");
    let path = tmp("system-tip.h5");
    let ended = run_file(&c, &text, &path, &RunOptions::default());
    assert!(ended.stop.completed());
    let f = hdf5::File::open(&path).expect("file");
    let tip: Vec<f64> = f
        .dataset("structure/tip")
        .and_then(|d| d.read_raw())
        .expect("tip");
    let h: Vec<f64> = f
        .dataset("structure/joint_angles")
        .and_then(|d| d.read_raw())
        .expect("angles");
    assert_eq!(&tip[..3], &[0.0, 16.0, 0.0]);
    let n = tip.len() / 3;
    let (z, plunge) = (tip[3 * (n - 1) + 2], h[2 * (n - 1)]);
    assert!(plunge.abs() > 1e-4, "the section moved: {plunge}");
    assert!((z - plunge).abs() < 1e-12, "tip z {z} vs plunge {plunge}");
}
