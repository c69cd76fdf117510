//! The `[coupling]` table of a coupled case: the scheme and its options
//! (docs/coupling.md), and the rule that the run is a whole number of aero steps.
use serde::{Deserialize, Serialize};

use crate::model::ModelError;

/// How the structure and the air loads are coupled within an aero step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// Loads from the start of the step (optionally extrapolated), one solve per step.
    Loose,
    /// Sub-iterations of each step until the loads converge.
    Strong,
    /// Loose until the guard trips (docs/coupling.md), then linearized on joint
    /// coordinates and strong on the other formulations.
    #[default]
    Auto,
    /// Strong coupling's fixed point in one Newton step, one load solve per step
    /// (joint coordinates; docs/coupling.md): the loads' finite-difference Jacobian
    /// and the structure's linear response over the step give the trapezoidal hold;
    /// a second Newton step where one leaves a residual above `newton_residual`.
    Linearized,
}

/// How strong coupling updates the loads between its iterations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Accelerator {
    /// Interface quasi-Newton, inverse Jacobian from least squares, with the secant
    /// pairs of the last `coupling.reuse` steps ([`super::Iqn`]).
    #[default]
    IqnIls,
    /// Aitken's dynamic relaxation ([`super::Aitken`]).
    Aitken,
}

/// The `[coupling]` table of a coupled case (docs/cases.md).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingConfig {
    /// `loose` or `strong`.
    #[serde(default)]
    pub scheme: Scheme,
    /// Loose coupling: hold the loads extrapolated to mid-step instead of those of the
    /// step's start.
    #[serde(default)]
    pub extrapolate: bool,
    /// Strong coupling: converged when |F_k+1 - F_k| <= tolerance |F_k+1| (Euclidean
    /// norms of the generalized air forces).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Strong coupling: iterations allowed per step.
    #[serde(default = "default_iterations")]
    pub max_iterations: usize,
    /// Strong coupling: how the loads are updated between iterations.
    #[serde(default)]
    pub accelerator: Accelerator,
    /// Strong coupling, IQN-ILS: earlier time steps whose secant pairs are reused.
    #[serde(default = "default_reuse")]
    pub reuse: usize,
    /// Strong coupling: relaxation factor of the first iteration (Aitken: of each
    /// step's first update; IQN-ILS: while it has no secant pairs), in (0, 1].
    #[serde(default = "default_relaxation")]
    pub relaxation: f64,
    /// The guard's threshold on the relative interface residual: it warns when the
    /// residual stays above it (0: no guard).
    #[serde(default = "default_guard")]
    pub guard_residual: f64,
    /// Apply the air loads to the structure (false: the lattice rides along and the
    /// loads are computed and recorded, but the structure does not feel them).
    #[serde(default = "yes")]
    pub apply_loads: bool,
    /// Number of structural modes for the modal amplitudes in the output.
    #[serde(default = "default_modes")]
    pub modes: usize,
    /// Write the wake every this many output steps (0: never).
    #[serde(default = "one")]
    pub wake_every: usize,
    /// Aero steps taken on the initial lattice, held still, before t = 0: the wing
    /// has been flying steadily (its wake shed) when the run starts. 0: an impulsive
    /// start at t = 0 (the circulation jumps from zero, with the added-mass impulse
    /// rho dGamma/dt that it implies).
    #[serde(default)]
    pub spin_up: usize,
    /// Linearized coupling: the Jacobian of the loads is computed again after this
    /// many aero steps, or sooner when it explains less than half of a step's change
    /// of the loads or a step's interface residual exceeds `jacobian_residual`.
    #[serde(default = "default_jacobian_every")]
    pub jacobian_every: usize,
    /// Linearized coupling: the relative interface residual above which the next
    /// step computes the Jacobian of the loads again.
    #[serde(default = "default_jacobian_residual")]
    pub jacobian_residual: f64,
    /// Linearized coupling: the most Newton steps on strong coupling's fixed point
    /// per aero step (1: one load solve per step; each further step adds a trial
    /// solve and an integration). Steps after the first are taken only where the
    /// last aero step's interface residual exceeded `newton_residual`, and stop once
    /// the residual is below `tolerance`.
    #[serde(default = "default_newton_steps")]
    pub newton_steps: usize,
    /// Linearized coupling: the relative interface residual of an aero step above
    /// which the next one may take further Newton steps (up to `newton_steps`).
    #[serde(default = "default_newton_residual")]
    pub newton_residual: f64,
    /// `[system]` cases: the bodies that carry the lattice, root to tip (one body
    /// carries all of it; a chain splits it at `span_stations`). `[wing]` cases take
    /// the generator's bodies and leave it empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub bodies: Vec<String>,
    /// `[system]` cases with several surface bodies: the span stations y (m) between
    /// which each of `bodies` carries the lattice, one more than `bodies`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub span_stations: Vec<f64>,
}

fn default_tolerance() -> f64 {
    1e-6
}
fn default_iterations() -> usize {
    30
}
fn default_guard() -> f64 {
    0.1
}
fn default_jacobian_every() -> usize {
    100
}
fn default_jacobian_residual() -> f64 {
    1e-2
}
fn default_reuse() -> usize {
    8
}
fn default_relaxation() -> f64 {
    0.5
}
fn yes() -> bool {
    true
}
fn default_modes() -> usize {
    6
}
fn one() -> usize {
    1
}
fn default_newton_steps() -> usize {
    2
}
fn default_newton_residual() -> f64 {
    3e-4
}

impl Default for CouplingConfig {
    fn default() -> Self {
        Self {
            scheme: Scheme::Auto,
            extrapolate: false,
            tolerance: default_tolerance(),
            max_iterations: default_iterations(),
            accelerator: Accelerator::default(),
            reuse: default_reuse(),
            relaxation: default_relaxation(),
            guard_residual: default_guard(),
            apply_loads: true,
            modes: default_modes(),
            wake_every: 1,
            spin_up: 0,
            jacobian_every: default_jacobian_every(),
            jacobian_residual: default_jacobian_residual(),
            newton_steps: default_newton_steps(),
            newton_residual: default_newton_residual(),
            bodies: Vec::new(),
            span_stations: Vec::new(),
        }
    }
}

impl CouplingConfig {
    /// Check the ranges serde cannot.
    pub fn validate(&self) -> Result<(), ModelError> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(ModelError::invalid(
                "coupling.tolerance",
                self.tolerance,
                "a finite number > 0",
            ));
        }
        if !(self.guard_residual.is_finite() && self.guard_residual >= 0.0) {
            return Err(ModelError::invalid(
                "coupling.guard_residual",
                self.guard_residual,
                "a finite number >= 0 (0: no guard)",
            ));
        }
        if self.spin_up as f64 > wingdyn_aero::validate::MAX_STEPS {
            return Err(ModelError::invalid(
                "coupling.spin_up",
                self.spin_up,
                format!("0 ..= {:e} aero steps", wingdyn_aero::validate::MAX_STEPS),
            ));
        }
        if self.jacobian_every == 0 {
            return Err(ModelError::invalid(
                "coupling.jacobian_every",
                0,
                ">= 1 aero step",
            ));
        }
        if !(self.jacobian_residual.is_finite() && self.jacobian_residual > 0.0) {
            return Err(ModelError::invalid(
                "coupling.jacobian_residual",
                self.jacobian_residual,
                "a finite number > 0",
            ));
        }
        if !(self.newton_residual.is_finite() && self.newton_residual >= 0.0) {
            return Err(ModelError::invalid(
                "coupling.newton_residual",
                self.newton_residual,
                "a finite number >= 0 (0: every step may take further Newton steps)",
            ));
        }
        if self.newton_steps == 0 || self.newton_steps > self.max_iterations {
            return Err(ModelError::invalid(
                "coupling.newton_steps",
                self.newton_steps,
                format!("1 ..= coupling.max_iterations ({})", self.max_iterations),
            ));
        }
        if self.max_iterations == 0 {
            return Err(ModelError::invalid("coupling.max_iterations", 0, ">= 1"));
        }
        if !(self.relaxation > 0.0 && self.relaxation <= 1.0) {
            return Err(ModelError::invalid(
                "coupling.relaxation",
                self.relaxation,
                "0 < relaxation <= 1",
            ));
        }
        Ok(())
    }
}

/// Number of aero steps in `t_end`, or the error naming `field`.
pub fn aero_steps(t_end: f64, dt: f64, field: &str) -> Result<usize, ModelError> {
    let steps = (t_end / dt).round();
    if steps > wingdyn_aero::validate::MAX_STEPS {
        return Err(ModelError::invalid(
            field,
            format!(
                "{} s, {steps:.3e} aero steps of {} s",
                crate::model::readable(t_end),
                crate::model::readable(dt)
            ),
            format!("at most {:e} aero steps", wingdyn_aero::validate::MAX_STEPS),
        ));
    }
    if !(steps >= 1.0 && (steps * dt - t_end).abs() <= 1e-9 * t_end.max(dt)) {
        return Err(ModelError::invalid(
            field,
            t_end,
            format!("a positive whole multiple of the aero step dt = {dt} s"),
        ));
    }
    Ok(steps as usize)
}
