//! SIGINT during `wingdyn run` of a coupled case: the current step finishes, the
//! file is closed valid with `status = interrupted`, and the process exits with 130.
#![cfg(all(feature = "hdf5", unix))]
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn sigint_closes_the_file_and_exits_130() {
    let dir = std::env::temp_dir().join("wingdyn-tests");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let out = dir.join("sigint.h5");
    let case = format!(
        "{}/cases/paper-wing-heave-ground.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    // 20 s of free wake takes far longer than the second we wait.
    let mut child = Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(["run", &case, "--quiet", "--force", "--t-end", "20", "-o"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start wingdyn");
    std::thread::sleep(Duration::from_millis(1500));
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(killed.success());
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("wingdyn did not stop within 60 s of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(status.code(), Some(130), "exit status {status:?}");
    let f = hdf5::File::open(&out).expect("a valid file");
    let st = f
        .attr("status")
        .and_then(|a| a.read_scalar::<hdf5::types::VarLenUnicode>())
        .expect("status");
    assert_eq!(st.as_str(), "interrupted");
    let n = f.dataset("time").expect("time").shape()[0];
    assert!((1..801).contains(&n), "{n} records");
    assert_eq!(f.dataset("aero/lift").expect("lift").shape()[0], n);
}
