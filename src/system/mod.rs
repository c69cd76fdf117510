//! The general multibody input, `[system]` in a case file: bodies with named basic
//! points and unit vectors, joints between them or to the ground, point-to-point
//! spring-dampers, time-dependent loads and prescribed point motions (docs/cases.md).
//! SI units throughout.
//!
//! Each body becomes an origin (its first point, in alphabetical order) and three
//! generators chosen among its other points and its vectors (points first, in
//! alphabetical order, each kept if it adds a direction); missing directions are
//! completed with auxiliary unit vectors `<body>.aux1`, `<body>.aux2`. Further
//! points and vectors are tied to the body by linear constraints. The ground is a
//! prescribed massless body with the point `origin` and the vectors `x`, `y`, `z`,
//! plus the points of `[system.ground]`; it follows the case's `[motion]`.
//!
//! [`SystemConfig::build`] runs in steps on one build context (`context`): the
//! bodies' slots and ties (`bodies`), the ground's slots (`ground`), the bodies'
//! mass and inertia (`inertia`), then `joints`, `springs`, `loads` and `drives`,
//! which refer to bodies, points and vectors by name. The serde structures are in
//! `schema`, the initial joint state in `initial`.
mod bodies;
mod context;
mod drives;
mod ground;
mod inertia;
mod initial;
mod joints;
mod loads;
mod schema;
mod springs;

pub use schema::{
    BodyConfig, DriveConfig, GroundPointsConfig, JointConfig, JointKindConfig, LoadConfig,
    SpringConfig, SystemConfig,
};

use nalgebra::Vector3;

use crate::model::{Model, ModelError, Motion, Root};

/// The name of the ground in joints, springs and loads.
pub const GROUND: &str = "ground";

/// The model built from `[system]`, with the joints' initial state.
pub struct SystemModel {
    /// The model.
    pub model: Model,
    /// Initial joint coordinates from the joints' `initial`.
    pub theta0: Vec<f64>,
    /// Initial joint rates from the joints' `initial_rate`.
    pub theta_d0: Vec<f64>,
}

impl SystemConfig {
    /// Check ranges and build the model; `motion` moves the ground.
    pub fn build(&self, motion: &Motion, gravity: Vector3<f64>) -> Result<SystemModel, ModelError> {
        if self.bodies.is_empty() {
            return Err(ModelError::invalid("system.bodies", 0, ">= 1 body"));
        }
        // Every slot (the bodies' in input order, then the ground's) is created
        // before any body is built: the slot numbering follows the input, and a
        // slot error of any body or of the ground is reported before a mass error.
        let mut b = context::Builder::new(self);
        b.lay_out_bodies()?;
        let ground_layout = b.lay_out_ground()?;
        b.build_bodies()?;
        let root_slots = b.build_ground(ground_layout)?;
        let joints = b.build_joints()?;
        let springs = b.build_springs()?;
        let loads = b.build_loads(&joints)?;
        let drives = b.build_drives()?;
        let root = Root {
            slots: root_slots,
            motion: motion.clone(),
            axis: 2,
        };
        let ground = b.ground;
        let mut model = Model::new(
            b.table.kinds,
            b.table.names,
            b.table.q,
            b.bodies,
            Some(ground),
            root,
            joints.joints,
            gravity,
        )?;
        model.springs = springs;
        model.loads = loads;
        model.drives = drives;
        Ok(SystemModel {
            model,
            theta0: joints.theta0,
            theta_d0: joints.theta_d0,
        })
    }
}

/// `a` as a vector.
fn v(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// `a` as a vector, checked finite; `field` names it in errors.
fn finite3(field: String, a: &[f64; 3]) -> Result<Vector3<f64>, ModelError> {
    if a.iter().all(|x| x.is_finite()) {
        Ok(v(a))
    } else {
        Err(ModelError::invalid(
            field,
            format!("{a:?}"),
            "finite numbers",
        ))
    }
}

/// `<list>.<name>` of entry `i` of an input list, `<list>.<i>` when unnamed.
fn entry_field(list: &str, i: usize, name: &str) -> String {
    format!(
        "{list}.{}",
        if name.is_empty() {
            i.to_string()
        } else {
            name.to_string()
        }
    )
}
