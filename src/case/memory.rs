//! The memory a case needs, estimated from its lattice and its wake at full length,
//! and the refusal of a case that needs more than the machine has: before the run,
//! naming the field that makes it large.

use wingdyn_aero::AeroConfig;

use super::CaseFile;
use crate::model::ModelError;

/// The memory of a case's largest arrays, MB.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MemoryEstimate {
    /// The UVLM's influence matrices with their factorization and ground images.
    pub lattice_mb: f64,
    /// The wake at its full length (nodes, velocities, images and the summation's
    /// copies).
    pub wake_mb: f64,
    /// The aero steps the wake grows over.
    pub steps: f64,
}

impl MemoryEstimate {
    /// What a run takes: twice the largest arrays plus 200 MB for the program and
    /// HDF5's buffers; at least 256 MB.
    pub fn total_mb(&self) -> u64 {
        let mb = 2.0 * (self.lattice_mb + self.wake_mb) + 200.0;
        (mb.ceil() as u64).max(256)
    }
}

/// The estimate for an `[aero]` table over `steps` aero steps.
fn aero_estimate(a: &AeroConfig, steps: f64) -> MemoryEstimate {
    let panels = (a.surface.nc * a.surface.ns) as f64;
    let images = if a.ground.is_some() { 2.0 } else { 1.0 };
    let rows = a.wake.max_rows().map_or(steps, |r| (r as f64).min(steps));
    let wake_nodes = (rows + 1.0) * (a.surface.ns as f64 + 1.0) * images;
    MemoryEstimate {
        lattice_mb: 3.0 * panels * panels * 8.0 * images / 1e6,
        wake_mb: wake_nodes * 3.0 * 8.0 * 8.0 / 1e6,
        steps,
    }
}

/// The estimate of a parsed case (`None` without aerodynamics: the structure's
/// matrices are small).
pub fn estimate(file: &CaseFile) -> Option<MemoryEstimate> {
    let (aero, t_end) = match file {
        CaseFile::Structure(c) => (c.aero.as_ref()?, Some(c.solver.t_end)),
        CaseFile::Aerodynamic(c) => (&c.aero, None),
    };
    // An invalid table is refused by the validation with its field; its sizes may be
    // anything (the time grid of a lattice of 10^18 panels would not fit in memory).
    aero.validate().ok()?;
    // The aero-only run's own step count; a coupled run's from its t_end.
    let (steps, dt) = wingdyn_aero::time_grid(aero);
    let steps = t_end.map_or(steps as f64, |t| t / dt);
    Some(aero_estimate(aero, steps))
}

/// The memory a case needs, MB (256 for a case that does not parse or has no air).
pub fn memory_estimate_mb(case_text: &str) -> u64 {
    CaseFile::parse(case_text)
        .ok()
        .and_then(|f| estimate(&f))
        .map_or(256, |e| e.total_mb())
}

/// Memory available to a new process, MB (`MemAvailable` of /proc/meminfo), where the
/// system says.
fn available_mb() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024)
}

/// Refuse a case whose estimate exceeds the memory available, naming the lattice or
/// the run length, whichever dominates.
pub fn check_memory(file: &CaseFile) -> Result<(), ModelError> {
    let (Some(e), Some(available)) = (estimate(file), available_mb()) else {
        return Ok(());
    };
    let need = e.total_mb();
    if need <= available {
        return Ok(());
    }
    let length_field = match file {
        CaseFile::Structure(_) => "solver.t_end",
        CaseFile::Aerodynamic(_) => "aero.time.steps",
    };
    let (field, value) = if e.lattice_mb >= e.wake_mb {
        (
            "aero.surface.nc x aero.surface.ns",
            "the lattice".to_string(),
        )
    } else {
        (length_field, format!("{:.0} aero steps of wake", e.steps))
    };
    Err(ModelError::invalid(
        field,
        format!("{value}: about {need} MB ({:.0} MB lattice, {:.0} MB wake, doubled, + 200 MB)", e.lattice_mb, e.wake_mb),
        format!(
            "a case within the {available} MB this machine has available (fewer panels, a shorter run, or aero.wake.max_rows)"
        ),
    ))
}
