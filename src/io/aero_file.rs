//! The HDF5 file of an aerodynamics-only run (docs/output.md, the `/aero` and
//! `/wake` groups), written from its history with the status the run ended with.
use ndarray::Array2;
use wingdyn_aero::AeroHistory;

use super::writer::{set_num_attr, set_text_attr};
use crate::run::StopReason;

/// Write an aerodynamics history to HDF5 (docs/output.md, the `/aero` and `/wake`
/// groups).
pub fn write_history(
    path: &str,
    case_text: &str,
    name: &str,
    h: &AeroHistory,
    stop: &StopReason,
) -> hdf5::Result<()> {
    let file = hdf5::File::create(path)?;
    let case = file.create_group("case")?;
    set_text_attr(&case, "toml", case_text)?;
    set_text_attr(&case, "name", name)?;
    set_text_attr(&case, "wingdyn_version", env!("CARGO_PKG_VERSION"))?;
    file.new_dataset_builder()
        .with_data(&h.time)
        .create("time")?;
    let aero = file.create_group("aero")?;
    set_num_attr(&aero, "dt", h.dt)?;
    for (n, v) in [
        ("heave", &h.heave),
        ("pitch", &h.pitch),
        ("cl", &h.cl),
        ("cdi", &h.cdi),
        ("cy", &h.cy),
        ("cm", &h.cm),
        ("lift", &h.lift),
        ("induced_drag", &h.induced_drag),
        ("side_force", &h.side_force),
        ("pitching_moment", &h.pitching_moment),
    ] {
        aero.new_dataset_builder()
            .with_data(v.as_slice())
            .create(n)?;
    }
    let rows = |v: &Vec<Vec<f64>>| -> hdf5::Result<Array2<f64>> {
        let w = v.first().map_or(0, |r| r.len());
        let flat: Vec<f64> = v.iter().flatten().copied().collect();
        Array2::from_shape_vec((v.len(), w), flat)
            .map_err(|e| hdf5::Error::from(e.to_string().as_str()))
    };
    aero.new_dataset_builder()
        .with_data(&rows(&h.gamma)?)
        .create("circulation")?;
    // Lattice nodes of every output step: (n_out, n_nodes, 3), surfaces concatenated.
    let lattice = aero.create_group("lattice")?;
    let n_nodes: usize = h.dims.iter().map(|d| d.nodes()).sum();
    if let Some(bad) = h.nodes.iter().position(|n| n.len() != n_nodes) {
        return Err(hdf5::Error::from(
            format!(
                "lattice of step {bad} has {} nodes, the surfaces {n_nodes}",
                h.nodes[bad].len()
            )
            .as_str(),
        ));
    }
    let flat: Vec<f64> = h.nodes.iter().flatten().flatten().copied().collect();
    let nodes = ndarray::Array3::from_shape_vec((h.nodes.len(), n_nodes, 3), flat)
        .map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
    lattice
        .new_dataset_builder()
        .with_data(&nodes)
        .create("nodes")?;
    let shape: Vec<u64> = h
        .dims
        .iter()
        .flat_map(|d| [d.nc as u64, d.ns as u64])
        .collect();
    let shape = Array2::from_shape_vec((h.dims.len(), 2), shape)
        .map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
    lattice
        .new_dataset_builder()
        .with_data(&shape)
        .create("shape")?;
    let strips = aero.create_group("strips")?;
    let pick = |f: &dyn Fn(&wingdyn_aero::StripLoads) -> f64| -> Vec<Vec<f64>> {
        h.strips.iter().map(|s| s.iter().map(f).collect()).collect()
    };
    strips
        .new_dataset_builder()
        .with_data(&rows(&pick(&|s| s.y))?)
        .create("y")?;
    strips
        .new_dataset_builder()
        .with_data(&rows(&pick(&|s| s.lift))?)
        .create("lift")?;
    strips
        .new_dataset_builder()
        .with_data(&rows(&pick(&|s| s.induced_drag))?)
        .create("induced_drag")?;
    strips
        .new_dataset_builder()
        .with_data(&rows(&pick(&|s| s.pitching_moment))?)
        .create("pitching_moment")?;
    strips
        .new_dataset_builder()
        .with_data(&rows(&pick(&|s| s.cl))?)
        .create("cl")?;
    // Ragged wake snapshots: concatenated, with offsets (snapshot k's nodes are
    // node_offsets[k] .. node_offsets[k + 1]); one snapshot per surface at each
    // snapshot time, in surface order, /wake/surface naming the surface.
    let wake = file.create_group("wake")?;
    let mut nodes = Vec::new();
    let mut gamma = Vec::new();
    let (mut no, mut go) = (vec![0u64], vec![0u64]);
    let mut times = Vec::new();
    let mut rows_ns = Vec::new();
    let mut surface = Vec::new();
    for s in &h.wake {
        surface.push(s.surface as u64);
        nodes.extend(s.nodes.iter().flat_map(|p| p.iter().copied()));
        gamma.extend_from_slice(&s.gamma);
        no.push((nodes.len() / 3) as u64);
        go.push(gamma.len() as u64);
        times.push(s.time);
        rows_ns.push([s.rows as u64, s.ns as u64]);
    }
    let n_nodes = nodes.len() / 3;
    let nodes = Array2::from_shape_vec((n_nodes, 3), nodes)
        .map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
    wake.new_dataset_builder()
        .with_data(&nodes)
        .create("nodes")?;
    wake.new_dataset_builder()
        .with_data(&gamma)
        .create("gamma")?;
    wake.new_dataset_builder()
        .with_data(&no)
        .create("node_offsets")?;
    wake.new_dataset_builder()
        .with_data(&go)
        .create("ring_offsets")?;
    wake.new_dataset_builder()
        .with_data(&times)
        .create("time")?;
    wake.new_dataset_builder()
        .with_data(&surface)
        .create("surface")?;
    let shape: Vec<u64> = rows_ns.iter().flatten().copied().collect();
    let shape = Array2::from_shape_vec((rows_ns.len(), 2), shape)
        .map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
    wake.new_dataset_builder()
        .with_data(&shape)
        .create("rows_ns")?;
    set_text_attr(&file, "status", stop.status())?;
    set_text_attr(&file, "stop_reason", &stop.describe())?;
    file.flush()
}
