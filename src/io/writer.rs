//! HDF5 output (docs/output.md): chunked, extendable datasets appended in blocks of
//! `flush_every` records, or of what [`FLUSH_WALL_SECONDS`] of wall time brought, at
//! least [`FLUSH_MIN_WALL_SECONDS`] apart, and flushed to disk after each block, so a
//! run that fails, is interrupted or is killed leaves a valid file with every record
//! up to the last flush.
//! The file's root attributes `status` and `stop_reason` say how the run ended.
use hdf5::types::VarLenUnicode;
use hdf5::{File, Group};
use ndarray::{s, Array2, ArrayView2};

use crate::formulation::modes::{ModalProjection, Modes};
use crate::run::{AeroRecord, AeroSample, Record, Sink};
use wingdyn_solver::Stats;

/// What a column takes from a record.
type Extract = Box<dyn Fn(&Record, &Derived, &mut Vec<f64>)>;

/// Quantities computed from a record by the writer itself.
#[derive(Default)]
struct Derived {
    /// E(t) + D(t) - E(0) - W(t) (J).
    balance: f64,
    /// Modal amplitudes.
    modal: Vec<f64>,
}

/// A chunked, extendable dataset filled row by row: rows are buffered in `buf` and
/// appended by [`Column::flush`].
pub(super) struct Column {
    path: String,
    /// Shape of one row (empty: a scalar per row).
    dims: Vec<usize>,
    /// Stored as u64 (offsets, counts).
    int: bool,
    pub(super) buf: Vec<f64>,
    ds: hdf5::Dataset,
    written: usize,
}

impl Column {
    /// An empty dataset at `path` of `file`, rows of shape `dims`, stored as u64
    /// when `int`.
    pub(super) fn new(file: &File, path: &str, dims: &[usize], int: bool) -> hdf5::Result<Self> {
        let row: usize = dims.iter().product::<usize>().max(1);
        let chunk_rows = (8192 / row).clamp(1, 256);
        let mut shape = vec![hdf5::Extent::resizable(0)];
        shape.extend(dims.iter().map(|&d| hdf5::Extent::fixed(d)));
        let mut chunk = vec![chunk_rows];
        chunk.extend_from_slice(dims);
        let b = file.new_dataset_builder();
        let ds = if int {
            b.empty::<u64>().chunk(chunk).shape(shape).create(path)?
        } else {
            b.empty::<f64>().chunk(chunk).shape(shape).create(path)?
        };
        Ok(Self {
            path: path.into(),
            dims: dims.to_vec(),
            int,
            buf: Vec::new(),
            ds,
            written: 0,
        })
    }

    /// Append the buffered rows, the error naming the dataset.
    pub(super) fn append(&mut self) -> hdf5::Result<()> {
        self.flush()
            .map_err(|e| hdf5::Error::from(format!("{}: {e}", self.path).as_str()))
    }

    fn row_len(&self) -> usize {
        self.dims.iter().product::<usize>().max(1)
    }

    fn flush(&mut self) -> hdf5::Result<()> {
        let n = self.buf.len() / self.row_len();
        if n == 0 {
            return Ok(());
        }
        let start = self.written;
        let err = |e: ndarray::ShapeError| hdf5::Error::from(e.to_string().as_str());
        // The buffer is written from and cleared, not taken: it keeps its capacity
        // for the next block.
        let buf = self.buf.as_slice();
        let ints = || buf.iter().map(|&x| x as u64).collect::<Vec<u64>>();
        match (self.dims.as_slice(), self.int) {
            ([], false) => {
                self.ds.resize(start + n)?;
                self.ds.write_slice(buf, s![start..start + n])?;
            }
            ([], true) => {
                self.ds.resize(start + n)?;
                self.ds.write_slice(&ints(), s![start..start + n])?;
            }
            ([w], false) => {
                self.ds.resize((start + n, *w))?;
                let a = ArrayView2::from_shape((n, *w), buf).map_err(err)?;
                self.ds.write_slice(a, s![start..start + n, ..])?;
            }
            ([w], true) => {
                self.ds.resize((start + n, *w))?;
                let a = Array2::from_shape_vec((n, *w), ints()).map_err(err)?;
                self.ds.write_slice(&a, s![start..start + n, ..])?;
            }
            ([a, b], _) => {
                self.ds.resize((start + n, *a, *b))?;
                let arr = ndarray::ArrayView3::from_shape((n, *a, *b), buf).map_err(err)?;
                self.ds.write_slice(arr, s![start..start + n, .., ..])?;
            }
            _ => return Err("unsupported column rank".into()),
        }
        self.buf.clear();
        self.written += n;
        Ok(())
    }
}

/// Records are flushed at least this often in wall time (s), however slow the run.
pub const FLUSH_WALL_SECONDS: f64 = 2.0;

/// Records are flushed at most this often in wall time (s), however fast the run: a
/// flush writes the last chunk of every dataset and the file's metadata (about 0.7 ms
/// for a structure's 20 datasets), which on a run of a few thousand records a second
/// would cost more than the records themselves. What a SIGKILL can lose is then the
/// larger of `flush_every` records and this much wall time.
pub const FLUSH_MIN_WALL_SECONDS: f64 = 0.25;

/// The most rows a block holds however fast they come: a bound on the buffers'
/// memory (a 24-body chain's row is about 600 values) where the flushes' cost per
/// record is already small.
pub const BLOCK_ROWS_MAX: usize = 1024;

/// When buffered rows are written: every `every` rows but not sooner than
/// [`FLUSH_MIN_WALL_SECONDS`] after the last flush (or [`BLOCK_ROWS_MAX`] rows), and
/// [`FLUSH_WALL_SECONDS`] after it at the latest.
pub(super) struct Blocks {
    every: usize,
    /// Rows buffered since the last flush.
    pub(super) rows: usize,
    last: std::time::Instant,
}

impl Blocks {
    pub(super) fn new(every: usize) -> Self {
        Self {
            every: every.max(1),
            rows: 0,
            last: std::time::Instant::now(),
        }
    }

    /// Whether the buffered rows are due to be written.
    pub(super) fn due(&self) -> bool {
        let since = self.last.elapsed().as_secs_f64();
        let full = self.rows >= self.every
            && (since >= FLUSH_MIN_WALL_SECONDS || self.rows >= BLOCK_ROWS_MAX);
        full || since >= FLUSH_WALL_SECONDS
    }

    /// The rows were written.
    pub(super) fn flushed(&mut self) {
        self.rows = 0;
        self.last = std::time::Instant::now();
    }
}

/// Create (truncate) an HDF5 file without HDF5's own file lock: a run's file is
/// locked by its [`super::partial::PartialFile`] in a way that lets readers open it
/// while it is written (HDF5's exclusive lock would refuse them).
pub fn create_file(path: impl AsRef<std::path::Path>) -> hdf5::Result<File> {
    File::with_options()
        .with_fapl(|p| p.file_locking(false))
        .create(path)
}

/// An incremental HDF5 writer of [`Record`]s (docs/output.md).
pub struct H5Writer {
    file: File,
    /// Each dataset and what it takes from a record.
    columns: Vec<(Column, Extract)>,
    blocks: Blocks,
    energy0: Option<f64>,
    modal: Option<ModalProjection>,
    has_aero: bool,
}

/// `s` as an HDF5 variable-length UTF-8 string.
pub(crate) fn text(s: &str) -> hdf5::Result<VarLenUnicode> {
    s.parse::<VarLenUnicode>()
        .map_err(|e| hdf5::Error::from(e.to_string().as_str()))
}

/// Set a string attribute (created or overwritten).
pub fn set_text_attr(loc: &Group, name: &str, value: &str) -> hdf5::Result<()> {
    let v = text(value)?;
    match loc.attr(name) {
        Ok(a) => a.write_scalar(&v),
        Err(_) => loc
            .new_attr::<VarLenUnicode>()
            .create(name)?
            .write_scalar(&v),
    }
}

/// Set a numeric attribute (created or overwritten).
pub fn set_num_attr(loc: &Group, name: &str, value: f64) -> hdf5::Result<()> {
    match loc.attr(name) {
        Ok(a) => a.write_scalar(&value),
        Err(_) => loc.new_attr::<f64>().create(name)?.write_scalar(&value),
    }
}

fn scalar(f: fn(&Record) -> f64) -> Extract {
    Box::new(move |r, _, out| out.push(f(r)))
}

fn aero_scalar(f: fn(&AeroSample) -> f64) -> Extract {
    Box::new(move |r, _, out| out.push(r.aero.as_ref().map_or(f64::NAN, |a| f(&a.sample))))
}

fn points(f: fn(&AeroRecord) -> &[[f64; 3]]) -> Extract {
    Box::new(move |r, _, out| {
        if let Some(a) = &r.aero {
            out.extend(f(a).iter().flatten());
        }
    })
}

fn values(f: fn(&AeroRecord) -> &[f64]) -> Extract {
    Box::new(move |r, _, out| {
        if let Some(a) = &r.aero {
            out.extend_from_slice(f(a));
        }
    })
}

impl H5Writer {
    /// Create the file with the case metadata under `/case`.
    pub fn create(
        path: &str,
        case_text: &str,
        meta: &[(&str, String)],
        nq: usize,
        ndof: usize,
        flush_every: usize,
    ) -> hdf5::Result<Self> {
        let file = create_file(path)?;
        let case = file.create_group("case")?;
        set_text_attr(&case, "toml", case_text)?;
        set_text_attr(&case, "wingdyn_version", env!("CARGO_PKG_VERSION"))?;
        for (k, v) in meta {
            set_text_attr(&case, k, v)?;
        }
        set_text_attr(&file, "status", "running")?;
        set_text_attr(&file, "stop_reason", "")?;
        for g in ["structure", "structure/energy", "diagnostics"] {
            file.create_group(g)?;
        }
        let mut w = Self {
            columns: Vec::new(),
            file,
            blocks: Blocks::new(flush_every),
            energy0: None,
            modal: None,
            has_aero: false,
        };
        w.add("time", &[], scalar(|r| r.t))?;
        w.add(
            "structure/q",
            &[nq],
            Box::new(|r, _, o| o.extend_from_slice(&r.q)),
        )?;
        w.add(
            "structure/qd",
            &[nq],
            Box::new(|r, _, o| o.extend_from_slice(&r.qd)),
        )?;
        // A system of free bodies has natural coordinates but no joint coordinates.
        if ndof > 0 {
            w.add(
                "structure/joint_angles",
                &[ndof],
                Box::new(|r, _, o| o.extend_from_slice(&r.angles)),
            )?;
            w.add(
                "structure/joint_rates",
                &[ndof],
                Box::new(|r, _, o| o.extend_from_slice(&r.rates)),
            )?;
        }
        w.add("structure/constraint_position", &[], scalar(|r| r.phi_norm))?;
        w.add(
            "structure/constraint_velocity",
            &[],
            scalar(|r| r.phid_norm),
        )?;
        w.add(
            "structure/constraint_acceleration",
            &[],
            scalar(|r| r.phidd_norm),
        )?;
        w.add(
            "structure/constraint_projected",
            &[],
            scalar(|r| r.projected),
        )?;
        w.add(
            "structure/energy/kinetic",
            &[],
            scalar(|r| r.energy.kinetic),
        )?;
        w.add(
            "structure/energy/gravity",
            &[],
            scalar(|r| r.energy.gravity),
        )?;
        w.add("structure/energy/spring", &[], scalar(|r| r.energy.spring))?;
        w.add("structure/energy/load", &[], scalar(|r| r.energy.load))?;
        w.add("structure/energy/dissipated", &[], scalar(|r| r.dissipated))?;
        w.add(
            "structure/energy/prescribed_work",
            &[],
            scalar(|r| r.prescribed_work),
        )?;
        w.add(
            "structure/energy/total",
            &[],
            scalar(|r| r.energy.total() + r.dissipated - r.prescribed_work),
        )?;
        w.add("diagnostics/wall_time", &[], scalar(|r| r.wall))?;
        Ok(w)
    }

    fn add(&mut self, path: &str, dims: &[usize], extract: Extract) -> hdf5::Result<()> {
        self.add_typed(path, dims, false, extract)
    }

    fn add_typed(
        &mut self,
        path: &str,
        dims: &[usize],
        int: bool,
        extract: Extract,
    ) -> hdf5::Result<()> {
        let column = Column::new(&self.file, path, dims, int)?;
        self.columns.push((column, extract));
        Ok(())
    }

    /// The tip point's position, `/structure/tip` (n, 3), from slot `slot` of q.
    pub fn add_tip(&mut self, slot: usize) -> hdf5::Result<()> {
        self.add(
            "structure/tip",
            &[3],
            Box::new(move |r, _, o| o.extend_from_slice(&r.q[3 * slot..3 * slot + 3])),
        )
    }

    /// Modal amplitudes under `/modal`: frequencies and the amplitude of each mode
    /// at each output time.
    pub fn add_modal(&mut self, modes: &Modes, projection: ModalProjection) -> hdf5::Result<()> {
        let g = self.file.create_group("modal")?;
        g.new_dataset_builder()
            .with_data(&modes.frequencies_hz)
            .create("frequencies_hz")?;
        set_text_attr(&g, "labels", &modes.labels.join(","))?;
        let m = projection.rows.len();
        self.modal = Some(projection);
        self.add(
            "modal/amplitudes",
            &[m],
            Box::new(|_, d, o| o.extend_from_slice(&d.modal)),
        )
    }

    /// The datasets of a coupled run: `/aero` time series, the lattice, per-body
    /// loads, the ragged `/wake`, coupling diagnostics and the energy balance.
    /// `shape` is [nc, ns] per surface.
    pub fn add_aero(
        &mut self,
        shape: &[[usize; 2]],
        n_bodies: usize,
        ground_height: Option<f64>,
    ) -> hdf5::Result<()> {
        self.has_aero = true;
        let n_nodes: usize = shape.iter().map(|[a, b]| (a + 1) * (b + 1)).sum();
        let n_panels: usize = shape.iter().map(|[a, b]| a * b).sum();
        let aero = self.file.create_group("aero")?;
        self.file.create_group("aero/lattice")?;
        self.file.create_group("wake")?;
        if let Some(h) = ground_height {
            set_num_attr(&aero, "ground_height", h)?;
        }
        let flat: Vec<u64> = shape.iter().flatten().map(|&v| v as u64).collect();
        let a = Array2::from_shape_vec((shape.len(), 2), flat)
            .map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
        self.file
            .new_dataset_builder()
            .with_data(&a)
            .create("aero/lattice/shape")?;
        self.add("aero/lift", &[], aero_scalar(|a| a.lift))?;
        self.add("aero/induced_drag", &[], aero_scalar(|a| a.induced_drag))?;
        self.add(
            "aero/pitching_moment",
            &[],
            aero_scalar(|a| a.pitching_moment),
        )?;
        self.add("aero/cl", &[], aero_scalar(|a| a.cl))?;
        self.add("aero/cdi", &[], aero_scalar(|a| a.cdi))?;
        self.add("aero/cm", &[], aero_scalar(|a| a.cm))?;
        self.add("aero/circulation", &[n_panels], values(|a| &a.gamma))?;
        self.add("aero/delta_p", &[n_panels], values(|a| &a.delta_p))?;
        self.add("aero/lattice/nodes", &[n_nodes, 3], points(|a| &a.nodes))?;
        self.add(
            "aero/body_forces",
            &[n_bodies, 3],
            points(|a| &a.body_forces),
        )?;
        self.add(
            "aero/body_moments",
            &[n_bodies, 3],
            points(|a| &a.body_moments),
        )?;
        self.add("structure/energy/air_work", &[], aero_scalar(|a| a.work))?;
        self.add(
            "structure/energy/balance",
            &[],
            Box::new(|_, d, o| o.push(d.balance)),
        )?;
        self.add_typed(
            "diagnostics/coupling_iterations",
            &[],
            true,
            Box::new(|r, _, o| o.push(r.aero.as_ref().map_or(0.0, |a| a.sample.iterations as f64))),
        )?;
        self.add_typed(
            "diagnostics/kernel_evaluations",
            &[],
            true,
            Box::new(|r, _, o| {
                o.push(
                    r.aero
                        .as_ref()
                        .map_or(0.0, |a| a.sample.kernel_evaluations as f64),
                )
            }),
        )?;
        self.add_typed(
            "diagnostics/expansion_evaluations",
            &[],
            true,
            Box::new(|r, _, o| {
                o.push(
                    r.aero
                        .as_ref()
                        .map_or(0.0, |a| a.sample.expansion_evaluations as f64),
                )
            }),
        )?;
        self.add(
            "diagnostics/coupling_residual",
            &[],
            aero_scalar(|a| a.residual),
        )?;
        // Ragged wake: snapshot k of /wake/time has nodes node_offsets[k] ..
        // node_offsets[k + 1] and rings ring_offsets[k] .. ring_offsets[k + 1].
        let wake_time: Extract = Box::new(|r, _, o| {
            if let Some(a) = &r.aero {
                o.extend(a.wake.iter().map(|w| w.time));
            }
        });
        self.add("wake/time", &[], wake_time)?;
        self.add_typed(
            "wake/surface",
            &[],
            true,
            Box::new(|r, _, o| {
                if let Some(a) = &r.aero {
                    o.extend(a.wake.iter().map(|w| w.surface as f64));
                }
            }),
        )?;
        self.add(
            "wake/nodes",
            &[3],
            Box::new(|r, _, o| {
                if let Some(a) = &r.aero {
                    o.extend(a.wake.iter().flat_map(|w| w.nodes.iter().flatten()));
                }
            }),
        )?;
        self.add(
            "wake/gamma",
            &[],
            Box::new(|r, _, o| {
                if let Some(a) = &r.aero {
                    o.extend(a.wake.iter().flat_map(|w| w.gamma.iter()));
                }
            }),
        )?;
        self.add_typed(
            "wake/rows_ns",
            &[2],
            true,
            Box::new(|r, _, o| {
                if let Some(a) = &r.aero {
                    o.extend(a.wake.iter().flat_map(|w| [w.rows as f64, w.ns as f64]));
                }
            }),
        )?;
        // Offsets start with a 0 row; each snapshot appends its end.
        for (name, count) in [
            (
                "wake/node_offsets",
                (|w| w.nodes.len()) as fn(&wingdyn_aero::WakeSnapshot) -> usize,
            ),
            ("wake/ring_offsets", |w| w.gamma.len()),
        ] {
            let total = std::cell::Cell::new(0usize);
            self.add_typed(
                name,
                &[],
                true,
                Box::new(move |r, _, o| {
                    if let Some(a) = &r.aero {
                        for w in &a.wake {
                            total.set(total.get() + count(w));
                            o.push(total.get() as f64);
                        }
                    }
                }),
            )?;
            if let Some((c, _)) = self.columns.last_mut() {
                c.buf.push(0.0);
            }
        }
        Ok(())
    }

    /// `/structure/joint_loads` (n, joint coordinates): the load each joint
    /// coordinate's spring and damper carries ([`crate::model::Model::joint_loads`]).
    pub fn add_joint_loads(&mut self, model: &crate::model::Model) -> hdf5::Result<()> {
        let model = model.clone();
        self.add(
            "structure/joint_loads",
            &[model.ndof()],
            Box::new(move |r, _, o| o.extend(model.joint_loads(&r.angles, &r.rates))),
        )
    }

    /// `/structure/drive_forces` (n, rows): the force of each drive row on its point
    /// along its axis (N), labelled `<drive>.<axis>` in the attribute `drive_labels`
    /// of `/structure`.
    pub fn add_drives(&mut self, labels: &[String]) -> hdf5::Result<()> {
        let g = self.file.group("structure")?;
        set_text_attr(&g, "drive_labels", &labels.join(","))?;
        self.add(
            "structure/drive_forces",
            &[labels.len()],
            Box::new(|r, _, o| o.extend_from_slice(&r.drive_forces)),
        )
    }

    /// The open file (for extra groups such as /modes).
    pub fn file(&self) -> &File {
        &self.file
    }

    fn push(&mut self, r: &Record) {
        let total = r.energy.total();
        let e0 = *self.energy0.get_or_insert(total);
        let work = r.aero.as_ref().map_or(0.0, |a| a.sample.work);
        let modal = self
            .modal
            .as_ref()
            .map_or_else(Vec::new, |p| p.amplitudes(&r.angles));
        let d = Derived {
            balance: total + r.dissipated - r.prescribed_work - e0 - work,
            modal,
        };
        for (c, extract) in &mut self.columns {
            extract(r, &d, &mut c.buf);
        }
        self.blocks.rows += 1;
    }

    /// Append the buffered rows and flush the file.
    pub fn flush(&mut self) -> hdf5::Result<()> {
        if self.blocks.rows > 0 {
            for (c, _) in &mut self.columns {
                c.append()?;
            }
        }
        self.blocks.flushed();
        self.file.flush()
    }

    /// Write the modes under /modes.
    pub fn write_modes(&self, modes: &Modes) -> hdf5::Result<()> {
        let g = self.file.create_group("modes")?;
        g.new_dataset_builder()
            .with_data(&modes.frequencies_hz)
            .create("frequencies_hz")?;
        let d = modes.shapes.first().map_or(0, |s| s.len());
        let flat: Vec<f64> = modes.shapes.iter().flatten().copied().collect();
        let a = Array2::from_shape_vec((modes.shapes.len(), d), flat)
            .map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
        g.new_dataset_builder().with_data(&a).create("shapes")?;
        g.new_dataset_builder()
            .with_data(&modes.bending_fraction)
            .create("bending_fraction")?;
        set_text_attr(&g, "labels", &modes.labels.join(","))?;
        Ok(())
    }

    /// Record how the run ended (`completed`, `failed` or `interrupted`), with the
    /// solver statistics and the run's wall time to its end (s), and flush.
    pub fn finish(
        &mut self,
        status: &str,
        reason: &str,
        stats: Option<(Stats, f64)>,
    ) -> hdf5::Result<()> {
        let flushing = std::time::Instant::now();
        self.flush()?;
        let last_block = flushing.elapsed().as_secs_f64();
        set_text_attr(&self.file, "status", status)?;
        set_text_attr(&self.file, "stop_reason", reason)?;
        if let Some((st, wall)) = stats {
            let g = self.file.group("diagnostics")?;
            set_num_attr(&g, "wall_time_written", wall + last_block)?;
            for (k, v) in [
                ("steps", st.steps),
                ("rejected_steps", st.rejected_steps),
                ("rhs_evals", st.rhs_evals),
                ("jacobian_evals", st.jacobian_evals),
                ("linear_solves", st.linear_solves),
                ("nonlinear_iterations", st.nonlinear_iterations),
                ("restarts", st.restarts),
            ] {
                set_num_attr(&g, k, v as f64)?;
            }
        }
        self.file.flush()
    }
}

/// HDF5's message for `e`, on one line. A failed write reports the driver's whole
/// call (time, descriptor, buffer address, byte counts); what a user needs of it is
/// the operating system's reason, which it carries as `error message = '...'`.
pub(crate) fn h5_message(e: &hdf5::Error) -> String {
    let full = e.to_string();
    let os_reason = full
        .split_once("error message = '")
        .and_then(|(_, rest)| rest.split_once('\''))
        .map(|(reason, _)| reason);
    match os_reason {
        Some(reason) => reason.to_string(),
        None => full.split_whitespace().collect::<Vec<_>>().join(" "),
    }
}

impl Sink for H5Writer {
    fn record(&mut self, r: &Record) -> Result<(), String> {
        if r.aero.is_some() && !self.has_aero {
            return Err("a coupled record reached a writer without add_aero".into());
        }
        self.push(r);
        if self.blocks.due() {
            self.flush().map_err(|e| h5_message(&e))?;
        }
        Ok(())
    }
}

/// Write a `wingdyn compare` table under `/compare`: one dataset per numeric column,
/// the pair names as comma-separated attributes `formulation`, `backend`, `error`.
pub fn write_compare(
    path: &str,
    case_text: &str,
    rows: &[crate::analysis::compare::CompareRow],
) -> hdf5::Result<()> {
    let file = create_file(path)?;
    let case = file.create_group("case")?;
    set_text_attr(&case, "toml", case_text)?;
    let g = file.create_group("compare")?;
    let join = |f: &dyn Fn(&crate::analysis::compare::CompareRow) -> String| {
        rows.iter().map(f).collect::<Vec<_>>().join(",")
    };
    set_text_attr(&g, "formulation", &join(&|r| r.formulation.clone()))?;
    set_text_attr(&g, "backend", &join(&|r| r.backend.clone()))?;
    set_text_attr(&g, "error", &join(&|r| r.error.replace(',', ";")))?;
    type Column<'a> = (
        &'a str,
        &'a dyn Fn(&crate::analysis::compare::CompareRow) -> f64,
    );
    let cols: [Column; 11] = [
        ("rtol", &|r| r.rtol),
        ("wall_s", &|r| r.wall_s),
        ("steps", &|r| r.steps as f64),
        ("rejected", &|r| r.rejected as f64),
        ("f_evals", &|r| r.f_evals as f64),
        ("jac_evals", &|r| r.jac_evals as f64),
        ("max_phi", &|r| r.max_phi),
        ("max_phi_dot", &|r| r.max_phi_dot),
        ("energy_error", &|r| r.energy_error),
        ("max_diff", &|r| r.max_diff),
        ("ran", &|r| f64::from(u8::from(r.error.is_empty()))),
    ];
    for (name, f) in cols {
        let v: Vec<f64> = rows.iter().map(f).collect();
        g.new_dataset_builder().with_data(&v).create(name)?;
    }
    file.flush()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    /// Blocks of `every` rows `since` seconds after the last flush.
    fn blocks(every: usize, rows: usize, since: f64) -> Blocks {
        Blocks {
            every,
            rows,
            last: Instant::now() - Duration::from_secs_f64(since),
        }
    }

    #[test]
    fn blocks_are_due_by_rows_but_not_sooner_than_the_least_interval() {
        let soon = FLUSH_MIN_WALL_SECONDS / 2.0;
        let later = (FLUSH_MIN_WALL_SECONDS + FLUSH_WALL_SECONDS) / 2.0;
        // A fast run: its full blocks wait for the least interval.
        assert!(!blocks(50, 50, soon).due());
        assert!(!blocks(50, BLOCK_ROWS_MAX - 1, soon).due());
        // However fast, a block holds BLOCK_ROWS_MAX rows at most.
        assert!(blocks(50, BLOCK_ROWS_MAX, soon).due());
        assert!(blocks(2 * BLOCK_ROWS_MAX, 2 * BLOCK_ROWS_MAX, later).due());
        assert!(!blocks(2 * BLOCK_ROWS_MAX, BLOCK_ROWS_MAX, later).due());
        assert!(blocks(50, 50, later).due());
        // Fewer rows than a block: written once the longest interval has passed.
        assert!(!blocks(50, 49, later).due());
        assert!(blocks(50, 1, FLUSH_WALL_SECONDS + 0.1).due());
    }
}
