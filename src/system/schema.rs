//! The serde structures of `[system]` (docs/cases.md), read as written: ranges and
//! references between them are checked by [`SystemConfig::build`].
use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::model::{JointKind, Signal, TimeFn};

/// `[system]`: bodies, joints, springs and loads.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemConfig {
    /// Extra named points of the ground.
    #[serde(default)]
    pub ground: GroundPointsConfig,
    /// Rigid bodies.
    pub bodies: Vec<BodyConfig>,
    /// Joints.
    #[serde(default)]
    pub joints: Vec<JointConfig>,
    /// Point-to-point spring-dampers.
    #[serde(default)]
    pub springs: Vec<SpringConfig>,
    /// Time-dependent point forces and joint torques.
    #[serde(default)]
    pub loads: Vec<LoadConfig>,
    /// Prescribed motions of points of bodies.
    #[serde(default)]
    pub drives: Vec<DriveConfig>,
}

/// `[[system.drives]]`: global coordinates of a point of a body prescribed as
/// functions of time, each its reference value plus a signal (m). A component left
/// out stays free. One constraint row per given component.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveConfig {
    /// Name.
    pub name: String,
    /// The body (not the ground, which `[motion]` moves).
    pub body: String,
    /// Its point.
    pub point: String,
    /// Displacement along global x (m).
    #[serde(default)]
    pub x: Option<Signal>,
    /// Displacement along global y (m).
    #[serde(default)]
    pub y: Option<Signal>,
    /// Displacement along global z (m).
    #[serde(default)]
    pub z: Option<Signal>,
}

/// `[system.ground]`.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct GroundPointsConfig {
    /// Named points fixed to the ground (m), besides `origin`.
    #[serde(default)]
    pub points: BTreeMap<String, [f64; 3]>,
}

/// `[[system.bodies]]`: a rigid body.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyConfig {
    /// Name (unique, not `ground`).
    pub name: String,
    /// Mass (kg, > 0).
    pub mass: f64,
    /// Centre of mass in the reference configuration (m).
    pub cg: [f64; 3],
    /// Inertia tensor about the centre of mass, global reference axes (kg m^2).
    #[serde(default)]
    pub inertia: Option<[[f64; 3]; 3]>,
    /// Principal moments about the centre of mass (kg m^2), instead of `inertia`.
    #[serde(default)]
    pub principal_inertia: Option<[f64; 3]>,
    /// Principal axes (rows, orthonormal; default the global x, y, z).
    #[serde(default)]
    pub principal_axes: Option<[[f64; 3]; 3]>,
    /// Named basic points, reference positions (m).
    pub points: BTreeMap<String, [f64; 3]>,
    /// Named unit vectors, reference directions.
    #[serde(default)]
    pub vectors: BTreeMap<String, [f64; 3]>,
    /// Initial velocity of the centre of mass (m/s).
    #[serde(default)]
    pub velocity: Option<[f64; 3]>,
    /// Initial angular velocity (rad/s).
    #[serde(default)]
    pub angular_velocity: Option<[f64; 3]>,
}

/// Joint kinds in case files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum JointKindConfig {
    /// Rigid (clamp to the ground, or weld two bodies).
    Weld,
    /// Ball joint: 3 Cardan angles.
    Spherical,
    /// Hinge: 1 angle.
    Revolute,
    /// Cardan joint: 2 angles.
    Universal,
    /// Slider: 1 translation.
    Prismatic,
}

impl From<JointKindConfig> for JointKind {
    fn from(k: JointKindConfig) -> Self {
        match k {
            JointKindConfig::Weld => Self::Weld,
            JointKindConfig::Spherical => Self::Spherical,
            JointKindConfig::Revolute => Self::Revolute,
            JointKindConfig::Universal => Self::Universal,
            JointKindConfig::Prismatic => Self::Prismatic,
        }
    }
}

/// `[[system.joints]]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointConfig {
    /// Name (unique).
    pub name: String,
    /// Kind.
    pub kind: JointKindConfig,
    /// Parent: a body or `ground`.
    pub parent: String,
    /// Child body.
    pub child: String,
    /// Joint point: a point of the child.
    pub point: String,
    /// A point of the parent that must coincide with `point` (optional).
    #[serde(default)]
    pub parent_point: Option<String>,
    /// Axis: a unit vector of the child (or, failing that, of the parent):
    /// revolute and prismatic axis, the child's axis of a universal joint.
    #[serde(default)]
    pub axis: Option<String>,
    /// Universal joints: the parent's axis, a unit vector of the parent.
    #[serde(default)]
    pub parent_axis: Option<String>,
    /// Spring stiffness per degree of freedom (N m/rad or N/m).
    #[serde(default)]
    pub stiffness: Vec<f64>,
    /// Damping per degree of freedom (N m s/rad or N s/m).
    #[serde(default)]
    pub damping: Vec<f64>,
    /// Spring rest value per degree of freedom (rad or m).
    #[serde(default)]
    pub rest: Vec<f64>,
    /// Initial joint coordinates (rad or m).
    #[serde(default)]
    pub initial: Vec<f64>,
    /// Initial joint rates (rad/s or m/s).
    #[serde(default)]
    pub initial_rate: Vec<f64>,
}

/// `[[system.springs]]`: a linear spring-damper between two points.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringConfig {
    /// Name.
    pub name: String,
    /// First body (or `ground`).
    pub body_a: String,
    /// Its point.
    pub point_a: String,
    /// Second body (or `ground`).
    pub body_b: String,
    /// Its point.
    pub point_b: String,
    /// Stiffness (N/m, >= 0).
    pub stiffness: f64,
    /// Damping (N s/m, >= 0).
    #[serde(default)]
    pub damping: f64,
    /// Rest length (m, >= 0; default the reference distance).
    #[serde(default)]
    pub rest_length: Option<f64>,
}

/// `[[system.loads]]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum LoadConfig {
    /// A force `f(t) force` (N, global axes) at a point of a body.
    Force {
        /// Name.
        #[serde(default)]
        name: String,
        /// Body.
        body: String,
        /// Point of the body.
        point: String,
        /// Force at f = 1 (N).
        force: [f64; 3],
        /// Time function (default constant 1).
        #[serde(default)]
        time: TimeFn,
    },
    /// A torque `f(t) torque` on one degree of freedom of a joint (N m; N on a
    /// prismatic joint).
    Torque {
        /// Name.
        #[serde(default)]
        name: String,
        /// Joint.
        joint: String,
        /// Degree of freedom within the joint (default 0).
        #[serde(default)]
        dof: usize,
        /// Torque at f = 1.
        torque: f64,
        /// Time function (default constant 1).
        #[serde(default)]
        time: TimeFn,
    },
}
