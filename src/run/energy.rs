//! The quantities of a record integrated over the run: damper dissipation and the
//! work of the prescribed motions; and the structural part of a record.
use super::Record;
use crate::formulation::{Index1, Structural};
use crate::model::Model;

fn constraint_norms(model: &Model, t: f64, q: &[f64], qd: &[f64]) -> (f64, f64) {
    let m = model.nc();
    let mut phi = vec![0.0; m];
    model.phi(q, t, &mut phi);
    let mut rate = vec![0.0; m];
    model.phi_t(t, &mut rate);
    model.for_phi_q(q, |r, j, v| rate[r] += v * qd[j]);
    let max = |v: &[f64]| v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    (max(&phi), max(&rate))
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
    q: &[f64],
    qd: &[f64],
    dissipated: f64,
    prescribed: (f64, Vec<f64>),
    wall: f64,
) -> Record {
    let (phi_norm, phid_norm) = constraint_norms(model, t, q, qd);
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
        dissipated,
        wall,
        aero: None,
    }
}
