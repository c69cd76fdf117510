//! `wingdyn plot`: PNGs from aero-only files, one and two at a time.
#![cfg(feature = "plot")]

use std::path::PathBuf;
use std::process::Command;

use wingdyn::io::aero_file::write_history;
use wingdyn_aero::{run_prescribed, AeroConfig};

/// The tests run on parallel threads of one process, and HDF5 locks the files it
/// opens (flock) on descriptors a spawned child inherits: a `wingdyn` started by one
/// test while another has a file open holds that file's lock until it exits, and the
/// other test's next open fails ("unable to lock file"). The tests take turns.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wingdyn-plot-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn aero_file(name: &str, incidence: f64) -> PathBuf {
    let mut cfg = AeroConfig::default();
    cfg.surface.incidence_deg = incidence;
    cfg.surface.nc = 2;
    cfg.surface.ns = 6;
    cfg.time.steps = Some(12);
    let h = run_prescribed(&cfg).unwrap();
    let p = tmp(&format!("{name}.h5"));
    write_history(
        p.to_str().unwrap(),
        "",
        name,
        &h,
        &wingdyn::run::StopReason::Completed { t_end: 0.0 },
    )
    .unwrap();
    p
}

fn assert_png(p: &std::path::Path) {
    let b = std::fs::read(p).unwrap();
    assert!(b.len() > 1000, "{} is {} bytes", p.display(), b.len());
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{}", p.display());
}

#[test]
fn plots_one_and_two_files() {
    let _turn = serial();
    let a = aero_file("alpha4", 4.0);
    let b = aero_file("alpha2", 2.0);
    let dir = tmp("one");
    let r = wingdyn::io::plot::plot_files(std::slice::from_ref(&a), &dir).unwrap();
    // Named after the input: plots of another file in the same folder stay.
    assert_eq!(r.written, vec![dir.join("alpha4-lift.png")]);
    assert_png(&dir.join("alpha4-lift.png"));
    // Aero-only files have no tip or modal histories: skipped with notes.
    assert!(r.notes.iter().any(|n| n.contains("/structure/tip")));
    assert!(r.notes.iter().any(|n| n.contains("/modal/amplitudes")));
    // The command line, two files.
    let dir2 = tmp("two");
    let o = Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(["plot", a.to_str().unwrap(), b.to_str().unwrap(), "-o"])
        .arg(&dir2)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("alpha4-vs-alpha2-lift.png"));
    assert_png(&dir2.join("alpha4-vs-alpha2-lift.png"));
}

#[test]
fn an_unreadable_file_names_its_path() {
    let _turn = serial();
    let bad = tmp("not-hdf5.h5");
    std::fs::write(&bad, "plain text").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(["plot", bad.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("cannot read") && e.contains("not-hdf5.h5"),
        "{e}"
    );
}
