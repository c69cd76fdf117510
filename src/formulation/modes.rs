//! Linear modes about the static equilibrium, from the joint-coordinate
//! linearization `M_bar theta'' + K_bar theta = 0`, with faer's
//! Cholesky factorization and self-adjoint eigensolver.
use faer::Side;

use crate::formulation::statics::{linearization, static_equilibrium};
use crate::formulation::{JointCoordinates, Structural};
use crate::model::{JointKind, Model, ModelError, Motion};

/// Natural frequencies and mass-normalized shapes.
#[derive(Debug, Clone)]
pub struct Modes {
    /// Natural frequencies (Hz), ascending.
    pub frequencies_hz: Vec<f64>,
    /// Mode shapes in joint coordinates, mass-normalized (`phi^T M_bar phi = 1`).
    pub shapes: Vec<Vec<f64>>,
    /// "bending" or "torsion" (chains of universal joints), from where the mode's
    /// strain energy lies; otherwise the kind of coordinate with the largest share of
    /// it ("rotation" or "translation").
    pub labels: Vec<&'static str>,
    /// Fraction of each mode's strain energy in the bending springs (universal
    /// joints' axes across the chain; see `axis_labels`).
    pub bending_fraction: Vec<f64>,
    /// Joint coordinates of the static equilibrium.
    pub equilibrium: Vec<f64>,
}

impl Modes {
    /// The first `count` of these modes (each mode is computed on its own from the
    /// same eigendecomposition, so these are the modes `modes(jc, count)` gives).
    pub fn first(&self, count: usize) -> Modes {
        let n = count.min(self.frequencies_hz.len());
        Modes {
            frequencies_hz: self.frequencies_hz[..n].to_vec(),
            shapes: self.shapes[..n].to_vec(),
            labels: self.labels[..n].to_vec(),
            bending_fraction: self.bending_fraction[..n].to_vec(),
            equilibrium: self.equilibrium.clone(),
        }
    }
}

/// Label of each coordinate of joint `j`, from what its axis does: a universal
/// joint's axis along the chain (within 45 degrees of the line from the joint to the
/// next joint on its child, or to the child's centre of mass at a tip) twists it,
/// "torsion"; one across the chain bends it, "bending". Revolute and spherical
/// joints give "rotation", prismatic "translation".
fn axis_labels(model: &Model, j: usize) -> Vec<&'static str> {
    let joint = &model.joints[j];
    match joint.kind {
        JointKind::Universal => {
            let next = model
                .joints
                .iter()
                .find(|k| k.parent == joint.child)
                .map_or(model.bodies[joint.child].cg, |k| k.point);
            let along = next - joint.point;
            joint
                .axes
                .iter()
                .map(|a| {
                    let n = along.norm();
                    if n > 0.0 && (a.dot(&along) / n).abs() >= std::f64::consts::FRAC_1_SQRT_2 {
                        "torsion"
                    } else {
                        "bending"
                    }
                })
                .collect()
        }
        JointKind::Prismatic => vec!["translation"],
        k => vec!["rotation"; k.dof()],
    }
}

/// The first `count` modes about the static equilibrium.
pub fn modes(jc: &mut JointCoordinates, count: usize) -> Result<Modes, ModelError> {
    let d = jc.model().ndof();
    if count == 0 || count > d {
        return Err(ModelError::invalid(
            "count",
            count,
            format!("1 ..= {d} (the number of joint coordinates)"),
        ));
    }
    let theta = static_equilibrium(jc)?;
    let saved = std::mem::replace(&mut jc.model_mut().root.motion, Motion::Fixed);
    let out = (|| {
        let (mbar, k) = linearization(jc, &theta);
        let llt = mbar.llt(Side::Lower).map_err(|_| ModelError::Singular {
            what: "reduced mass matrix",
            t: 0.0,
            hint: "a joint axis carries no inertia",
        })?;
        let l = llt.L();
        // A = L^-1 K L^-T, symmetric.
        let mut x = k.clone();
        l.solve_lower_triangular_in_place(x.as_mut());
        let mut a = x.transpose().to_owned();
        l.solve_lower_triangular_in_place(a.as_mut());
        let evd = a
            .self_adjoint_eigen(Side::Lower)
            .map_err(|_| ModelError::Singular {
                what: "eigenproblem",
                t: 0.0,
                hint: "non-finite stiffness",
            })?;
        let s = evd.S();
        let u = evd.U();
        let stiff: Vec<f64> = jc
            .model()
            .joints
            .iter()
            .flat_map(|j| j.stiffness.clone())
            .collect();
        let kinds: Vec<&'static str> = (0..jc.model().joints.len())
            .flat_map(|j| axis_labels(jc.model(), j))
            .collect();
        let mut modes = Modes {
            frequencies_hz: vec![],
            shapes: vec![],
            labels: vec![],
            bending_fraction: vec![],
            equilibrium: theta.clone(),
        };
        for m in 0..count {
            let lam = s[m];
            modes
                .frequencies_hz
                .push(lam.max(0.0).sqrt() / (2.0 * std::f64::consts::PI));
            let mut phi = u.col(m).to_owned();
            l.transpose()
                .solve_upper_triangular_in_place(phi.as_mat_mut());
            let mut shape: Vec<f64> = (0..d).map(|i| phi[i]).collect();
            // Sign convention: the largest component positive.
            let big = shape
                .iter()
                .copied()
                .fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a });
            if big < 0.0 {
                shape.iter_mut().for_each(|v| *v = -*v);
            }
            // Strain energy per coordinate; where the springs carry none (pendulums),
            // the modal kinetic energy per coordinate instead.
            let mut share: Vec<f64> = (0..d).map(|i| stiff[i] * shape[i] * shape[i]).collect();
            if share.iter().all(|v| *v == 0.0) {
                share = (0..d).map(|i| mbar[(i, i)] * shape[i] * shape[i]).collect();
            }
            let total: f64 = share.iter().sum();
            // (A fold from +0: an empty float sum is -0.)
            let eb: f64 = (0..d)
                .filter(|&i| kinds[i] == "bending")
                .map(|i| share[i])
                .fold(0.0, |a, b| a + b);
            let frac = eb / total.max(f64::MIN_POSITIVE);
            modes.bending_fraction.push(frac);
            let label = if kinds.iter().all(|k| *k == "bending" || *k == "torsion") {
                if frac >= 0.5 {
                    "bending"
                } else {
                    "torsion"
                }
            } else {
                let top = (0..d)
                    .max_by(|&a, &b| share[a].total_cmp(&share[b]))
                    .unwrap_or(0);
                kinds.get(top).copied().unwrap_or("rotation")
            };
            modes.labels.push(label);
            modes.shapes.push(shape);
        }
        Ok(modes)
    })();
    jc.model_mut().root.motion = saved;
    out
}

/// Projection of joint-coordinate responses on mass-normalized modes:
/// `eta_i = phi_i^T M_bar (theta - theta_eq)`, with `M_bar` at the equilibrium, so
/// that `theta - theta_eq = sum_i eta_i phi_i` for a response in the span of the
/// modes.
#[derive(Debug, Clone)]
pub struct ModalProjection {
    /// Rows `phi_i^T M_bar`.
    pub rows: Vec<Vec<f64>>,
    /// Static equilibrium `theta_eq`.
    pub equilibrium: Vec<f64>,
}

impl ModalProjection {
    /// The projection onto `modes` (computed about their equilibrium).
    pub fn new(jc: &mut JointCoordinates, modes: &Modes) -> Self {
        let eq = modes.equilibrium.clone();
        let zero = vec![0.0; eq.len()];
        let (mbar, _) = jc.reduced(&eq, &zero, 0.0);
        let rows = modes
            .shapes
            .iter()
            .map(|phi| {
                (0..eq.len())
                    .map(|k| (0..eq.len()).map(|j| phi[j] * mbar[(j, k)]).sum())
                    .collect()
            })
            .collect();
        Self {
            rows,
            equilibrium: eq,
        }
    }

    /// Modal amplitudes of the joint coordinates `theta`.
    pub fn amplitudes(&self, theta: &[f64]) -> Vec<f64> {
        self.rows
            .iter()
            .map(|row| {
                row.iter()
                    .zip(theta.iter().zip(&self.equilibrium))
                    .map(|(a, (t, e))| a * (t - e))
                    .sum()
            })
            .collect()
    }
}
