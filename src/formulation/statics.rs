//! Static equilibrium and the linearization about it, in joint coordinates: the
//! start of `initial = static` and the input of the modes.
use faer::linalg::solvers::Solve;
use faer::Mat;

use super::{JointCoordinates, Structural};
use crate::model::{ModelError, Motion};

/// Generalized force `R^T Q` at rest at `theta`.
fn static_force(jc: &mut JointCoordinates, theta: &[f64]) -> Vec<f64> {
    let zero = vec![0.0; theta.len()];
    jc.reduced(theta, &zero, 0.0).1
}

fn fd_stiffness(jc: &mut JointCoordinates, theta: &[f64]) -> Mat<f64> {
    let d = theta.len();
    let mut k = Mat::zeros(d, d);
    let mut th = theta.to_vec();
    for j in 0..d {
        let h = 1e-6;
        th[j] = theta[j] + h;
        let gp = static_force(jc, &th);
        th[j] = theta[j] - h;
        let gm = static_force(jc, &th);
        th[j] = theta[j];
        for i in 0..d {
            k[(i, j)] = -(gp[i] - gm[i]) / (2.0 * h);
        }
    }
    k
}

/// Static equilibrium in joint coordinates under gravity and constant loads
/// (Newton with a central-difference tangent), with the root held still.
pub fn static_equilibrium(jc: &mut JointCoordinates) -> Result<Vec<f64>, ModelError> {
    let saved = std::mem::replace(&mut jc.model_mut().root.motion, Motion::Fixed);
    let result = newton_equilibrium(jc);
    jc.model_mut().root.motion = saved;
    result
}

fn newton_equilibrium(jc: &mut JointCoordinates) -> Result<Vec<f64>, ModelError> {
    let d = jc.model().ndof();
    let mut theta = vec![0.0; d];
    for _ in 0..50 {
        let g = static_force(jc, &theta);
        let norm = g.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let k = fd_stiffness(jc, &theta);
        let scale = (0..d)
            .map(|i| k[(i, i)].abs())
            .fold(0.0f64, f64::max)
            .max(1.0);
        if norm <= 1e-10 * scale {
            return Ok(theta);
        }
        let mut x = Mat::from_fn(d, 1, |i, _| g[i]);
        k.partial_piv_lu().solve_in_place(x.as_mut());
        if (0..d).any(|i| !x[(i, 0)].is_finite()) {
            break;
        }
        for i in 0..d {
            theta[i] += x[(i, 0)];
        }
    }
    Err(ModelError::Singular {
        what: "static equilibrium (Newton did not converge in 50 iterations)",
        t: 0.0,
        hint: "loads too large for the springs (buckling or a mechanism)",
    })
}

/// The linearization `M_bar theta'' + K_bar (theta - theta_eq) = 0` about `theta`
/// (a static equilibrium, at rest): the reduced mass matrix and the symmetrized
/// stiffness, from central differences of the generalized force.
pub fn linearization(jc: &mut JointCoordinates, theta: &[f64]) -> (Mat<f64>, Mat<f64>) {
    let d = theta.len();
    let zero = vec![0.0; d];
    let (mbar, _) = jc.reduced(theta, &zero, 0.0);
    let mut k = fd_stiffness(jc, theta);
    for i in 0..d {
        for j in 0..i {
            let s = 0.5 * (k[(i, j)] + k[(j, i)]);
            k[(i, j)] = s;
            k[(j, i)] = s;
        }
    }
    (mbar, k)
}
