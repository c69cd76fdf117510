//! The equations of motion in four formulations, each a [`Problem`] for the solver
//! interface:
//!
//! | formulation | unknowns | form |
//! | --- | --- | --- |
//! | [`JointCoordinates`] | `theta, theta'` | explicit ODE `R^T M R theta'' = R^T (Q - M (R' theta' + s'))` |
//! | [`Index1`] | `q, q'` | explicit ODE, accelerations from `[M Phi_q^T; Phi_q 0]` with optional Baumgarte terms |
//! | [`Ggl`] | `q, v, lambda, mu` | stabilized index-2 DAE, constant mass `diag(I, M, 0, 0)` |
//! | [`Index3`] | `q, v, lambda` | index-3 DAE, constant mass `diag(I, M, 0)` |
mod bodywise;
mod dae;
mod index1;
mod joint;
pub mod kinematics;
mod kkt;
pub mod modes;
pub mod statics;

pub use dae::{Ggl, Index3};
pub use index1::Index1;
pub(crate) use index1::{project as project_onto, Thresholds as ProjectionThresholds};
pub use joint::JointCoordinates;

use faer::Mat;
use serde::{Deserialize, Serialize};
use wingdyn_solver::{Form, Problem};

use crate::model::Model;

/// Which formulation a run uses (case field `formulation`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum FormulationKind {
    /// Velocity transformation to joint coordinates (open trees only).
    #[default]
    JointCoordinates,
    /// Index-1 with optional Baumgarte stabilization and projection (`index-1`;
    /// `index1` also accepted).
    #[serde(rename = "index-1", alias = "index1")]
    Index1 {
        /// Baumgarte velocity gain alpha (1/s).
        #[serde(default)]
        alpha: f64,
        /// Baumgarte position gain beta (1/s).
        #[serde(default)]
        beta: f64,
        /// Project positions and velocities onto the constraints after every output step.
        #[serde(default = "yes")]
        projection: bool,
    },
    /// Stabilized index-2 (Gear-Gupta-Leimkuhler).
    Ggl,
    /// The index-3 DAE as it stands (`index-3`; `index3` also accepted).
    #[serde(rename = "index-3", alias = "index3")]
    Index3,
}

fn yes() -> bool {
    true
}

/// The formulations by name, as case files, the command line and output spell them.
pub const FORMULATION_NAMES: [&str; 4] = ["joint-coordinates", "index-1", "ggl", "index-3"];

impl FormulationKind {
    /// The formulation called `name` (one of [`FORMULATION_NAMES`], or `index1` /
    /// `index3`), with its options at their defaults (index-1: projection, no
    /// Baumgarte terms).
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "joint-coordinates" => Self::JointCoordinates,
            "index-1" | "index1" => Self::Index1 {
                alpha: 0.0,
                beta: 0.0,
                projection: true,
            },
            "ggl" => Self::Ggl,
            "index-3" | "index3" => Self::Index3,
            _ => return None,
        })
    }

    /// Every formulation with its default options.
    pub fn all() -> Vec<Self> {
        FORMULATION_NAMES
            .iter()
            .filter_map(|n| Self::from_name(n))
            .collect()
    }

    /// The form its equations take ([`Problem::form`] of its problem), which decides
    /// the backends that can integrate it.
    pub fn form(&self) -> Form {
        match self {
            Self::JointCoordinates | Self::Index1 { .. } => Form::Explicit,
            Self::Ggl => Form::Mass { index: 2 },
            Self::Index3 => Form::Mass { index: 3 },
        }
    }

    /// Name for tables and output.
    pub fn name(&self) -> &'static str {
        match self {
            Self::JointCoordinates => "joint-coordinates",
            Self::Index1 { .. } => "index-1",
            Self::Ggl => "ggl",
            Self::Index3 => "index-3",
        }
    }
}

/// The accelerations `v'` of a second-order state's `y' = [q', v', ...]`, where
/// the integrator gives `y'` (the natural accelerations of the formulations whose
/// state is `[q, q', ...]`).
fn accelerations_of_rate(yp: Option<&[f64]>, qdd: &mut [f64]) -> bool {
    let n = qdd.len();
    yp.is_some_and(|yp| {
        qdd.copy_from_slice(&yp[n..2 * n]);
        true
    })
}

/// What the run loop needs from every formulation besides the [`Problem`].
pub trait Structural: Problem {
    /// The model.
    fn model(&self) -> &Model;
    /// The model, mutably (to set external loads between steps).
    fn model_mut(&mut self) -> &mut Model;
    /// Natural coordinates and velocities from the state `y` at `t`.
    fn natural(&mut self, t: f64, y: &[f64], q: &mut [f64], qd: &mut [f64]);
    /// Natural accelerations at the state `y` at `t` into `qdd`, from the
    /// integrator's `y'` there where it has one (`yp`); `false` where there are none
    /// to report: the DAE forms without `y'` (their accelerations are the
    /// integrator's), and joint coordinates, whose natural coordinates follow from
    /// the joint angles and meet every level of the constraints identically.
    fn natural_accelerations(
        &mut self,
        t: f64,
        y: &[f64],
        yp: Option<&[f64]>,
        qdd: &mut [f64],
    ) -> bool {
        let _ = (t, y, yp, qdd);
        false
    }
    /// The state for natural coordinates `(q, q')` consistent with the constraints
    /// and joint coordinates `(theta, theta')`.
    fn state_from(
        &mut self,
        t: f64,
        theta: &[f64],
        theta_d: &[f64],
        q: &[f64],
        qd: &[f64],
    ) -> Vec<f64>;
    /// Project the state onto the constraint manifold; returns the largest
    /// violation it removed, `None` when it left the state alone.
    fn project(&mut self, _t: f64, _y: &mut [f64]) -> Option<f64> {
        None
    }
    /// Whether [`Structural::correct_sample`] puts a state interpolated between
    /// steps back onto the constraints. An index-2 or index-3 state that is not
    /// corrected lands on each output instead: its interpolated positions are off
    /// the constraints by the interpolation error.
    fn corrects_samples(&self) -> bool {
        false
    }
    /// Put a state interpolated between steps (an output sample, never fed back
    /// to the integrator) onto the constraints; returns the largest violation it
    /// removed. See [`Structural::corrects_samples`].
    fn correct_sample(&mut self, _t: f64, _y: &mut [f64]) -> f64 {
        0.0
    }
    /// The generalized force of natural-coordinate forces `q_force` in the
    /// equations of the state at `y` (joint coordinates: `R^T Q`); `None` where the
    /// formulation has no coordinates of its own (linearized coupling needs them).
    fn reduce_force(&mut self, _t: f64, _y: &[f64], _q_force: &[f64]) -> Option<Vec<f64>> {
        None
    }
    /// The mass matrix of the equations of the state at `y` (joint coordinates:
    /// `R^T M R`); `None` where [`Structural::reduce_force`] is.
    fn reduced_mass(&mut self, _t: f64, _y: &[f64]) -> Option<Mat<f64>> {
        None
    }
}

/// `y = A x` for a dense faer matrix and slices.
pub(crate) fn matvec(a: &Mat<f64>, x: &[f64], y: &mut [f64]) {
    y.fill(0.0);
    for (j, &xj) in x.iter().enumerate() {
        if xj == 0.0 {
            continue;
        }
        let col = a.col(j);
        for (i, yi) in y.iter_mut().enumerate() {
            *yi += col[i] * xj;
        }
    }
}

/// `y += A^T x`.
pub(crate) fn add_matvec_t(a: &Mat<f64>, x: &[f64], y: &mut [f64]) {
    for (j, yj) in y.iter_mut().enumerate() {
        let col = a.col(j);
        let mut s = 0.0;
        for (i, &xi) in x.iter().enumerate() {
            s += col[i] * xi;
        }
        *yj += s;
    }
}
