//! Fault tests of `wingdyn run` as a process (docs/output.md, "How a run ends"):
//! SIGKILL at several moments of a coupled run, SIGINT during the spin-up and during
//! an aerodynamics-only run, SIGTERM, a second SIGINT, a second writer on the same
//! path, and a full disk. Each leaves a file that opens, saying how the run ended.
#![cfg(all(feature = "hdf5", unix))]
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How long after a signal the run must have exited: the step in progress finishes
/// first (tens of milliseconds on these cases), then the file is closed.
const STOP_WITHIN: Duration = Duration::from_millis(1500);

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wingdyn-faults-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn bundled(name: &str) -> String {
    let p = format!("{}/cases/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(p).expect("bundled case")
}

/// `text` with `from` replaced by `to`; `from` must be there (a test of a long run
/// must not silently run the short bundled one).
fn edited(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "the case has no `{from}`");
    text.replace(from, to)
}

/// Write `text` as a case file in `dir`.
fn case_file(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).expect("write case");
    p.to_string_lossy().into_owned()
}

/// The heave case near the ground, made to run for minutes.
fn long_coupled(dir: &Path) -> String {
    case_file(dir, "long", &bundled("paper-wing-heave-ground"))
}

fn start(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start wingdyn")
}

fn start_run(case: &str, out: &Path, extra: &[&str]) -> Child {
    let out = out.to_string_lossy().into_owned();
    let mut args = vec!["run", case, "--quiet", "--force", "-o", &out];
    args.extend_from_slice(extra);
    start(&args)
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(ok.success());
}

/// Send `signals` (in order) and wait for the run to exit with `code` within
/// [`STOP_WITHIN`].
fn stop_with(child: &mut Child, signals: &[&str], code: i32) {
    for sig in signals {
        signal(child, sig);
    }
    let (s, took) = wait(child, Duration::from_secs(30));
    assert_eq!(s.code(), Some(code), "{s:?}");
    assert!(took < STOP_WITHIN, "exited {took:?} after {signals:?}");
}

/// Wait for `child` to exit, at most `limit`; the status and how long it took.
fn wait(child: &mut Child, limit: Duration) -> (ExitStatus, Duration) {
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().expect("wait") {
            return (s, t0.elapsed());
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("wingdyn did not exit within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Wait until the file a run writes at `path` holds records (its first flush). A
/// file being written may not open at every instant: such an attempt is retried.
fn wait_for_records(path: &Path, limit: Duration) {
    let t0 = Instant::now();
    while try_status(path).map_or(true, |(_, n)| n == 0) {
        assert!(
            t0.elapsed() < limit,
            "{} not written within {limit:?}",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn partial(path: &Path) -> PathBuf {
    wingdyn::io::partial::partial_path(path)
}

/// The file's `status` and the number of records in `/time`, if it opens.
fn try_status(path: &Path) -> Result<(String, usize), String> {
    let f = hdf5::File::open(path).map_err(|e| format!("{} does not open: {e}", path.display()))?;
    let s = f
        .attr("status")
        .and_then(|a| a.read_scalar::<hdf5::types::VarLenUnicode>())
        .map(|v| v.as_str().to_string())
        .map_err(|e| format!("no status: {e}"))?;
    let n = f.dataset("time").map_or(0, |d| d.shape()[0]);
    Ok((s, n))
}

/// The file's `status` and the number of records in `/time`.
fn status(path: &Path) -> (String, usize) {
    try_status(path).unwrap_or_else(|e| panic!("{e}"))
}

/// A long coupled run started on `dir/name.h5`, its first records written.
fn running_coupled(name: &str) -> (PathBuf, String, Child) {
    let d = dir(name);
    let case = long_coupled(&d);
    let out = d.join(format!("{name}.h5"));
    let child = start_run(&case, &out, &["--t-end", "20"]);
    wait_for_records(&partial(&out), Duration::from_secs(20));
    (out, case, child)
}

/// SIGKILL at three moments of a coupled run (its first flush, and 0.7 s and 1.9 s
/// later): each time, the `.partial` file it was
/// writing opens, says `running`, and its lift history is as long as its times.
#[test]
fn sigkill_leaves_a_file_that_opens() {
    let d = dir("kill");
    let case = long_coupled(&d);
    for (k, wait_ms) in [0u64, 700, 1900].into_iter().enumerate() {
        let out = d.join(format!("killed{k}.h5"));
        let mut child = start_run(&case, &out, &["--t-end", "20"]);
        wait_for_records(&partial(&out), Duration::from_secs(20));
        std::thread::sleep(Duration::from_millis(wait_ms));
        signal(&child, "KILL");
        let _ = wait(&mut child, Duration::from_secs(10));
        let p = partial(&out);
        assert!(!out.exists(), "a killed run renamed its file");
        let (s, n) = status(&p);
        assert_eq!(s, "running");
        let f = hdf5::File::open(&p).expect("opens");
        let lift = f.dataset("aero/lift").map_or(0, |d| d.shape()[0]);
        assert_eq!(lift, n, "killed after {wait_ms} ms");
        // Closed before the next run: an open reader's lock keeps writers out.
        drop(f);
        // The next run on the same path keeps the killed run's records unless forced.
        let o = Command::new(env!("CARGO_BIN_EXE_wingdyn"))
            .args(["run", &case, "--quiet", "--t-end", "0.05", "-o"])
            .arg(&out)
            .output()
            .expect("run");
        assert_eq!(o.status.code(), Some(1));
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains("--force"), "killed after {wait_ms} ms: {e}");
        assert_eq!(status(&p).1, n, "the killed run's file was touched");
    }
}

/// SIGINT while the wake spins up (before t = 0): exit 130 within a second and a
/// file that says `interrupted`, with no records.
#[test]
fn sigint_during_spin_up() {
    let d = dir("spin");
    // 20 000 spin-up steps of a free wake (200 rows) take minutes in free air (near the
    // ground this wake reaches the ground plane after about 150 steps).
    let text = edited(
        &edited(
            &bundled("paper-wing-heave-ground"),
            "spin_up = 40",
            "spin_up = 20000",
        ),
        "freeze_after = 20",
        "freeze_after = 200",
    );
    let case = case_file(&d, "spin", &text);
    let out = d.join("spin.h5");
    let mut child = start_run(&case, &out, &["--free-air"]);
    std::thread::sleep(Duration::from_millis(1500));
    stop_with(&mut child, &["INT"], 130);
    assert_eq!(status(&out), ("interrupted".to_string(), 0));
}

/// SIGINT during an aerodynamics-only run: exit 130 within a second, the steps so
/// far in a file that says `interrupted`.
#[test]
fn sigint_during_an_aero_only_run() {
    let d = dir("aero");
    let text = edited(
        &bundled("aero-ar4-impulsive"),
        "steps = 160",
        "steps = 100000",
    );
    let case = case_file(&d, "aero", &text);
    let out = d.join("aero.h5");
    let mut child = start_run(&case, &out, &[]);
    std::thread::sleep(Duration::from_millis(1500));
    stop_with(&mut child, &["INT"], 130);
    let (st, n) = status(&out);
    assert_eq!(st, "interrupted");
    assert!(n > 1, "{n} records");
}

/// SIGTERM (what `timeout` and batch schedulers send) ends a run like SIGINT, with
/// exit code 143.
#[test]
fn sigterm_ends_the_run_as_interrupted() {
    let (out, _, mut child) = running_coupled("term");
    stop_with(&mut child, &["TERM"], 143);
    let (st, n) = status(&out);
    assert_eq!(st, "interrupted");
    assert!(n >= 1);
}

/// A second SIGINT exits at once (130), and the file written so far still opens.
#[test]
fn a_second_sigint_exits_at_once() {
    let (out, _, mut child) = running_coupled("twice");
    stop_with(&mut child, &["INT", "INT"], 130);
    // Either the first signal's clean end renamed it, or the second cut it short.
    let file = if out.exists() { out } else { partial(&out) };
    let (st, _) = status(&file);
    assert!(st == "interrupted" || st == "running", "{st}");
}

/// A second run on the path a running one writes is refused, even with --force, and
/// the first run's file is intact.
#[test]
fn a_second_writer_is_refused() {
    let (out, case, mut first) = running_coupled("shared");
    let o = Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(["run", &case, "--quiet", "--force", "--t-end", "0.05", "-o"])
        .arg(&out)
        .output()
        .expect("second run");
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("another run is writing"), "{e}");
    // An open reader while the first one runs: HDF5's own lock does not refuse it.
    let (st, _) = status(&partial(&out));
    assert_eq!(st, "running");
    stop_with(&mut first, &["INT"], 130);
    let (st, n) = status(&out);
    assert_eq!(st, "interrupted");
    assert!(n >= 1);
}

/// A full disk (a 2 MB tmpfs; skipped where mounting one is not allowed): the run
/// fails with a message naming the file, and what it wrote opens.
#[test]
fn a_full_disk_fails_cleanly() {
    let d = dir("full");
    let mnt = d.join("mnt");
    std::fs::create_dir_all(&mnt).expect("mount point");
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=2m", "tmpfs"])
        .arg(&mnt)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("skipped: cannot mount a tmpfs here (needs root)");
        return;
    }
    let case = long_coupled(&d);
    let out = mnt.join("full.h5");
    let o = Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(["run", &case, "--quiet", "--t-end", "20", "-o"])
        .arg(&out)
        .output()
        .expect("run");
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    let opened = hdf5::File::open(&out).map(|_| ());
    let _ = Command::new("umount").arg(&mnt).status();
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("full.h5"), "{e}");
    assert!(e.lines().count() <= 4, "a short message: {e}");
    opened.unwrap_or_else(|err| panic!("the file does not open: {err}; {e}"));
}
