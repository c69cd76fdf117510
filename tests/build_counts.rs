//! One run builds its model and its UVLM once and validates its `[aero]` table once:
//! counted by the debug counters of the plan, on the path `wingdyn run` takes (parse,
//! overrides, plan, run into a file). Alone in its test binary, so no other test
//! moves the counters.
#![cfg(feature = "hdf5")]
use wingdyn::case::{aero_validations, model_builds, plan::uvlm_builds, CaseFile, Overrides, Plan};
use wingdyn::io::runfile::{run_to_hdf5, RunOptions};

#[test]
fn a_coupled_run_builds_its_model_and_uvlm_once() {
    let path = format!(
        "{}/cases/paper-wing-heave-ground.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let (mut file, text) = CaseFile::read(&path).expect("case");
    Overrides {
        t_end: Some(0.05),
        ..Overrides::default()
    }
    .apply(&mut file)
    .expect("overrides");
    let before = (model_builds(), uvlm_builds(), aero_validations());
    let plan = Plan::build(file, &text, "counts").expect("plan");
    let out = std::env::temp_dir().join(format!("wingdyn-counts-{}.h5", std::process::id()));
    let ended =
        run_to_hdf5(&plan, out.to_str().expect("utf-8"), &RunOptions::default()).expect("file");
    assert!(ended.stop.completed(), "{}", ended.stop);
    let after = (model_builds(), uvlm_builds(), aero_validations());
    assert_eq!(
        (after.0 - before.0, after.1 - before.1, after.2 - before.2),
        (1, 1, 1),
        "model builds, UVLM builds, [aero] validations"
    );
    std::fs::remove_file(&out).ok();
    std::fs::remove_file(out.with_extension("xdmf")).ok();
}
