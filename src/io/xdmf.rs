//! An XDMF (version 2, also read by XDMF 3 readers) description of a finished HDF5 output file, so that ParaView (or any
//! XDMF reader) shows the lattice and the wake over time without copying any data.
//!
//! Layout read (docs/output.md): `/time` (n_out), `/aero/lattice/nodes`
//! (n_out, n_nodes, 3), `/aero/lattice/shape` (n_surfaces, 2) = [nc, ns],
//! `/aero/circulation` (n_out, n_panels) (optional), and the ragged wake `/wake/nodes`
//! (N, 3), `/wake/gamma` (R), `/wake/node_offsets`, `/wake/ring_offsets` (n_snap + 1),
//! `/wake/rows_ns` (n_snap, 2), `/wake/time` (n_snap), `/wake/surface` (n_snap,
//! optional) (the whole `/wake` group is optional).
//!
//! Written: a temporal collection with one spatial collection per entry of `/time`,
//! holding per surface `lattice <s>` (2DSMesh (nc + 1) x (ns + 1), cell attribute
//! `circulation`) and, where a wake snapshot of that time has at least one row,
//! `wake <s>` (2DSMesh (rows + 1) x (ns + 1), cell attribute `gamma`). All data are
//! HyperSlab references into the HDF5 file.
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

/// Why an XDMF file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum XdmfError {
    /// The HDF5 file could not be opened or a dataset read.
    #[error("cannot read {path}: {source}")]
    Hdf5 {
        /// The HDF5 file.
        path: PathBuf,
        /// The library's error.
        source: hdf5::Error,
    },
    /// The file lacks a dataset the XDMF needs, or its shapes disagree.
    #[error("{path}: {msg}")]
    Layout {
        /// The HDF5 file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// The XDMF file could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The XDMF file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// One lattice surface: [nc, ns] and its first node and first panel.
struct Surface {
    nc: u64,
    ns: u64,
    node0: u64,
    panel0: u64,
}

/// One wake snapshot.
struct Snapshot {
    time: f64,
    surface: u64,
    rows: u64,
    ns: u64,
    node0: u64,
    ring0: u64,
}

/// Write `xdmf_path` describing the finished HDF5 file `h5_path` (an aerodynamic or
/// coupled run: `/aero/lattice` is required, `/wake` optional). The HDF5 file is
/// referenced by its path relative to the XDMF file's directory.
pub fn write_xdmf(h5_path: &Path, xdmf_path: &Path) -> Result<(), XdmfError> {
    let text = xdmf_text(h5_path, &relative_to_dir(h5_path, xdmf_path))?;
    std::fs::write(xdmf_path, text).map_err(|source| XdmfError::Io {
        path: xdmf_path.to_path_buf(),
        source,
    })
}

/// `target` relative to the directory of `from_file` (absolute if there is no
/// relative form, e.g. another drive).
fn relative_to_dir(target: &Path, from_file: &Path) -> String {
    let abs = |p: &Path| -> PathBuf {
        let p = if p.is_absolute() {
            p.to_path_buf()
        } else {
            std::env::current_dir().unwrap_or_default().join(p)
        };
        // Lexical normalization (the XDMF may be written before it exists).
        let mut out = PathBuf::new();
        for c in p.components() {
            match c {
                Component::CurDir => {}
                Component::ParentDir => {
                    out.pop();
                }
                c => out.push(c),
            }
        }
        out
    };
    let t = abs(target);
    let f = abs(from_file);
    let base = f.parent().map(Path::to_path_buf).unwrap_or_default();
    let tc: Vec<_> = t.components().collect();
    let bc: Vec<_> = base.components().collect();
    if tc.first() != bc.first() {
        return t.to_string_lossy().into_owned();
    }
    let common = tc.iter().zip(&bc).take_while(|(a, b)| a == b).count();
    let mut rel = PathBuf::new();
    for _ in common..bc.len() {
        rel.push("..");
    }
    for c in &tc[common..] {
        rel.push(c);
    }
    rel.to_string_lossy().replace('\\', "/")
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The XDMF text for `h5_path`, referring to the HDF5 file as `h5_ref`.
pub fn xdmf_text(h5_path: &Path, h5_ref: &str) -> Result<String, XdmfError> {
    let h5err = |source| XdmfError::Hdf5 {
        path: h5_path.to_path_buf(),
        source,
    };
    let layout = |msg: String| XdmfError::Layout {
        path: h5_path.to_path_buf(),
        msg,
    };
    let file = hdf5::File::open(h5_path).map_err(h5err)?;
    let time: Vec<f64> = file
        .dataset("time")
        .and_then(|d| d.read_raw())
        .map_err(|e| layout(format!("no readable /time: {e}")))?;
    let n_out = time.len() as u64;
    let nodes = file.dataset("aero/lattice/nodes").map_err(|e| {
        layout(format!(
            "no /aero/lattice/nodes (not an aerodynamic run?): {e}"
        ))
    })?;
    let nshape = nodes.shape();
    let shape: Vec<u64> = file
        .dataset("aero/lattice/shape")
        .and_then(|d| d.read_raw())
        .map_err(|e| layout(format!("no readable /aero/lattice/shape: {e}")))?;
    if shape.is_empty() || !shape.len().is_multiple_of(2) {
        return Err(layout(format!(
            "/aero/lattice/shape has {} entries: expected [nc, ns] per surface",
            shape.len()
        )));
    }
    let mut surfaces = Vec::new();
    let (mut node0, mut panel0) = (0, 0);
    for p in shape.chunks(2) {
        let (nc, ns) = (p[0], p[1]);
        if nc == 0 || ns == 0 {
            return Err(layout(format!(
                "/aero/lattice/shape: surface {} has nc = {nc}, ns = {ns}",
                surfaces.len()
            )));
        }
        surfaces.push(Surface {
            nc,
            ns,
            node0,
            panel0,
        });
        node0 += (nc + 1) * (ns + 1);
        panel0 += nc * ns;
    }
    let (n_nodes, n_panels) = (node0, panel0);
    if nshape.len() != 3
        || nshape[0] as u64 != n_out
        || nshape[1] as u64 != n_nodes
        || nshape[2] != 3
    {
        return Err(layout(format!(
            "/aero/lattice/nodes has shape {nshape:?}, expected ({n_out}, {n_nodes}, 3) from /time and /aero/lattice/shape"
        )));
    }
    let circulation = match file.dataset("aero/circulation") {
        Ok(d) => {
            let s = d.shape();
            if s.len() != 2 || s[0] as u64 != n_out || s[1] as u64 != n_panels {
                return Err(layout(format!(
                    "/aero/circulation has shape {s:?}, expected ({n_out}, {n_panels})"
                )));
            }
            true
        }
        Err(_) => false,
    };
    let (snapshots, wake_dims) = read_wake(&file, &layout)?;
    // Each snapshot belongs to the output step of the same time.
    let tol = |t: f64| 1e-9 * (1.0 + t.abs());
    let mut at_step: Vec<Vec<&Snapshot>> = vec![Vec::new(); time.len()];
    for s in &snapshots {
        let k = time.partition_point(|&t| t < s.time - tol(s.time));
        if k < time.len() && (time[k] - s.time).abs() <= tol(s.time) {
            at_step[k].push(s);
        }
    }

    let h5 = escape(h5_ref);
    let mut x = String::new();
    let w = &mut x;
    // Writing into a String cannot fail.
    let _ = writeln!(w, "<?xml version=\"1.0\" ?>");
    let _ = writeln!(w, "<Xdmf Version=\"2.0\">");
    let _ = writeln!(w, " <Domain>");
    let _ = writeln!(
        w,
        "  <Grid Name=\"wingdyn\" GridType=\"Collection\" CollectionType=\"Temporal\">"
    );
    for (k, &t) in time.iter().enumerate() {
        let _ = writeln!(
            w,
            "   <Grid Name=\"step {k}\" GridType=\"Collection\" CollectionType=\"Spatial\">"
        );
        let _ = writeln!(w, "    <Time Value=\"{t:e}\"/>");
        let size = LatticeSize {
            n_out,
            n_nodes,
            n_panels,
        };
        for (si, s) in surfaces.iter().enumerate() {
            lattice_grid(w, (k, si, s), size, circulation, &h5);
        }
        for s in &at_step[k] {
            wake_grid(w, s, wake_dims, &h5);
        }
        let _ = writeln!(w, "   </Grid>");
    }
    let _ = writeln!(w, "  </Grid>");
    let _ = writeln!(w, " </Domain>");
    let _ = writeln!(w, "</Xdmf>");
    Ok(x)
}

/// Sizes of the lattice datasets: output steps, nodes and panels of all surfaces.
#[derive(Clone, Copy)]
struct LatticeSize {
    n_out: u64,
    n_nodes: u64,
    n_panels: u64,
}

/// The grid of surface `si` at output step `k`: its nodes, and its circulation if
/// the file has it.
fn lattice_grid(
    w: &mut String,
    (k, si, s): (usize, usize, &Surface),
    size: LatticeSize,
    circulation: bool,
    h5: &str,
) {
    let LatticeSize {
        n_out,
        n_nodes,
        n_panels,
    } = size;
    let nn = (s.nc + 1) * (s.ns + 1);
    let _ = writeln!(w, "    <Grid Name=\"lattice {si}\" GridType=\"Uniform\">");
    let _ = writeln!(
        w,
        "     <Topology TopologyType=\"2DSMesh\" Dimensions=\"{} {}\"/>",
        s.nc + 1,
        s.ns + 1
    );
    let _ = writeln!(w, "     <Geometry GeometryType=\"XYZ\">");
    slab(
        w,
        &[1, nn, 3],
        &[k as u64, s.node0, 0],
        &[1, nn, 3],
        &[n_out, n_nodes, 3],
        &format!("{h5}:/aero/lattice/nodes"),
    );
    let _ = writeln!(w, "     </Geometry>");
    if circulation {
        let _ = writeln!(
            w,
            "     <Attribute Name=\"circulation\" AttributeType=\"Scalar\" Center=\"Cell\">"
        );
        slab(
            w,
            &[s.nc, s.ns],
            &[k as u64, s.panel0],
            &[1, s.nc * s.ns],
            &[n_out, n_panels],
            &format!("{h5}:/aero/circulation"),
        );
        let _ = writeln!(w, "     </Attribute>");
    }
    let _ = writeln!(w, "    </Grid>");
}

/// The grid of one wake snapshot.
fn wake_grid(w: &mut String, s: &Snapshot, wake_dims: (u64, u64), h5: &str) {
    if s.rows == 0 {
        return;
    }
    let nn = (s.rows + 1) * (s.ns + 1);
    let _ = writeln!(
        w,
        "    <Grid Name=\"wake {}\" GridType=\"Uniform\">",
        s.surface
    );
    let _ = writeln!(
        w,
        "     <Topology TopologyType=\"2DSMesh\" Dimensions=\"{} {}\"/>",
        s.rows + 1,
        s.ns + 1
    );
    let _ = writeln!(w, "     <Geometry GeometryType=\"XYZ\">");
    slab(
        w,
        &[nn, 3],
        &[s.node0, 0],
        &[nn, 3],
        &[wake_dims.0, 3],
        &format!("{h5}:/wake/nodes"),
    );
    let _ = writeln!(w, "     </Geometry>");
    let _ = writeln!(
        w,
        "     <Attribute Name=\"gamma\" AttributeType=\"Scalar\" Center=\"Cell\">"
    );
    slab(
        w,
        &[s.rows, s.ns],
        &[s.ring0],
        &[s.rows * s.ns],
        &[wake_dims.1],
        &format!("{h5}:/wake/gamma"),
    );
    let _ = writeln!(w, "     </Attribute>");
    let _ = writeln!(w, "    </Grid>");
}

/// A HyperSlab DataItem of shape `dims`: the `count` f64 values from `start` (with
/// stride one) of the HDF5 dataset `src` of shape `full`. VTK's XDMF 2 reader wants a
/// cell attribute shaped like the cells (nc x ns), not like the selection.
fn slab(w: &mut String, dims: &[u64], start: &[u64], count: &[u64], full: &[u64], src: &str) {
    let j = |v: &[u64]| v.iter().map(u64::to_string).collect::<Vec<_>>().join(" ");
    let rank = start.len();
    let _ = writeln!(
        w,
        "      <DataItem ItemType=\"HyperSlab\" Dimensions=\"{}\" Type=\"HyperSlab\">",
        j(dims)
    );
    let _ = writeln!(
        w,
        "       <DataItem Dimensions=\"3 {rank}\" Format=\"XML\" NumberType=\"UInt\">{} {} {}</DataItem>",
        j(start),
        j(&vec![1; rank]),
        j(count)
    );
    let _ = writeln!(
        w,
        "       <DataItem Dimensions=\"{}\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{src}</DataItem>",
        j(full)
    );
    let _ = writeln!(w, "      </DataItem>");
}

/// The wake snapshots and the lengths of /wake/nodes and /wake/gamma (none without a
/// /wake group).
#[allow(clippy::type_complexity)]
fn read_wake(
    file: &hdf5::File,
    layout: &dyn Fn(String) -> XdmfError,
) -> Result<(Vec<Snapshot>, (u64, u64)), XdmfError> {
    let Ok(wake) = file.group("wake") else {
        return Ok((Vec::new(), (0, 0)));
    };
    let read_u64 = |name: &str| -> Result<Vec<u64>, XdmfError> {
        wake.dataset(name)
            .and_then(|d| d.read_raw())
            .map_err(|e| layout(format!("no readable /wake/{name}: {e}")))
    };
    let no = read_u64("node_offsets")?;
    let ro = read_u64("ring_offsets")?;
    let rows_ns = read_u64("rows_ns")?;
    let time: Vec<f64> = wake
        .dataset("time")
        .and_then(|d| d.read_raw())
        .map_err(|e| layout(format!("no readable /wake/time: {e}")))?;
    let n = time.len();
    let surface = match wake.dataset("surface") {
        Ok(d) => d
            .read_raw::<u64>()
            .map_err(|e| layout(format!("unreadable /wake/surface: {e}")))?,
        Err(_) => vec![0; n],
    };
    let shape_of = |name: &str| -> Result<Vec<usize>, XdmfError> {
        wake.dataset(name)
            .map(|d| d.shape())
            .map_err(|e| layout(format!("no /wake/{name}: {e}")))
    };
    let ns_shape = shape_of("nodes")?;
    let g_shape = shape_of("gamma")?;
    let n_wnodes = if ns_shape.len() == 2 && ns_shape[1] == 3 {
        ns_shape[0] as u64
    } else {
        return Err(layout(format!(
            "/wake/nodes has shape {ns_shape:?}, expected (N, 3)"
        )));
    };
    let n_rings = match g_shape.as_slice() {
        [r] => *r as u64,
        _ => {
            return Err(layout(format!(
                "/wake/gamma has shape {g_shape:?}, expected (R)"
            )))
        }
    };
    if no.len() != n + 1 || ro.len() != n + 1 || rows_ns.len() != 2 * n || surface.len() != n {
        return Err(layout(format!(
            "/wake: {n} times but {} node offsets, {} ring offsets, {} rows_ns entries, {} surfaces (expected {}, {}, {}, {})",
            no.len(),
            ro.len(),
            rows_ns.len(),
            surface.len(),
            n + 1,
            n + 1,
            2 * n,
            n
        )));
    }
    let mut out = Vec::with_capacity(n);
    for m in 0..n {
        let (rows, ns) = (rows_ns[2 * m], rows_ns[2 * m + 1]);
        let nodes = no[m + 1].checked_sub(no[m]);
        let rings = ro[m + 1].checked_sub(ro[m]);
        if nodes != Some((rows + 1) * (ns + 1))
            || rings != Some(rows * ns)
            || no[m + 1] > n_wnodes
            || ro[m + 1] > n_rings
        {
            return Err(layout(format!(
                "/wake snapshot {m}: rows = {rows}, ns = {ns} but nodes {}..{} and rings {}..{} (of {n_wnodes} and {n_rings})",
                no[m],
                no[m + 1],
                ro[m],
                ro[m + 1]
            )));
        }
        out.push(Snapshot {
            time: time[m],
            surface: surface[m],
            rows,
            ns,
            node0: no[m],
            ring0: ro[m],
        });
    }
    Ok((out, (n_wnodes, n_rings)))
}

#[cfg(test)]
mod tests {
    use super::relative_to_dir;
    use std::path::Path;

    #[test]
    fn relative_paths() {
        assert_eq!(
            relative_to_dir(Path::new("/a/b/out.h5"), Path::new("/a/b/out.xdmf")),
            "out.h5"
        );
        assert_eq!(
            relative_to_dir(Path::new("/a/b/out.h5"), Path::new("/a/c/out.xdmf")),
            "../b/out.h5"
        );
        assert_eq!(
            relative_to_dir(Path::new("/a/b/out.h5"), Path::new("/a/out.xdmf")),
            "b/out.h5"
        );
    }
}
