//! The initial state of a `[system]` case in joint coordinates: the joints' given
//! coordinates and rates, or rates fitted to the bodies' initial velocities.
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use nalgebra::Vector3;

use super::{v, SystemConfig};
use crate::formulation::JointCoordinates;
use crate::model::{JointKind, Model, ModelError, SlotKind};

impl SystemConfig {
    /// Initial joint coordinates and rates from the joints' `initial` and
    /// `initial_rate` (zero where not given).
    pub fn initial_joint_state(&self) -> (Vec<f64>, Vec<f64>) {
        let (mut th, mut thd) = (Vec::new(), Vec::new());
        for j in &self.joints {
            let d = JointKind::from(j.kind).dof();
            let pick = |x: &[f64]| {
                if x.len() == d {
                    x.to_vec()
                } else {
                    vec![0.0; d]
                }
            };
            th.extend(pick(&j.initial));
            thd.extend(pick(&j.initial_rate));
        }
        (th, thd)
    }

    /// Initial joint rates: the joints' `initial_rate`, or, where bodies are given
    /// an initial velocity, the rates whose motion is closest to it in the kinetic
    /// energy norm, `(R^T M R) theta' = R^T M q'_wanted` (exact when the velocities
    /// fit the joints).
    pub fn initial_rates(
        &self,
        jc: &mut JointCoordinates,
        theta0: &[f64],
        theta_d0: &[f64],
    ) -> Result<Vec<f64>, ModelError> {
        if self
            .bodies
            .iter()
            .all(|b| b.velocity.is_none() && b.angular_velocity.is_none())
        {
            return Ok(theta_d0.to_vec());
        }
        let k = jc.kinematics(theta0, theta_d0, 0.0).clone();
        let model = jc_model(jc);
        let mut want = k.qd.clone();
        for (i, b) in self.bodies.iter().enumerate() {
            if b.velocity.is_none() && b.angular_velocity.is_none() {
                continue;
            }
            let body = &model.bodies[i];
            let w = v(&b.angular_velocity.unwrap_or_default());
            let vg = v(&b.velocity.unwrap_or_default());
            // Current centre of mass from the body's pose.
            let c = body.local_coords(&body.cg);
            let cg = model.point(i, &body.shape(&c), &k.q);
            for s in body.all_slots() {
                let x = Vector3::new(k.q[3 * s], k.q[3 * s + 1], k.q[3 * s + 2]);
                let xd = match model.slot_kinds[s] {
                    SlotKind::Point => vg + w.cross(&(x - cg)),
                    SlotKind::Vector => w.cross(&x),
                };
                want[3 * s..3 * s + 3].copy_from_slice(xd.as_slice());
            }
        }
        let d = model.ndof();
        let n = model.nq();
        let mut mw = vec![0.0; n];
        model.mass_mul(&want, &mut mw);
        let mut mr = Mat::zeros(n, d);
        model.mass_mul_mat(&k.r, &mut mr);
        let mbar = k.r.transpose() * &mr;
        let mut rhs = Mat::from_fn(d, 1, |i, _| {
            (0..n).map(|j| k.r[(j, i)] * mw[j]).sum::<f64>()
        });
        let llt = mbar.llt(Side::Lower).map_err(|_| ModelError::Singular {
            what: "reduced mass matrix R^T M R (initial velocities)",
            t: 0.0,
            hint: "a joint axis carries no inertia",
        })?;
        llt.solve_in_place(rhs.as_mut());
        Ok((0..d).map(|i| rhs[(i, 0)]).collect())
    }
}

/// The model of `jc`.
fn jc_model(jc: &JointCoordinates) -> &Model {
    use crate::formulation::Structural;
    jc.model()
}
