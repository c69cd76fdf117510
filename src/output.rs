//! HDF5 output (docs/output.md): chunked, extendable datasets appended in blocks of
//! `flush_every` records and flushed to disk after each block, so a run that fails
//! or is interrupted leaves a valid file with every record up to the last flush.
//! The file's root attributes `status` and `stop_reason` say how the run ended.
use hdf5::types::VarLenUnicode;
use hdf5::{File, Group};
use ndarray::{s, Array2};

use crate::modes::Modes;
use crate::sim::{Record, Sink};
use wingdyn_solver::Stats;

/// Columns of the time series: dataset path and width (0 = 1-D).
struct Column {
    path: &'static str,
    width: usize,
    buf: Vec<f64>,
    ds: Option<hdf5::Dataset>,
}

/// An incremental HDF5 writer of [`Record`]s.
pub struct H5Writer {
    file: File,
    columns: Vec<Column>,
    rows_written: usize,
    rows_buffered: usize,
    flush_every: usize,
}

fn text(s: &str) -> hdf5::Result<VarLenUnicode> {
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
        let file = File::create(path)?;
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
        let col = |path, width| Column {
            path,
            width,
            buf: Vec::new(),
            ds: None,
        };
        let mut w = Self {
            columns: vec![
                col("time", 0),
                col("structure/q", nq),
                col("structure/qd", nq),
                col("structure/joint_angles", ndof),
                col("structure/joint_rates", ndof),
                col("structure/constraint_position", 0),
                col("structure/constraint_velocity", 0),
                col("structure/energy/kinetic", 0),
                col("structure/energy/gravity", 0),
                col("structure/energy/spring", 0),
                col("structure/energy/load", 0),
                col("structure/energy/dissipated", 0),
                col("structure/energy/total", 0),
                col("diagnostics/wall_time", 0),
            ],
            file,
            rows_written: 0,
            rows_buffered: 0,
            flush_every: flush_every.max(1),
        };
        for c in &mut w.columns {
            let width = c.width.max(1);
            let chunk_rows = (4096 / width).clamp(1, 256);
            let ds = if c.width == 0 {
                w.file
                    .new_dataset::<f64>()
                    .chunk(chunk_rows)
                    .shape(hdf5::Extents::resizable(0.into()))
                    .create(c.path)?
            } else {
                w.file
                    .new_dataset::<f64>()
                    .chunk((chunk_rows, c.width))
                    .shape([hdf5::Extent::resizable(0), hdf5::Extent::fixed(c.width)])
                    .create(c.path)?
            };
            c.ds = Some(ds);
        }
        Ok(w)
    }

    /// The open file (for extra groups such as /modes).
    pub fn file(&self) -> &File {
        &self.file
    }

    fn push(&mut self, r: &Record) {
        let e = r.energy;
        let scalars = [
            r.t,
            f64::NAN,
            f64::NAN,
            f64::NAN,
            f64::NAN,
            r.phi_norm,
            r.phid_norm,
            e.kinetic,
            e.gravity,
            e.spring,
            e.load,
            r.dissipated,
            e.total() + r.dissipated,
            r.wall,
        ];
        let vectors: [&[f64]; 4] = [&r.q, &r.qd, &r.angles, &r.rates];
        for (i, c) in self.columns.iter_mut().enumerate() {
            if c.width == 0 {
                c.buf.push(scalars[i]);
            } else {
                c.buf.extend_from_slice(vectors[i - 1]);
            }
        }
        self.rows_buffered += 1;
    }

    /// Append the buffered rows and flush the file.
    pub fn flush(&mut self) -> hdf5::Result<()> {
        if self.rows_buffered == 0 {
            return Ok(());
        }
        let (start, n) = (self.rows_written, self.rows_buffered);
        for c in &mut self.columns {
            let Some(ds) = &c.ds else { continue };
            if c.width == 0 {
                ds.resize(start + n)?;
                ds.write_slice(&c.buf, s![start..start + n])?;
            } else {
                ds.resize((start + n, c.width))?;
                let a = Array2::from_shape_vec((n, c.width), std::mem::take(&mut c.buf))
                    .map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
                ds.write_slice(&a, s![start..start + n, ..])?;
            }
            c.buf.clear();
        }
        self.rows_written += n;
        self.rows_buffered = 0;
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

    /// Record how the run ended, with the solver statistics, and flush.
    pub fn finish(
        &mut self,
        completed: bool,
        reason: &str,
        stats: Option<Stats>,
    ) -> hdf5::Result<()> {
        self.flush()?;
        set_text_attr(
            &self.file,
            "status",
            if completed { "completed" } else { "failed" },
        )?;
        set_text_attr(&self.file, "stop_reason", reason)?;
        if let Some(st) = stats {
            let g = self.file.group("diagnostics")?;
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

impl Sink for H5Writer {
    fn record(&mut self, r: &Record) -> Result<(), String> {
        self.push(r);
        if self.rows_buffered >= self.flush_every {
            self.flush().map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

/// Write a `wingdyn compare` table under `/compare`: one dataset per numeric column,
/// the pair names as comma-separated attributes `formulation`, `backend`, `error`.
pub fn write_compare(
    path: &str,
    case_text: &str,
    rows: &[crate::compare::CompareRow],
) -> hdf5::Result<()> {
    let file = match File::open_rw(path) {
        Ok(f) => f,
        Err(_) => File::create(path)?,
    };
    if file.group("case").is_err() {
        let case = file.create_group("case")?;
        set_text_attr(&case, "toml", case_text)?;
    }
    if file.link_exists("compare") {
        file.unlink("compare")?;
    }
    let g = file.create_group("compare")?;
    let join = |f: &dyn Fn(&crate::compare::CompareRow) -> String| {
        rows.iter().map(f).collect::<Vec<_>>().join(",")
    };
    set_text_attr(&g, "formulation", &join(&|r| r.formulation.clone()))?;
    set_text_attr(&g, "backend", &join(&|r| r.backend.clone()))?;
    set_text_attr(&g, "error", &join(&|r| r.error.replace(',', ";")))?;
    type Column<'a> = (&'a str, &'a dyn Fn(&crate::compare::CompareRow) -> f64);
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
