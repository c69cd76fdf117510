//! The HDF5 file of an aerodynamics-only run (docs/output.md, the `/aero` and
//! `/wake` groups), written step by step as the run goes ([`AeroWriter`]), flushed
//! in blocks like the structural file, with the status the run ended with.
use hdf5::File;
use ndarray::Array2;
use wingdyn_aero::{AeroHistory, StripLoads, SurfaceDims, WakeSnapshot};

use super::writer::{create_file, h5_message, set_num_attr, set_text_attr, Blocks, Column};
use crate::run::{PrescribedRecord, Sink, StopReason};

/// One step of an aerodynamics-only run, borrowed from a record or a history.
pub struct AeroRow<'a> {
    /// Time (s).
    pub t: f64,
    /// Heave (m) and pitch (rad) of the surface.
    pub motion: [f64; 2],
    /// cl, cdi, cy, cm, lift, induced drag, side force, pitching moment.
    pub loads: [f64; 8],
    /// Ring circulations, global panel order.
    pub gamma: &'a [f64],
    /// Strip loads.
    pub strips: &'a [StripLoads],
    /// Lattice nodes, surfaces concatenated.
    pub nodes: &'a [[f64; 3]],
    /// The UVLM's kernel evaluations since the start.
    pub kernel_evaluations: u64,
    /// The UVLM treecode's expansion evaluations since the start.
    pub expansion_evaluations: u64,
}

/// The scalar series under `/aero`, in the order of [`AeroRow`]'s motion and loads.
const SCALARS: [&str; 10] = [
    "heave",
    "pitch",
    "cl",
    "cdi",
    "cy",
    "cm",
    "lift",
    "induced_drag",
    "side_force",
    "pitching_moment",
];

/// What one strip series reads off a strip.
type StripValue = fn(&StripLoads) -> f64;

/// The strip series under `/aero/strips`.
const STRIPS: [(&str, StripValue); 5] = [
    ("y", |s| s.y),
    ("lift", |s| s.lift),
    ("induced_drag", |s| s.induced_drag),
    ("pitching_moment", |s| s.pitching_moment),
    ("cl", |s| s.cl),
];

/// The ragged `/wake`: snapshot k has nodes `node_offsets[k] .. node_offsets[k + 1]`
/// and rings `ring_offsets[k] .. ring_offsets[k + 1]`; one snapshot per surface at
/// each snapshot time, in surface order, `/wake/surface` naming the surface.
struct WakeColumns {
    time: Column,
    surface: Column,
    nodes: Column,
    gamma: Column,
    rows_ns: Column,
    node_offsets: Column,
    ring_offsets: Column,
    totals: (usize, usize),
}

/// An incremental writer of an aerodynamics-only run.
pub struct AeroWriter {
    file: File,
    time: Column,
    scalars: Vec<Column>,
    circulation: Column,
    lattice: Column,
    strips: Vec<Column>,
    evaluations: Column,
    expansions: Column,
    wake: WakeColumns,
    /// Row widths: panels, nodes, strips.
    widths: (usize, usize, usize),
    blocks: Blocks,
}

fn shape_error(e: ndarray::ShapeError) -> hdf5::Error {
    hdf5::Error::from(e.to_string().as_str())
}

impl AeroWriter {
    /// Create the file: `/case`, `status = running`, the empty series for surfaces
    /// of `dims` at aero step `dt`; rows are written every `flush_every` steps.
    pub fn create(
        path: &str,
        (case_text, name): (&str, &str),
        dt: f64,
        dims: &[SurfaceDims],
        flush_every: usize,
    ) -> hdf5::Result<Self> {
        let file = create_file(path)?;
        let case = file.create_group("case")?;
        set_text_attr(&case, "toml", case_text)?;
        set_text_attr(&case, "name", name)?;
        set_text_attr(&case, "wingdyn_version", env!("CARGO_PKG_VERSION"))?;
        set_text_attr(&file, "status", "running")?;
        set_text_attr(&file, "stop_reason", "")?;
        let aero = file.create_group("aero")?;
        set_num_attr(&aero, "dt", dt)?;
        file.create_group("aero/lattice")?;
        file.create_group("aero/strips")?;
        file.create_group("wake")?;
        file.create_group("diagnostics")?;
        let shape: Vec<u64> = dims
            .iter()
            .flat_map(|d| [d.nc as u64, d.ns as u64])
            .collect();
        let shape = Array2::from_shape_vec((dims.len(), 2), shape).map_err(shape_error)?;
        file.new_dataset_builder()
            .with_data(&shape)
            .create("aero/lattice/shape")?;
        let panels: usize = dims.iter().map(|d| d.nc * d.ns).sum();
        let nodes: usize = dims.iter().map(|d| d.nodes()).sum();
        let strips: usize = dims.iter().map(|d| d.ns).sum();
        let col = |path: &str, dims: &[usize], int| Column::new(&file, path, dims, int);
        let scalars = SCALARS
            .iter()
            .map(|n| col(&format!("aero/{n}"), &[], false))
            .collect::<hdf5::Result<_>>()?;
        let strip_columns = STRIPS
            .iter()
            .map(|(n, _)| col(&format!("aero/strips/{n}"), &[strips], false))
            .collect::<hdf5::Result<_>>()?;
        let mut wake = WakeColumns {
            time: col("wake/time", &[], false)?,
            surface: col("wake/surface", &[], true)?,
            nodes: col("wake/nodes", &[3], false)?,
            gamma: col("wake/gamma", &[], false)?,
            rows_ns: col("wake/rows_ns", &[2], true)?,
            node_offsets: col("wake/node_offsets", &[], true)?,
            ring_offsets: col("wake/ring_offsets", &[], true)?,
            totals: (0, 0),
        };
        // Offsets start with a 0 row; each snapshot appends its end.
        wake.node_offsets.buf.push(0.0);
        wake.ring_offsets.buf.push(0.0);
        let w = Self {
            time: col("time", &[], false)?,
            scalars,
            circulation: col("aero/circulation", &[panels], false)?,
            lattice: col("aero/lattice/nodes", &[nodes, 3], false)?,
            strips: strip_columns,
            evaluations: col("diagnostics/kernel_evaluations", &[], true)?,
            expansions: col("diagnostics/expansion_evaluations", &[], true)?,
            wake,
            widths: (panels, nodes, strips),
            blocks: Blocks::new(flush_every),
            file,
        };
        w.file.flush()?;
        Ok(w)
    }

    /// Buffer one step (written at the next block).
    pub fn row(&mut self, r: &AeroRow<'_>) -> Result<(), String> {
        let (panels, nodes, strips) = self.widths;
        let sizes = [
            ("circulations", r.gamma.len(), panels),
            ("lattice nodes", r.nodes.len(), nodes),
            ("strips", r.strips.len(), strips),
        ];
        if let Some((what, got, want)) = sizes.iter().find(|(_, got, want)| got != want) {
            return Err(format!(
                "the step at t = {} has {got} {what}, the surfaces {want}",
                r.t
            ));
        }
        self.time.buf.push(r.t);
        let values = r.motion.iter().chain(&r.loads);
        for (c, v) in self.scalars.iter_mut().zip(values) {
            c.buf.push(*v);
        }
        self.evaluations.buf.push(r.kernel_evaluations as f64);
        self.expansions.buf.push(r.expansion_evaluations as f64);
        self.circulation.buf.extend_from_slice(r.gamma);
        self.lattice.buf.extend(r.nodes.iter().flatten());
        for (c, (_, f)) in self.strips.iter_mut().zip(STRIPS) {
            c.buf.extend(r.strips.iter().map(f));
        }
        self.blocks.rows += 1;
        if self.blocks.due() {
            self.flush().map_err(|e| h5_message(&e))?;
        }
        Ok(())
    }

    /// Buffer wake snapshots (written with the next block).
    pub fn wake(&mut self, snapshots: &[WakeSnapshot]) {
        let w = &mut self.wake;
        for s in snapshots {
            w.time.buf.push(s.time);
            w.surface.buf.push(s.surface as f64);
            w.nodes.buf.extend(s.nodes.iter().flatten());
            w.gamma.buf.extend_from_slice(&s.gamma);
            w.rows_ns.buf.extend([s.rows as f64, s.ns as f64]);
            w.totals.0 += s.nodes.len();
            w.totals.1 += s.gamma.len();
            w.node_offsets.buf.push(w.totals.0 as f64);
            w.ring_offsets.buf.push(w.totals.1 as f64);
        }
    }

    /// Append what is buffered and flush the file.
    pub fn flush(&mut self) -> hdf5::Result<()> {
        let w = &mut self.wake;
        let columns = [
            &mut self.time,
            &mut self.circulation,
            &mut self.lattice,
            &mut self.evaluations,
            &mut self.expansions,
        ]
        .into_iter()
        .chain(self.scalars.iter_mut())
        .chain(self.strips.iter_mut())
        .chain([
            &mut w.time,
            &mut w.surface,
            &mut w.nodes,
            &mut w.gamma,
            &mut w.rows_ns,
            &mut w.node_offsets,
            &mut w.ring_offsets,
        ]);
        for c in columns {
            c.append()?;
        }
        self.blocks.flushed();
        self.file.flush()
    }

    /// Write what is buffered and how the run ended.
    pub fn finish(&mut self, stop: &StopReason) -> hdf5::Result<()> {
        self.flush()?;
        set_text_attr(&self.file, "status", stop.status())?;
        set_text_attr(&self.file, "stop_reason", &stop.describe())?;
        self.file.flush()
    }
}

impl Sink<PrescribedRecord> for AeroWriter {
    fn record(&mut self, r: &PrescribedRecord) -> Result<(), String> {
        let l = &r.loads;
        self.wake(&r.wake);
        self.row(&AeroRow {
            t: r.t,
            motion: [r.heave, r.pitch],
            loads: [
                l.cl,
                l.cdi,
                l.cy,
                l.cm,
                l.lift,
                l.induced_drag,
                l.side_force,
                l.pitching_moment,
            ],
            gamma: &l.gamma,
            strips: &l.strips,
            nodes: &r.nodes,
            kernel_evaluations: r.kernel_evaluations,
            expansion_evaluations: r.expansion_evaluations,
        })
    }
}

/// Write a whole aerodynamics history to HDF5 (the layout of [`AeroWriter`]).
pub fn write_history(
    path: &str,
    case_text: &str,
    name: &str,
    h: &AeroHistory,
    stop: &StopReason,
) -> hdf5::Result<()> {
    let mut w = AeroWriter::create(path, (case_text, name), h.dt, &h.dims, usize::MAX)?;
    let n = h.time.len();
    let pick = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(f64::NAN);
    for k in 0..n {
        let row = AeroRow {
            t: h.time[k],
            motion: [pick(&h.heave, k), pick(&h.pitch, k)],
            loads: [
                &h.cl,
                &h.cdi,
                &h.cy,
                &h.cm,
                &h.lift,
                &h.induced_drag,
                &h.side_force,
                &h.pitching_moment,
            ]
            .map(|v| pick(v, k)),
            gamma: h.gamma.get(k).map_or(&[], |g| g.as_slice()),
            strips: h.strips.get(k).map_or(&[], |s| s.as_slice()),
            nodes: h.nodes.get(k).map_or(&[], |s| s.as_slice()),
            kernel_evaluations: h.kernel_evaluations.get(k).copied().unwrap_or(0),
            expansion_evaluations: h.expansion_evaluations.get(k).copied().unwrap_or(0),
        };
        w.row(&row).map_err(|e| hdf5::Error::from(e.as_str()))?;
    }
    w.wake(&h.wake);
    w.finish(stop)
}
