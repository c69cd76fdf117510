//! The quantities of a record integrated over the run: damper dissipation and the
//! work of the prescribed motions; and the structural part of a record.
use wingdyn_solver::Form;

use super::{Record, RunError};
use crate::formulation::{Index1, Structural};
use crate::model::Model;

/// The largest violation of the constraints at each level at `(t, q, q', q'')`:
/// positions, velocities, and accelerations where `q''` is known (0 otherwise).
/// `phi_t` and `gamma` write every row, so one buffer serves the three levels.
fn constraint_norms(
    model: &Model,
    t: f64,
    (q, qd, qdd): (&[f64], &[f64], Option<&[f64]>),
) -> (f64, f64, f64) {
    let m = model.nc();
    let max = |v: &[f64]| v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let mut level = vec![0.0; m];
    model.phi(q, t, &mut level);
    let position = max(&level);
    model.velocity_constraints(q, qd, t, &mut level);
    let velocity = max(&level);
    let acceleration = qdd.map_or(0.0, |qdd| {
        model.acceleration_constraints(q, qd, qdd, t, &mut level);
        max(&level)
    });
    (position, velocity, acceleration)
}

/// Damper dissipation since the start, by the trapezoidal rule over the times it is
/// sampled at.
#[derive(Debug, Default)]
pub(crate) struct Dissipation {
    last: Option<(f64, f64)>,
    total: f64,
}

impl Dissipation {
    /// Sample the damping power at `t`; returns the energy dissipated so far (J).
    pub(crate) fn sample(&mut self, model: &Model, t: f64, q: &[f64], qd: &[f64]) -> f64 {
        let power = model.damping_power(q, qd);
        if let Some((tp, pp)) = self.last {
            self.total += 0.5 * (power + pp) * (t - tp);
        }
        self.last = Some((t, power));
        self.total
    }
}

/// The multipliers of the rheonomic constraints (the prescribed root's rows and the
/// drives), from the index-1 system at the sampled state (the same equations every
/// formulation integrates, so their values agree to the integration tolerance), and
/// the work they do, `int lambda^T Phi_t dt` (the constraint force `-Phi_q^T lambda`
/// has power `-lambda^T Phi_q q' = lambda^T Phi_t` on the constraint manifold), by
/// the trapezoidal rule over the samples.
pub(crate) struct PrescribedWork {
    index1: Option<Index1>,
    phit: Vec<f64>,
    last: Option<(f64, f64)>,
    total: f64,
}

impl PrescribedWork {
    /// For `model`; nothing is computed if nothing moves by prescription.
    pub(crate) fn new(model: &Model) -> Self {
        let moving = !model.root.motion.is_fixed() || !model.drives.is_empty();
        Self {
            index1: moving.then(|| Index1::new(model.clone(), 0.0, 0.0, false)),
            phit: vec![0.0; model.nc()],
            last: None,
            total: 0.0,
        }
    }

    /// Sample at `(t, q, q')` with `model`'s current external loads: the work so
    /// far (J) and the drive forces (N). NaN if the augmented matrix is singular
    /// there (the integration itself would have failed first).
    pub(crate) fn sample(
        &mut self,
        model: &Model,
        t: f64,
        q: &[f64],
        qd: &[f64],
    ) -> (f64, Vec<f64>) {
        let Some(i1) = self.index1.as_mut() else {
            return (0.0, Vec::new());
        };
        i1.model_mut().external.copy_from_slice(&model.external);
        let (power, forces) = match i1.multipliers(t, q, qd) {
            Ok(lambda) => {
                model.phi_t(t, &mut self.phit);
                let p = lambda.iter().zip(&self.phit).map(|(l, p)| l * p).sum();
                (p, lambda[model.drive_row()..].iter().map(|l| -l).collect())
            }
            Err(_) => (f64::NAN, vec![f64::NAN; model.drives.len()]),
        };
        if let Some((tp, pp)) = self.last {
            self.total += 0.5 * (power + pp) * (t - tp);
        }
        self.last = Some((t, power));
        (self.total, forces)
    }
}

/// The structural part of a record at `(t, q, q')` (no air loads).
pub(crate) fn structural_record(
    model: &Model,
    t: f64,
    (q, qd, qdd): (&[f64], &[f64], Option<&[f64]>),
    dissipated: f64,
    prescribed: (f64, Vec<f64>),
    wall: f64,
) -> Record {
    let (phi_norm, phid_norm, phidd_norm) = constraint_norms(model, t, (q, qd, qdd));
    Record {
        prescribed_work: prescribed.0,
        drive_forces: prescribed.1,
        t,
        angles: model.joint_angles(q),
        rates: model.joint_rates(q, qd),
        energy: model.energy(q, qd),
        q: q.to_vec(),
        qd: qd.to_vec(),
        phi_norm,
        phid_norm,
        phidd_norm,
        projected: 0.0,
        dissipated,
        wall,
        aero: None,
    }
}

/// The share of the energy in play by which a structure-only run's energy balance may
/// grow before it warns: `E(t) + dissipated - prescribed work - E(0)` above this
/// fraction of the largest kinetic energy so far plus the dissipated and prescribed
/// energy. A sound integration keeps the balance to about its tolerance; energy
/// created by the integrator (an explicit method at too loose a tolerance on a stiff
/// chain) grows it by orders of magnitude. Numerical dissipation (energy lost) does
/// not warn.
pub const ENERGY_GROWTH_WARNING: f64 = 0.05;

/// The share of the energy in play by which the balance may grow before the run
/// fails ([`RunError::EnergyCreated`]): an integration that has created
/// half the energy of the motion gives a wrong answer, which must not end as a
/// completed run (index-3 with IDA at rtol 1e-4 on a six-body chain doubled its
/// energy over 10 s, its velocities outside the error test).
pub const ENERGY_GROWTH_FAILURE: f64 = 0.5;

/// Watches the energy balance of a structure-only run and warns once when it grows
/// (see [`ENERGY_GROWTH_WARNING`]). Runs with time-dependent loads or held external
/// forces, whose work the balance does not carry, are not watched.
#[derive(Debug)]
pub(crate) struct EnergyGuard {
    watched: bool,
    start: Option<f64>,
    in_play: f64,
    warned: bool,
    /// What to do about it, for the equations of `form`.
    remedy: &'static str,
    /// `(t, growth, in play)` where the growth passed [`ENERGY_GROWTH_FAILURE`].
    failed: Option<(f64, f64, f64)>,
}

impl EnergyGuard {
    /// The guard of `model` integrated in `form`.
    pub(crate) fn new(model: &Model, form: Form) -> Self {
        Self {
            watched: model.loads.is_empty() && model.external.iter().all(|v| *v == 0.0),
            start: None,
            in_play: 0.0,
            warned: false,
            remedy: if form.index() >= 3 {
                "the index-3 form leaves the velocities out of IDA's error test: use ggl, \
                 index-1 or generalized-alpha, or tighten solver.backend's rtol"
            } else {
                "tighten solver.backend's rtol or use an implicit backend \
                 (generalized-alpha, ida, diffsol-bdf)"
            },
            failed: None,
        }
    }

    /// The run's failure once the balance has grown past [`ENERGY_GROWTH_FAILURE`].
    pub(crate) fn failure(&self) -> Option<RunError> {
        self.failed
            .map(|(t, growth, in_play)| RunError::EnergyCreated {
                t,
                growth: four_digits(growth),
                in_play: four_digits(in_play),
                percent: 100.0 * growth / in_play,
                remedy: self.remedy,
            })
    }

    /// Observe the balance of `record`; the warning the first time it has grown.
    pub(crate) fn observe(&mut self, r: &Record) -> Option<String> {
        if !self.watched || self.failed.is_some() {
            return None;
        }
        let balance = r.energy.total() + r.dissipated - r.prescribed_work;
        let e0 = *self.start.get_or_insert(balance);
        self.in_play = self.in_play.max(r.energy.kinetic);
        let scale = self.in_play + r.dissipated.abs() + r.prescribed_work.abs();
        let growth = balance - e0;
        if scale > 0.0 && growth > ENERGY_GROWTH_FAILURE * scale {
            self.failed = Some((r.t, growth, scale));
        }
        if self.warned {
            return None;
        }
        if scale > 0.0 && growth > ENERGY_GROWTH_WARNING * scale {
            self.warned = true;
            return Some(format!(
                "the energy balance grew by {} J at t = {} s, {:.0} % of the {} J in play \
                 (/structure/energy/total): the integration creates energy; {}",
                four_digits(growth),
                crate::model::readable(r.t),
                100.0 * growth / scale,
                four_digits(scale),
                self.remedy
            ));
        }
        None
    }
}

/// `v` to four significant digits, for a message.
fn four_digits(v: f64) -> String {
    crate::model::readable(format!("{v:.3e}").parse().unwrap_or(v))
}
