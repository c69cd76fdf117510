//! The HDF5 file of `wingdyn stability`: the case text under `/case`, and per sweep
//! the speeds, the roots of every branch (continuous and discrete eigenvalues,
//! damping, frequency, eigenvectors in modal coordinates), the branches' correlation
//! across speeds, the crossings and the reference state (docs/stability.md).
use hdf5::Group;
use ndarray::{Array2, Array3, Array4};

use super::writer::{set_num_attr, set_text_attr};
use crate::analysis::stability::{AeroelasticModel, Sweep};

/// One sweep to write: its label (the ground height), its roots, and the model of its
/// first speed (for the reference state).
pub struct SweepOutput<'a> {
    /// "free air" or the height above the ground.
    pub label: String,
    /// The height above the ground, m (None in free air).
    pub height: Option<f64>,
    /// The roots.
    pub sweep: &'a Sweep,
    /// The model at the first speed.
    pub model: &'a AeroelasticModel,
}

fn err(e: impl std::fmt::Display) -> hdf5::Error {
    hdf5::Error::from(e.to_string().as_str())
}

/// Write `sweeps` to a new file at `path`: into `/stability` when there is one, into
/// `/stability/sweep_<k>` (k = 0, 1, ...) each otherwise.
pub fn write_stability(path: &str, case_text: &str, sweeps: &[SweepOutput]) -> hdf5::Result<()> {
    let file = super::writer::create_file(path)?;
    let case = file.create_group("case")?;
    set_text_attr(&case, "toml", case_text)?;
    let top = file.create_group("stability")?;
    set_num_attr(&top, "sweeps", sweeps.len() as f64)?;
    if let [one] = sweeps {
        write_sweep(&top, one)?;
    } else {
        for (k, s) in sweeps.iter().enumerate() {
            write_sweep(&top.create_group(&format!("sweep_{k}"))?, s)?;
        }
    }
    file.flush()
}

fn write_sweep(g: &Group, out: &SweepOutput) -> hdf5::Result<()> {
    let sw = out.sweep;
    let (n, b) = (sw.points.len(), sw.structural_hz.len());
    set_text_attr(g, "label", &out.label)?;
    set_num_attr(g, "height", out.height.unwrap_or(f64::NAN))?;
    set_num_attr(g, "density", sw.density)?;
    set_num_attr(g, "wake_rows", out.model.wake_rows as f64)?;
    set_num_attr(g, "aero_states", out.model.aero_states as f64)?;
    set_num_attr(
        g,
        "per_speed_reference",
        f64::from(u8::from(sw.per_speed_reference)),
    )?;
    set_text_attr(g, "labels", &sw.labels.join(","))?;
    let col = |f: &dyn Fn(&crate::analysis::stability::SpeedRoots) -> f64| -> Vec<f64> {
        sw.points.iter().map(f).collect()
    };
    g.new_dataset_builder()
        .with_data(&col(&|p| p.speed))
        .create("speeds")?;
    g.new_dataset_builder()
        .with_data(&col(&|p| p.dt))
        .create("dt")?;
    g.new_dataset_builder()
        .with_data(&sw.structural_hz)
        .create("structural_frequencies_hz")?;
    let per_root =
        |f: &dyn Fn(&crate::analysis::stability::Root) -> f64| -> hdf5::Result<Array2<f64>> {
            let v: Vec<f64> = sw
                .points
                .iter()
                .flat_map(|p| p.roots.iter().map(f))
                .collect();
            Array2::from_shape_vec((n, b), v).map_err(err)
        };
    g.new_dataset_builder()
        .with_data(&per_root(&|r| r.damping_ratio())?)
        .create("damping_ratio")?;
    g.new_dataset_builder()
        .with_data(&per_root(&|r| r.frequency_hz())?)
        .create("frequency_hz")?;
    g.new_dataset_builder()
        .with_data(&per_root(&|r| r.lambda.re)?)
        .create("growth_rate")?;
    g.new_dataset_builder()
        .with_data(&per_root(&|r| f64::from(u8::from(r.converged)))?)
        .create("converged")?;
    let corr: Vec<f64> = sw
        .points
        .iter()
        .flat_map(|p| p.correlation.clone())
        .collect();
    g.new_dataset_builder()
        .with_data(&Array2::from_shape_vec((n, b), corr).map_err(err)?)
        .create("correlation")?;
    for (name, f) in [
        (
            "eigenvalues",
            &(|r: &crate::analysis::stability::Root| r.lambda) as &dyn Fn(_) -> _,
        ),
        ("z", &|r: &crate::analysis::stability::Root| r.z),
    ] {
        let v: Vec<f64> = sw
            .points
            .iter()
            .flat_map(|p| p.roots.iter().flat_map(|r| [f(r).re, f(r).im]))
            .collect();
        g.new_dataset_builder()
            .with_data(&Array3::from_shape_vec((n, b, 2), v).map_err(err)?)
            .create(name)?;
    }
    let width = sw.points[0].roots[0].vector.len();
    let v: Vec<f64> = sw
        .points
        .iter()
        .flat_map(|p| {
            p.roots
                .iter()
                .flat_map(|r| r.vector.iter().flat_map(|c| [c.re, c.im]))
        })
        .collect();
    g.new_dataset_builder()
        .with_data(&Array4::from_shape_vec((n, b, width, 2), v).map_err(err)?)
        .create("eigenvectors")?;
    write_crossings(&g.create_group("crossings")?, sw)?;
    let reference = g.create_group("reference")?;
    let nodes: Vec<f64> = out.model.nodes.iter().flatten().copied().collect();
    reference
        .new_dataset_builder()
        .with_data(&Array2::from_shape_vec((out.model.nodes.len(), 3), nodes).map_err(err)?)
        .create("nodes")?;
    let np = out.model.forces0.len() / 3;
    reference
        .new_dataset_builder()
        .with_data(&Array2::from_shape_vec((np, 3), out.model.forces0.clone()).map_err(err)?)
        .create("panel_forces")?;
    Ok(())
}

fn write_crossings(g: &Group, sw: &Sweep) -> hdf5::Result<()> {
    let c = &sw.crossings;
    let kinds: Vec<&str> = c.iter().map(|x| x.kind.name()).collect();
    set_text_attr(g, "kind", &kinds.join(","))?;
    let cols: [(&str, Vec<f64>); 4] = [
        ("branch", c.iter().map(|x| x.branch as f64).collect()),
        ("speed", c.iter().map(|x| x.speed).collect()),
        ("frequency_hz", c.iter().map(|x| x.frequency_hz).collect()),
        (
            "onset",
            c.iter().map(|x| f64::from(u8::from(x.onset))).collect(),
        ),
    ];
    for (name, v) in cols {
        g.new_dataset_builder().with_data(&v).create(name)?;
    }
    Ok(())
}
