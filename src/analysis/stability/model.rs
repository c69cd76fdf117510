//! The linear aeroelastic model: the structure's modes about its static equilibrium
//! (mass-normalized, with the joints' damping projected on them), carried to the
//! lattice by the lattice map, and the linearized UVLM reduced to their generalized
//! forces.
use faer::Mat;
use wingdyn_aero::{LinearUvlm, ModalAero, UvlmSolver};

use super::StabilityError;
use crate::case::{CoupledAeroPlan, StructurePlan};
use crate::formulation::modes::modes;
use crate::formulation::statics::static_equilibrium;
use crate::formulation::{JointCoordinates, Structural};
use crate::model::{ModelError, Motion};

/// Wake length of the linear model where the case's wake has no `max_rows`, in
/// reference chords.
pub const DEFAULT_WAKE_CHORDS: f64 = 10.0;

/// Panels above which the linear model is refused (its load stage is differenced
/// panel by panel and its wake matrices held dense).
pub const MAX_PANELS: usize = 2048;

/// Memory of the dense wake matrices above which the model is refused, bytes.
pub const MAX_WAKE_BYTES: f64 = 4e9;

/// The structure in modal coordinates and the aerodynamics reduced to its modes.
pub struct AeroelasticModel {
    /// Natural frequencies of the modes kept, Hz.
    pub frequencies_hz: Vec<f64>,
    /// Their labels (as `wingdyn modes` gives them).
    pub labels: Vec<&'static str>,
    /// Modal damping matrix Phi^T C Phi, 1/s.
    pub damping: Mat<f64>,
    /// The linearized UVLM on the modes.
    pub aero: ModalAero,
    /// Lattice nodes at the reference (the static equilibrium), m.
    pub nodes: Vec<[f64; 3]>,
    /// Reference panel forces (3 per panel), N.
    pub forces0: Vec<f64>,
    /// Wake rows of the linear model.
    pub wake_rows: usize,
    /// States of the linearized UVLM (wake rings and two bound histories).
    pub aero_states: usize,
    /// Whether the reference carries a steady air load (then it depends on the
    /// speed and density, and a sweep builds a model per speed).
    pub loaded: bool,
    /// Iterations of the static aeroelastic reference.
    pub reference_iterations: usize,
    /// The full linearized UVLM (for the dense check of small models).
    pub linear: LinearUvlm,
    /// The modes' node displacement shapes (its inputs and outputs).
    pub shapes: Vec<Vec<[f64; 3]>>,
}

/// Builds [`AeroelasticModel`]s of one coupled case at any speed and density.
pub struct ModelBuilder<'a> {
    structure: &'a StructurePlan,
    aero: &'a CoupledAeroPlan,
    count: usize,
    rows: usize,
}

/// Iterations of the static aeroelastic reference (structure under the steady air
/// load of its own shape) before it counts as not converging.
pub const MAX_REFERENCE_ITERATIONS: usize = 100;

impl<'a> ModelBuilder<'a> {
    /// A builder with `count` modes and `rows` wake rows (default: the case's
    /// `max_rows`, else [`DEFAULT_WAKE_CHORDS`] chords), checked here.
    pub fn new(
        structure: &'a StructurePlan,
        aero: &'a CoupledAeroPlan,
        count: usize,
        rows: Option<usize>,
    ) -> Result<Self, StabilityError> {
        let d = structure.model.ndof();
        if count == 0 || count > d {
            return Err(StabilityError::Invalid(ModelError::invalid(
                "--modes",
                count,
                format!("1 ..= {d} (the structure's degrees of freedom)"),
            )));
        }
        let settings = aero.uvlm.settings();
        let rows = match rows.or(aero.config.wake.max_rows()) {
            Some(0) => {
                return Err(StabilityError::Invalid(ModelError::invalid(
                    "--wake-rows",
                    0,
                    ">= 1",
                )))
            }
            Some(r) => r,
            None => (DEFAULT_WAKE_CHORDS * settings.ref_chord / (settings.speed * settings.dt))
                .ceil() as usize,
        };
        check_size(aero, rows)?;
        Ok(Self {
            structure,
            aero,
            count,
            rows,
        })
    }

    /// The case's own speed and density.
    pub fn case_flow(&self) -> (f64, f64) {
        let s = self.aero.uvlm.settings();
        (s.speed, s.density)
    }

    /// The UVLM of the case at `speed` and `density`, its step scaled to keep the
    /// wake panels' length.
    fn solver_at(&self, speed: f64, density: f64) -> Result<UvlmSolver, StabilityError> {
        let mut settings = self.aero.uvlm.settings().clone();
        settings.dt *= settings.speed / speed;
        settings.speed = speed;
        settings.density = density;
        Ok(UvlmSolver::new(settings, self.aero.uvlm.dims().to_vec())?)
    }

    /// The model about the static aeroelastic equilibrium at `speed` and `density`.
    pub fn at(&self, speed: f64, density: f64) -> Result<AeroelasticModel, StabilityError> {
        let mut model = self.structure.model.clone();
        // The analysis is about the structure at rest: a prescribed root is held.
        model.root.motion = Motion::Fixed;
        let mut jc = JointCoordinates::new(model)?;
        let uvlm = self.solver_at(speed, density)?;
        let (loaded, reference_iterations) = self.static_reference(&mut jc, &uvlm, speed)?;
        let md = modes(&mut jc, self.count)?;
        let theta = md.equilibrium.clone();
        let nodes = lattice_at(&mut jc, self.aero, &theta, None);
        let shapes: Vec<Vec<[f64; 3]>> = md
            .shapes
            .iter()
            .map(|phi| node_shape(&mut jc, self.aero, &theta, phi))
            .collect();
        let lin = uvlm.linearize(&nodes, &shapes, self.rows)?;
        Ok(AeroelasticModel {
            frequencies_hz: md.frequencies_hz.clone(),
            labels: md.labels.clone(),
            damping: modal_damping(&mut jc, &theta, &md.shapes),
            aero: lin.project(&shapes),
            forces0: lin.forces0.clone(),
            aero_states: lin.states(),
            wake_rows: self.rows,
            loaded,
            reference_iterations,
            nodes,
            linear: lin,
            shapes,
        })
    }

    /// Set the structure's external load to the steady air load of its own static
    /// shape (fixed-point iteration: load at the shape, shape under the load); say
    /// whether there is one, and the iterations taken. Past the divergence speed
    /// there is no such shape.
    fn static_reference(
        &self,
        jc: &mut JointCoordinates,
        uvlm: &UvlmSolver,
        speed: f64,
    ) -> Result<(bool, usize), StabilityError> {
        let nq = jc.model().nq();
        let mut external = vec![0.0; nq];
        let mut change = f64::INFINITY;
        for it in 1..=MAX_REFERENCE_ITERATIONS {
            jc.model_mut().external.copy_from_slice(&external);
            let theta = static_equilibrium(jc).map_err(|e| StabilityError::Reference {
                speed,
                reason: e.to_string(),
            })?;
            let nodes = lattice_at(jc, self.aero, &theta, None);
            let loads =
                uvlm.steady_loads(&nodes, self.rows)
                    .map_err(|e| StabilityError::Reference {
                        speed,
                        reason: format!("the steady air load of a shape on the way: {e}"),
                    })?;
            let mut next = vec![0.0; nq];
            self.aero.map.add_forces(&loads.node_forces, &mut next);
            let size = norm(&next);
            change = norm(
                &next
                    .iter()
                    .zip(&external)
                    .map(|(a, b)| a - b)
                    .collect::<Vec<_>>(),
            );
            external = next;
            if change <= 1e-10 * size || size == 0.0 {
                jc.model_mut().external.copy_from_slice(&external);
                return Ok((size > 0.0, it));
            }
        }
        Err(StabilityError::Reference {
            speed,
            reason: format!(
                "the steady air load and the static shape did not settle in                  {MAX_REFERENCE_ITERATIONS} iterations (last change {} N): past the                  divergence speed, or too near it",
                crate::model::readable(change)
            ),
        })
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

impl AeroelasticModel {
    /// Number of modes.
    pub fn modes(&self) -> usize {
        self.frequencies_hz.len()
    }
}

/// Refuse a lattice whose linear model would not fit the dense analysis.
fn check_size(aero: &CoupledAeroPlan, rows: usize) -> Result<(), StabilityError> {
    let dims = aero.uvlm.dims();
    let panels: usize = dims.iter().map(|d| d.panels()).sum();
    if panels > MAX_PANELS {
        return Err(StabilityError::Invalid(ModelError::invalid(
            "aero.surface (nc x ns)",
            panels,
            format!("at most {MAX_PANELS} panels for the linear analysis"),
        )));
    }
    let rings: usize = dims.iter().map(|d| d.ns * rows).sum();
    let bytes = 8.0 * rings as f64 * 4.0 * panels as f64;
    if bytes > MAX_WAKE_BYTES {
        return Err(StabilityError::Invalid(ModelError::invalid(
            "--wake-rows",
            rows,
            format!(
                "a wake whose dense matrices fit in {} GB ({} GB asked): fewer rows",
                MAX_WAKE_BYTES / 1e9,
                crate::model::readable(bytes / 1e9)
            ),
        )));
    }
    Ok(())
}

/// Lattice nodes with the structure at joint coordinates `theta` (plus `h phi`).
fn lattice_at(
    jc: &mut JointCoordinates,
    aero: &CoupledAeroPlan,
    theta: &[f64],
    step: Option<(f64, &[f64])>,
) -> Vec<[f64; 3]> {
    let d = theta.len();
    let mut y = vec![0.0; 2 * d];
    for i in 0..d {
        y[i] = theta[i] + step.map_or(0.0, |(h, phi)| h * phi[i]);
    }
    let n = jc.model().nq();
    let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
    jc.natural(0.0, &y, &mut q, &mut qd);
    let mut nodes = vec![[0.0; 3]; aero.map.nodes.len()];
    aero.map.positions(&q, &mut nodes);
    nodes
}

/// Node displacements per unit amplitude of mode `phi` (central differences of the
/// lattice's pose; the pose is smooth in the joint coordinates).
fn node_shape(
    jc: &mut JointCoordinates,
    aero: &CoupledAeroPlan,
    theta: &[f64],
    phi: &[f64],
) -> Vec<[f64; 3]> {
    let size = phi.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    let h = 1e-6 / size;
    let plus = lattice_at(jc, aero, theta, Some((h, phi)));
    let minus = lattice_at(jc, aero, theta, Some((-h, phi)));
    plus.iter()
        .zip(&minus)
        .map(|(p, m)| std::array::from_fn(|k| (p[k] - m[k]) / (2.0 * h)))
        .collect()
}

/// Phi^T C Phi, C = -dQ/dtheta' at rest (central differences of the generalized
/// force in the joint rates: the joints' dampers; the rates' quadratic terms cancel).
fn modal_damping(jc: &mut JointCoordinates, theta: &[f64], shapes: &[Vec<f64>]) -> Mat<f64> {
    let d = theta.len();
    let h = 1e-6;
    let mut c = Mat::<f64>::zeros(d, d);
    let mut rate = vec![0.0; d];
    for j in 0..d {
        rate[j] = h;
        let plus = jc.reduced(theta, &rate, 0.0).1;
        rate[j] = -h;
        let minus = jc.reduced(theta, &rate, 0.0).1;
        rate[j] = 0.0;
        for i in 0..d {
            c[(i, j)] = -(plus[i] - minus[i]) / (2.0 * h);
        }
    }
    let m = shapes.len();
    Mat::from_fn(m, m, |a, b| {
        (0..d)
            .map(|i| {
                (0..d)
                    .map(|j| shapes[a][i] * c[(i, j)] * shapes[b][j])
                    .sum::<f64>()
            })
            .sum()
    })
}
