//! The integrator backends, in one registry: the case schema (`solver.backend`),
//! the command line (`--backend`), `wingdyn compare` and the examples all read this
//! file, so a backend is added here and nowhere else.
use serde::{Deserialize, Serialize};
use wingdyn_diffsol::{DiffsolBdf, DiffsolSdirk};
use wingdyn_rk::{Ali3p, Dopri5, GeneralizedAlpha, Rk4};
use wingdyn_solver::{Form, Method, SolverError, Tolerances};

use crate::model::ModelError;

/// Integrator backend and its options (`solver.backend`, docs/cases.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum BackendConfig {
    /// Classic RK4, fixed step (s).
    Rk4 {
        /// Step (s).
        dt: f64,
    },
    /// Dormand-Prince 5(4).
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
    /// SUNDIALS IDA (variable-order BDF; every formulation).
    Ida {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Largest BDF order (1 to 5).
        #[serde(default = "five")]
        max_order: u8,
    },
    /// diffsol's BDF (ODEs and index-1 DAEs).
    DiffsolBdf {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
    /// diffsol's ESDIRK34 singly diagonally implicit Runge-Kutta.
    DiffsolSdirk {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
    /// The implicit generalized-alpha method (joint coordinates, index-1, index-3):
    /// for stiff structures; a fixed step (at the aero step of a coupled case when
    /// not given), or with `rtol` and `atol` a step chosen from the local error of the
    /// coordinates.
    GeneralizedAlpha {
        /// Fixed step (s), or with `rtol` and `atol` the first step; absent: the aero
        /// step of a coupled case, or with tolerances a first step from the initial
        /// rates.
        #[serde(default)]
        dt: Option<f64>,
        /// Spectral radius at infinite frequency, in [0, 1] (1: no numerical
        /// damping; smaller damps the modes the step cannot resolve).
        #[serde(default = "default_rho_inf")]
        rho_inf: f64,
        /// Relative tolerance of the adaptive step (given with `atol`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        rtol: Option<f64>,
        /// Absolute tolerance of the adaptive step (given with `rtol`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        atol: Option<f64>,
        /// With the index-3 formulation, project the velocities onto the velocity
        /// constraints at the end of every step (which the method alone meets to
        /// O(h^2)).
        #[serde(default)]
        project_velocities: bool,
    },
    /// The index-3 augmented Lagrangian with projections (ALI3-P, trapezoidal rule,
    /// index-3 only): every level of the constraints held at each step, no
    /// numerical damping.
    Ali3p {
        /// Fixed step (s); absent: the aero step of a coupled case.
        #[serde(default)]
        dt: Option<f64>,
        /// The penalty's weight against the mass matrix ([`wingdyn_rk::PENALTY_RANGE`]);
        /// absent: chosen for the model at each start ([`wingdyn_rk::Ali3p::penalty`]).
        #[serde(default)]
        penalty: Option<f64>,
    },
}

fn five() -> u8 {
    5
}

fn default_rho_inf() -> f64 {
    0.5
}

/// Step of RK4 when a command picks it without saying one (s).
pub const DEFAULT_RK4_DT: f64 = 1e-4;
/// Tolerances of an adaptive backend when a command picks it without saying them.
pub const DEFAULT_TOLERANCES: (f64, f64) = (1e-8, 1e-10);

/// The backends by name, in the order tables list them.
pub const BACKEND_NAMES: [&str; 7] = [
    "rk4",
    "dopri5",
    "ida",
    "diffsol-bdf",
    "diffsol-sdirk",
    "generalized-alpha",
    "ali3p",
];

/// Run a job with the [`Method`] a backend configuration builds.
pub trait MethodJob {
    /// What the job gives.
    type Output;
    /// Do the job with `method`.
    fn with<M: Method>(self, method: &M) -> Self::Output;
    /// What the job gives when the method cannot be built (a backend this build
    /// lacks): `error` says why.
    fn without(self, error: SolverError) -> Self::Output;
}

impl BackendConfig {
    /// The backend called `name` (one of [`BACKEND_NAMES`]) with tolerances
    /// `(rtol, atol)` or, for RK4, the step `rk4_dt`; other options at their defaults
    /// (generalized-alpha at the aero step of a coupled case).
    pub fn from_name(
        name: &str,
        (rtol, atol): (f64, f64),
        rk4_dt: f64,
    ) -> Result<Self, ModelError> {
        Ok(match name {
            "rk4" => Self::Rk4 { dt: rk4_dt },
            "dopri5" => Self::Dopri5 { rtol, atol },
            "ida" => Self::Ida {
                rtol,
                atol,
                max_order: five(),
            },
            "diffsol-bdf" => Self::DiffsolBdf { rtol, atol },
            "diffsol-sdirk" => Self::DiffsolSdirk { rtol, atol },
            "generalized-alpha" => Self::GeneralizedAlpha {
                dt: None,
                rho_inf: default_rho_inf(),
                rtol: None,
                atol: None,
                project_velocities: false,
            },
            "ali3p" => Self::Ali3p {
                dt: None,
                penalty: None,
            },
            other => {
                return Err(ModelError::invalid(
                    "backend",
                    other,
                    BACKEND_NAMES.join(", "),
                ))
            }
        })
    }

    /// Every backend at tolerances `(rtol, atol)`, the fixed-step ones at step
    /// `fixed_dt`; generalized-alpha twice, at the fixed step and adaptive at the
    /// tolerances.
    pub fn all(tolerances: (f64, f64), fixed_dt: f64) -> Vec<Self> {
        BACKEND_NAMES
            .iter()
            .filter_map(|n| Self::from_name(n, tolerances, fixed_dt).ok())
            .flat_map(|b| match b {
                Self::GeneralizedAlpha { rho_inf, .. } => vec![
                    Self::GeneralizedAlpha {
                        dt: Some(fixed_dt),
                        rho_inf,
                        rtol: None,
                        atol: None,
                        project_velocities: false,
                    },
                    Self::GeneralizedAlpha {
                        dt: None,
                        rho_inf,
                        rtol: Some(tolerances.0),
                        atol: Some(tolerances.1),
                        project_velocities: false,
                    },
                ],
                Self::Ali3p { penalty, .. } => vec![Self::Ali3p {
                    dt: Some(fixed_dt),
                    penalty,
                }],
                b => vec![b],
            })
            .collect()
    }

    /// This backend with `other`'s tolerances where both have them (the defaults
    /// where `other` is fixed-step).
    pub fn with_tolerances_of(self, other: &Self) -> Self {
        let tol = other.tolerances().unwrap_or(DEFAULT_TOLERANCES);
        let dt = match other {
            Self::Rk4 { dt } => *dt,
            _ => DEFAULT_RK4_DT,
        };
        Self::from_name(self.name(), tol, dt).unwrap_or(self)
    }

    /// Name for tables and output.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Rk4 { .. } => "rk4",
            Self::Dopri5 { .. } => "dopri5",
            Self::Ida { .. } => "ida",
            Self::DiffsolBdf { .. } => "diffsol-bdf",
            Self::DiffsolSdirk { .. } => "diffsol-sdirk",
            Self::GeneralizedAlpha { .. } => "generalized-alpha",
            Self::Ali3p { .. } => "ali3p",
        }
    }

    /// `(rtol, atol)` of an adaptive method.
    pub fn tolerances(&self) -> Option<(f64, f64)> {
        match *self {
            Self::GeneralizedAlpha {
                rtol: Some(rtol),
                atol: Some(atol),
                ..
            } => Some((rtol, atol)),
            Self::Rk4 { .. } | Self::GeneralizedAlpha { .. } | Self::Ali3p { .. } => None,
            Self::Dopri5 { rtol, atol }
            | Self::Ida { rtol, atol, .. }
            | Self::DiffsolBdf { rtol, atol }
            | Self::DiffsolSdirk { rtol, atol } => Some((rtol, atol)),
        }
    }

    /// The relative tolerance, for adaptive methods.
    pub fn rtol(&self) -> Option<f64> {
        self.tolerances().map(|t| t.0)
    }

    /// The absolute tolerance, for adaptive methods.
    pub fn atol(&self) -> Option<f64> {
        self.tolerances().map(|t| t.1)
    }

    /// Check the options with the rules the methods themselves apply (the tolerance
    /// floor of [`Tolerances::new`]), naming the case field.
    pub fn validate(&self) -> Result<(), ModelError> {
        if let Self::GeneralizedAlpha { rtol, atol, .. } = *self {
            if rtol.is_some() != atol.is_some() {
                let (given, absent) = if rtol.is_some() {
                    ("rtol", "atol")
                } else {
                    ("atol", "rtol")
                };
                return Err(ModelError::invalid(
                    format!("solver.backend.{absent}"),
                    "absent",
                    format!(
                        "both rtol and atol for an adaptive step ({given} is given), or \
                         neither for a fixed step dt"
                    ),
                ));
            }
        }
        if let Some((rtol, atol)) = self.tolerances() {
            Tolerances::new(rtol, atol).map_err(|e| match e {
                SolverError::InvalidInput {
                    field,
                    value,
                    allowed,
                } => ModelError::invalid(format!("solver.backend.{field}"), value, allowed),
                other => ModelError::invalid("solver.backend", other.to_string(), "valid options"),
            })?;
        }
        match *self {
            Self::Rk4 { dt } if !(dt.is_finite() && dt > 0.0) => Err(ModelError::invalid(
                "solver.backend.dt",
                dt,
                "a finite number > 0 s",
            )),
            Self::Ida { max_order, .. } if !(1..=5).contains(&max_order) => Err(
                ModelError::invalid("solver.backend.max_order", max_order, "1 ..= 5"),
            ),
            Self::GeneralizedAlpha { dt: Some(dt), .. } if !(dt.is_finite() && dt > 0.0) => Err(
                ModelError::invalid("solver.backend.dt", dt, "a finite number > 0 s"),
            ),
            Self::GeneralizedAlpha { rho_inf, .. } if !(0.0..=1.0).contains(&rho_inf) => Err(
                ModelError::invalid("solver.backend.rho_inf", rho_inf, "0 <= rho_inf <= 1"),
            ),
            Self::Ali3p { dt: Some(dt), .. } if !(dt.is_finite() && dt > 0.0) => Err(
                ModelError::invalid("solver.backend.dt", dt, "a finite number > 0 s"),
            ),
            Self::Ali3p {
                penalty: Some(penalty),
                ..
            } if !(penalty.is_finite()
                && (wingdyn_rk::PENALTY_RANGE.0..=wingdyn_rk::PENALTY_RANGE.1)
                    .contains(&penalty)) =>
            {
                let (low, high) = wingdyn_rk::PENALTY_RANGE;
                Err(ModelError::invalid(
                    "solver.backend.penalty",
                    penalty,
                    format!("{low:e} ..= {high:e} (the penalty's weight against the mass matrix)"),
                ))
            }
            _ => Ok(()),
        }
    }

    /// Whether this build has the backend (IDA needs the `ida` feature).
    pub fn available(&self) -> bool {
        !matches!(self, Self::Ida { .. }) || cfg!(feature = "ida")
    }

    /// Whether the method takes equations of `form` (its own [`Method::check_form`]).
    pub fn check_form(&self, form: Form) -> Result<(), SolverError> {
        struct Check(Form);
        impl MethodJob for Check {
            type Output = Result<(), SolverError>;
            fn with<M: Method>(self, method: &M) -> Self::Output {
                method.check_form(self.0)
            }
            fn without(self, error: SolverError) -> Self::Output {
                Err(error)
            }
        }
        self.with_method(Check(form))
    }

    /// Run `job` with the method this configuration builds; a backend this build
    /// lacks gives its job no method and returns the error saying so.
    pub fn with_method<J: MethodJob>(&self, job: J) -> J::Output {
        match *self {
            Self::Rk4 { dt } => job.with(&Rk4::new(dt)),
            Self::Dopri5 { rtol, atol } => job.with(&Dopri5::new(rtol, atol)),
            Self::DiffsolBdf { rtol, atol } => job.with(&DiffsolBdf::new(rtol, atol)),
            Self::DiffsolSdirk { rtol, atol } => job.with(&DiffsolSdirk::new(rtol, atol)),
            Self::GeneralizedAlpha {
                dt,
                rho_inf,
                rtol: Some(rtol),
                atol: Some(atol),
                project_velocities,
            } => {
                let method = GeneralizedAlpha::adaptive(rtol, atol, rho_inf)
                    .with_velocity_projection(project_velocities);
                job.with(&dt.map_or(method, |h| method.with_first_step(h)))
            }
            Self::GeneralizedAlpha {
                dt: Some(dt),
                rho_inf,
                project_velocities,
                ..
            } => job.with(
                &GeneralizedAlpha::new(dt, rho_inf).with_velocity_projection(project_velocities),
            ),
            Self::Ali3p {
                dt: Some(dt),
                penalty,
            } => job.with(&Ali3p {
                penalty,
                ..Ali3p::new(dt)
            }),
            // The plan sets the step of a coupled case; a structural one must give it.
            Self::GeneralizedAlpha { dt: None, .. } | Self::Ali3p { dt: None, .. } => {
                job.without(SolverError::invalid(
                    "dt",
                    "absent",
                    "a step, rtol and atol, or a coupled case whose aero step it takes",
                ))
            }
            #[cfg(feature = "ida")]
            Self::Ida {
                rtol,
                atol,
                max_order,
            } => {
                let mut m = wingdyn_ida::Ida::new(rtol, atol);
                m.max_order = max_order;
                job.with(&m)
            }
            #[cfg(not(feature = "ida"))]
            Self::Ida { .. } => job.without(SolverError::UnsupportedForm {
                method: "ida",
                form: "any problem".into(),
                hint: "this build has no SUNDIALS IDA (built without the `ida` feature); \
                       use diffsol-bdf or diffsol-sdirk"
                    .into(),
            }),
        }
    }
}
