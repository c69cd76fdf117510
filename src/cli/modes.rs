//! `wingdyn modes`: natural frequencies and mode shapes about the static
//! equilibrium, as a table, JSON or an HDF5 file.
use wingdyn::formulation::modes;
use wingdyn::formulation::JointCoordinates;

use super::Failure;

pub(crate) fn modes(
    case_path: &str,
    count: usize,
    json: bool,
    output: Option<(String, bool)>,
) -> Result<(), Failure> {
    let plan = super::run::plan(case_path, &Default::default())?;
    if let Some((path, force)) = &output {
        super::check_output(path, case_path, *force)?;
    }
    let force = output.as_ref().is_some_and(|(_, f)| *f);
    let output = output.map(|(p, _)| p);
    let Some(structure) = plan.structure() else {
        return Err("an aerodynamics-only case has no structure to take modes of".into());
    };
    let model = structure.model.clone();
    let dims = (model.nq(), model.ndof());
    // At most one mode per joint coordinate (a double pendulum has two).
    let count = count.min(model.ndof());
    let mut jc = JointCoordinates::new(model)?;
    let md = modes::modes(&mut jc, count)?;
    if json {
        let v = serde_json::json!({
            "frequencies_hz": md.frequencies_hz,
            "labels": md.labels,
            "bending_fraction": md.bending_fraction,
            "shapes": md.shapes,
        });
        out!("{v}");
    } else {
        out!(
            "{}: {} modes about the static equilibrium",
            plan.name,
            count
        );
        out!(
            "{:>4} {:>12} {:>9} {:>10}",
            "mode",
            "f (Hz)",
            "type",
            "bending %"
        );
        for (i, ((f, l), b)) in md
            .frequencies_hz
            .iter()
            .zip(&md.labels)
            .zip(&md.bending_fraction)
            .enumerate()
        {
            out!("{:>4} {:>12.4} {:>9} {:>10.1}", i + 1, f, l, 100.0 * b);
        }
    }
    if let Some(path) = output {
        #[cfg(feature = "hdf5")]
        {
            let target = std::path::Path::new(&path);
            wingdyn::io::partial::write_whole(target, force, |written| {
                let mut w = wingdyn::io::writer::H5Writer::create(
                    written,
                    &plan.text,
                    &[("name", plan.name.clone())],
                    dims.0,
                    dims.1,
                    1,
                )?;
                w.write_modes(&md)?;
                w.finish("completed", "modes only", None)
            })?;
        }
        #[cfg(not(feature = "hdf5"))]
        {
            let _ = (dims, force);
            return Err(format!("cannot write {path}: built without the hdf5 feature").into());
        }
    }
    Ok(())
}
