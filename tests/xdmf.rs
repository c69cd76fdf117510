//! The XDMF written beside an aerodynamic HDF5 file: well-formed, one grid per output
//! step, and every HyperSlab inside the dataset it names.
#![cfg(feature = "hdf5")]

use std::path::{Path, PathBuf};

use wingdyn::io::aero_file::write_history;
use wingdyn::io::xdmf::write_xdmf;
use wingdyn_aero::{run_prescribed, AeroConfig, AeroHistory, SurfaceDims, WakeSnapshot};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wingdyn-xdmf-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn tiny_history() -> AeroHistory {
    let mut cfg = AeroConfig::default();
    cfg.surface.incidence_deg = 4.0;
    cfg.surface.nc = 2;
    cfg.surface.ns = 6;
    cfg.time.steps = Some(7);
    cfg.output.wake_every = 3;
    run_prescribed(&cfg).unwrap()
}

/// The attribute `name` of the first tag in `s`.
fn attr<'a>(s: &'a str, name: &str) -> &'a str {
    let key = format!("{name}=\"");
    let i = s.find(&key).unwrap() + key.len();
    &s[i..i + s[i..].find('"').unwrap()]
}

fn nums(s: &str) -> Vec<u64> {
    s.split_whitespace().map(|v| v.parse().unwrap()).collect()
}

/// Checks the XDMF of `h5` and returns (number of time steps, cells of the last step).
fn check(h5: &Path, xdmf: &Path) -> (usize, u64) {
    let x = std::fs::read_to_string(xdmf).unwrap();
    assert!(x.starts_with("<?xml version=\"1.0\" ?>\n<Xdmf Version=\"2.0\">"));
    assert!(x.trim_end().ends_with("</Xdmf>"));
    // Balanced elements (self-closing tags end in "/>").
    for tag in [
        "Xdmf",
        "Domain",
        "Grid",
        "Geometry",
        "Attribute",
        "DataItem",
    ] {
        let open = x.matches(&format!("<{tag} ")).count() + x.matches(&format!("<{tag}>")).count();
        assert_eq!(open, x.matches(&format!("</{tag}>")).count(), "{tag}");
    }
    assert_eq!(x.matches('<').count(), x.matches('>').count());
    // The file is referenced by its name (same directory).
    let name = h5.file_name().unwrap().to_str().unwrap();
    let f = hdf5::File::open(h5).unwrap();
    let time: Vec<f64> = f.dataset("time").unwrap().read_raw().unwrap();
    let steps: Vec<&str> = x.split("<Grid Name=\"step ").skip(1).collect();
    assert_eq!(steps.len(), time.len());
    for (k, s) in steps.iter().enumerate() {
        let t: f64 = attr(s, "Value").parse().unwrap();
        assert_eq!(t, time[k]);
    }
    // Every HyperSlab: 3 x rank selection within the referenced dataset's shape.
    let mut slabs = 0;
    for s in x.split("<DataItem ItemType=\"HyperSlab\"").skip(1) {
        let dims = nums(attr(s, "Dimensions"));
        let sel_start = s.find("Format=\"XML\"").unwrap();
        let sel = &s[sel_start..];
        let sel = nums(&sel[sel.find('>').unwrap() + 1..sel.find('<').unwrap()]);
        assert_eq!(sel.len() % 3, 0);
        let rank = sel.len() / 3;
        let count = &sel[2 * rank..];
        assert!(sel[rank..2 * rank].iter().all(|&v| v == 1), "stride");
        // The item's shape holds exactly the selected values.
        assert_eq!(dims.iter().product::<u64>(), count.iter().product::<u64>());
        let src = &s[s.find("Format=\"HDF\">").unwrap() + 13..];
        let src = &src[..src.find('<').unwrap()];
        let (file, ds) = src.split_once(':').unwrap();
        assert_eq!(file, name);
        let after = &s[s.find("Format=\"XML\"").unwrap()..];
        let full = nums(attr(
            &after[after.find("<DataItem").unwrap()..],
            "Dimensions",
        ));
        let shape: Vec<u64> = f
            .dataset(ds)
            .unwrap()
            .shape()
            .iter()
            .map(|&v| v as u64)
            .collect();
        assert_eq!(full, shape, "{ds}");
        for d in 0..rank {
            assert!(sel[d] + count[d] <= full[d], "{ds}: {sel:?} in {full:?}");
        }
        slabs += 1;
    }
    assert!(slabs >= 2 * time.len());
    // Cells of the last step: 2DSMesh dimensions (a+1) x (b+1) -> a b cells.
    let last = steps.last().unwrap();
    let cells = last
        .split("TopologyType=\"2DSMesh\" Dimensions=\"")
        .skip(1)
        .map(|s| {
            let d = nums(&s[..s.find('"').unwrap()]);
            (d[0] - 1) * (d[1] - 1)
        })
        .sum();
    (steps.len(), cells)
}

#[test]
fn aero_only_xdmf_matches_the_datasets() {
    let h = tiny_history();
    let h5 = tmp("tiny.h5");
    write_history(
        h5.to_str().unwrap(),
        "",
        "tiny",
        &h,
        &wingdyn::run::StopReason::Completed { t_end: 0.0 },
    )
    .unwrap();
    let xdmf = h5.with_extension("xdmf");
    write_xdmf(&h5, &xdmf).unwrap();
    let (steps, cells) = check(&h5, &xdmf);
    assert_eq!(steps, h.time.len());
    let w = h.wake.last().unwrap();
    assert_eq!(cells, (2 * 6 + w.rows * w.ns) as u64);
    // Wake grids only at the snapshot steps (0, 3, 6).
    let x = std::fs::read_to_string(&xdmf).unwrap();
    assert_eq!(x.matches("<Grid Name=\"wake 0\"").count(), 3);
    let f = hdf5::File::open(&h5).unwrap();
    assert_eq!(
        f.dataset("aero/lattice/nodes").unwrap().shape(),
        vec![7, 3 * 7, 3]
    );
    let shape: Vec<u64> = f.dataset("aero/lattice/shape").unwrap().read_raw().unwrap();
    assert_eq!(shape, vec![2, 6]);
}

/// Two surfaces (as a coupled run with a tail would write): grids per surface, wakes
/// split by /wake/surface, a zero-row wake skipped.
#[test]
fn two_surfaces_and_an_empty_wake() {
    let mut h = tiny_history();
    let d = [SurfaceDims { nc: 2, ns: 6 }, SurfaceDims { nc: 1, ns: 3 }];
    h.dims = d.to_vec();
    let second: Vec<[f64; 3]> = (0..d[1].nodes())
        .map(|i| [5.0 + (i / 4) as f64, (i % 4) as f64, 0.0])
        .collect();
    for n in &mut h.nodes {
        n.extend_from_slice(&second);
    }
    for g in &mut h.gamma {
        g.extend_from_slice(&[1.0, 2.0, 3.0]);
    }
    // A strip per spanwise panel of each surface.
    for s in &mut h.strips {
        let more: Vec<_> = s[..3].to_vec();
        s.extend(more);
    }
    let mut wake = Vec::new();
    for (m, w) in h.wake.iter().enumerate() {
        wake.push(w.clone());
        let rows = if m == 0 { 0 } else { 2 };
        wake.push(WakeSnapshot {
            time: w.time,
            surface: 1,
            ns: 3,
            rows,
            nodes: vec![[6.0, 0.0, 0.0]; (rows + 1) * 4],
            gamma: vec![0.5; rows * 3],
        });
    }
    h.wake = wake;
    let h5 = tmp("two.h5");
    write_history(
        h5.to_str().unwrap(),
        "",
        "two",
        &h,
        &wingdyn::run::StopReason::Completed { t_end: 0.0 },
    )
    .unwrap();
    // XDMF in another directory: the HDF5 is referenced relative to it.
    let sub = tmp("sub");
    std::fs::create_dir_all(&sub).unwrap();
    let xdmf = sub.join("two.xdmf");
    write_xdmf(&h5, &xdmf).unwrap();
    let x = std::fs::read_to_string(&xdmf).unwrap();
    assert!(x.contains(">../two.h5:/aero/lattice/nodes<"));
    let same = h5.with_extension("xdmf");
    write_xdmf(&h5, &same).unwrap();
    let (steps, cells) = check(&h5, &same);
    assert_eq!(steps, h.time.len());
    let w = &h.wake[h.wake.len() - 2];
    assert_eq!(cells, (12 + 3 + w.rows * w.ns + 2 * 3) as u64);
    let x = std::fs::read_to_string(&same).unwrap();
    assert_eq!(x.matches("<Grid Name=\"lattice 1\"").count(), h.time.len());
    assert_eq!(x.matches("<Grid Name=\"wake 1\"").count(), 2);
}

#[test]
fn a_file_without_a_lattice_is_a_clear_error() {
    let h5 = tmp("nolattice.h5");
    {
        let f = hdf5::File::create(&h5).unwrap();
        f.new_dataset_builder()
            .with_data(&[0.0, 1.0])
            .create("time")
            .unwrap();
    }
    let e = write_xdmf(&h5, &h5.with_extension("xdmf"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("nolattice.h5") && e.contains("/aero/lattice/nodes"),
        "{e}"
    );
    let e = write_xdmf(Path::new("/nonexistent/x.h5"), &tmp("x.xdmf"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/x.h5"), "{e}");
}
