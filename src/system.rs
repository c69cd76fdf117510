//! The general multibody input, `[system]` in a case file: bodies with named basic
//! points and unit vectors, joints between them or to the ground, point-to-point
//! spring-dampers and time-dependent loads (docs/cases.md). SI units throughout.
//!
//! Each body becomes an origin (its first point, in alphabetical order) and three
//! generators chosen among its other points and its vectors (points first, in
//! alphabetical order, each kept if it adds a direction); missing directions are
//! completed with auxiliary unit vectors `<body>.aux1`, `<body>.aux2`. Further
//! points and vectors are tied to the body by linear constraints. The ground is a
//! prescribed massless body with the point `origin` and the vectors `x`, `y`, `z`,
//! plus the points of `[system.ground]`; it follows the case's `[motion]`.
use std::collections::BTreeMap;

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::formulation::JointCoordinates;
use crate::model::{
    build_joint, Body, Drive, JointKind, JointSpec, Load, LoadTarget, Model, ModelError, Motion,
    Root, Signal, SlotKind, Spring, TimeFn,
};

/// The name of the ground in joints, springs and loads.
pub const GROUND: &str = "ground";

/// `[system]`: bodies, joints, springs and loads.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemConfig {
    /// Extra named points of the ground.
    #[serde(default)]
    pub ground: GroundConfig,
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
pub struct GroundConfig {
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

fn v(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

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

/// Slots of one body in the model.
struct Slots {
    /// Name -> (slot, kind, reference position).
    named: BTreeMap<String, (usize, SlotKind, Vector3<f64>)>,
}

impl Slots {
    fn list(&self, kind: SlotKind) -> String {
        let names: Vec<&str> = self
            .named
            .iter()
            .filter(|(_, s)| s.1 == kind)
            .map(|(n, _)| n.as_str())
            .collect();
        if names.is_empty() {
            "none".into()
        } else {
            names.join(", ")
        }
    }
}

/// The model built from `[system]`, with the name -> index maps the case needs.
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
        let mut kinds = Vec::new();
        let mut names = Vec::new();
        let mut q = Vec::new();
        let mut add = |kinds: &mut Vec<SlotKind>, kind: SlotKind, name: String, x: Vector3<f64>| {
            kinds.push(kind);
            names.push(name);
            q.extend_from_slice(x.as_slice());
            kinds.len() - 1
        };
        let nb = self.bodies.len();
        if nb == 0 {
            return Err(ModelError::invalid("system.bodies", 0, ">= 1 body"));
        }
        let mut index: BTreeMap<&str, usize> = BTreeMap::new();
        let mut slots: Vec<Slots> = Vec::new();
        let mut layout: Vec<(usize, [usize; 3], Vec<usize>)> = Vec::new();
        for (i, b) in self.bodies.iter().enumerate() {
            let field = format!("bodies.{}", b.name);
            if b.name.is_empty() || b.name == GROUND || index.insert(&b.name, i).is_some() {
                return Err(ModelError::invalid(
                    format!("system.bodies[{i}].name"),
                    format!("{:?}", b.name),
                    "a unique, non-empty name other than \"ground\"",
                ));
            }
            if b.points.is_empty() {
                return Err(ModelError::invalid(
                    format!("{field}.points"),
                    "none",
                    "at least one basic point",
                ));
            }
            let mut pts: Vec<(&String, Vector3<f64>)> = Vec::new();
            for (n, p) in &b.points {
                let x = finite3(format!("{field}.points.{n}"), p)?;
                if let Some((m, _)) = pts.iter().find(|(_, y)| (x - y).norm() < 1e-9) {
                    return Err(ModelError::invalid(
                        format!("{field}.points"),
                        format!("coincident basic points {m} and {n} at {p:?}"),
                        "distinct points (distance > 1e-9 m)",
                    ));
                }
                pts.push((n, x));
            }
            let mut vecs: Vec<(&String, Vector3<f64>)> = Vec::new();
            for (n, u) in &b.vectors {
                let x = finite3(format!("{field}.vectors.{n}"), u)?;
                if (x.norm() - 1.0).abs() > 1e-9 {
                    return Err(ModelError::invalid(
                        format!("{field}.vectors.{n}"),
                        format!("{u:?} (length {})", x.norm()),
                        "a unit vector (length 1 within 1e-9)",
                    ));
                }
                if let Some((m, _)) = vecs.iter().find(|(_, y)| x.cross(y).norm() < 1e-9) {
                    return Err(ModelError::invalid(
                        format!("{field}.vectors"),
                        format!("parallel vectors {m} and {n}"),
                        "vectors of distinct directions (a vector parallel to another adds nothing)",
                    ));
                }
                vecs.push((n, x));
            }
            if pts.iter().any(|(n, _)| b.vectors.contains_key(*n)) {
                return Err(ModelError::invalid(
                    format!("{field}.vectors"),
                    "a name used for a point and a vector",
                    "distinct names",
                ));
            }
            let mut named = BTreeMap::new();
            let mut all = Vec::new();
            for (n, x) in &pts {
                let s = add(&mut kinds, SlotKind::Point, format!("{}.{n}", b.name), *x);
                named.insert((*n).clone(), (s, SlotKind::Point, *x));
                all.push((s, SlotKind::Point, *x));
            }
            for (n, x) in &vecs {
                let s = add(&mut kinds, SlotKind::Vector, format!("{}.{n}", b.name), *x);
                named.insert((*n).clone(), (s, SlotKind::Vector, *x));
                all.push((s, SlotKind::Vector, *x));
            }
            // Origin and generators, greedy by rank (Gram-Schmidt).
            let (origin, r0) = (all[0].0, all[0].2);
            let mut basis: Vec<Vector3<f64>> = Vec::new();
            let mut gens = Vec::new();
            let mut extra = Vec::new();
            for &(s, k, x) in &all[1..] {
                let d = if k == SlotKind::Point { x - r0 } else { x };
                let mut r = d.normalize();
                for e in &basis {
                    r -= e * e.dot(&r);
                }
                if basis.len() < 3 && r.norm() > 1e-6 {
                    basis.push(r.normalize());
                    gens.push(s);
                } else {
                    extra.push(s);
                }
            }
            let mut aux = 0;
            while basis.len() < 3 {
                let e = match basis.len() {
                    0 => Vector3::x(),
                    1 => {
                        let t = if basis[0].x.abs() < 0.9 {
                            Vector3::x()
                        } else {
                            Vector3::y()
                        };
                        basis[0].cross(&t).normalize()
                    }
                    _ => basis[0].cross(&basis[1]).normalize(),
                };
                aux += 1;
                let s = add(
                    &mut kinds,
                    SlotKind::Vector,
                    format!("{}.aux{aux}", b.name),
                    e,
                );
                basis.push(e);
                gens.push(s);
            }
            layout.push((origin, [gens[0], gens[1], gens[2]], extra));
            slots.push(Slots { named });
        }
        // The ground: origin, x, y, z, then its named points.
        let mut gnamed = BTreeMap::new();
        let g_origin = add(
            &mut kinds,
            SlotKind::Point,
            "ground.origin".into(),
            Vector3::zeros(),
        );
        gnamed.insert(
            "origin".to_string(),
            (g_origin, SlotKind::Point, Vector3::zeros()),
        );
        let mut g_gen = [0; 3];
        for (k, n) in ["x", "y", "z"].iter().enumerate() {
            let e = Vector3::ith(k, 1.0);
            g_gen[k] = add(&mut kinds, SlotKind::Vector, format!("ground.{n}"), e);
            gnamed.insert((*n).to_string(), (g_gen[k], SlotKind::Vector, e));
        }
        let mut g_extra = Vec::new();
        for (n, p) in &self.ground.points {
            let x = finite3(format!("system.ground.points.{n}"), p)?;
            if gnamed.contains_key(n) {
                return Err(ModelError::invalid(
                    format!("system.ground.points.{n}"),
                    n,
                    "a name other than origin, x, y, z",
                ));
            }
            let s = add(&mut kinds, SlotKind::Point, format!("ground.{n}"), x);
            gnamed.insert(n.clone(), (s, SlotKind::Point, x));
            g_extra.push(s);
        }
        slots.push(Slots { named: gnamed });
        let ground = nb;

        let mut bodies = Vec::new();
        for (i, b) in self.bodies.iter().enumerate() {
            let field = format!("bodies.{}", b.name);
            if !(b.mass.is_finite() && b.mass > 0.0) {
                return Err(ModelError::invalid(
                    format!("{field}.mass"),
                    b.mass,
                    "a finite mass > 0 kg",
                ));
            }
            let cg = finite3(format!("{field}.cg"), &b.cg)?;
            let inertia = match (&b.inertia, &b.principal_inertia) {
                (Some(t), None) => {
                    let m = Matrix3::from_fn(|r, c| t[r][c]);
                    if m.iter().any(|x| !x.is_finite()) {
                        return Err(ModelError::invalid(
                            format!("{field}.inertia"),
                            format!("{t:?}"),
                            "finite numbers",
                        ));
                    }
                    m
                }
                (None, Some(p)) => {
                    let p = finite3(format!("{field}.principal_inertia"), p)?;
                    let a = b
                        .principal_axes
                        .map(|r| Matrix3::from_fn(|i, j| r[i][j]))
                        .unwrap_or_else(Matrix3::identity);
                    if (a * a.transpose() - Matrix3::identity()).norm() > 1e-9
                        || !a.iter().all(|x| x.is_finite())
                    {
                        return Err(ModelError::invalid(
                            format!("{field}.principal_axes"),
                            format!("{:?}", b.principal_axes),
                            "three orthonormal rows",
                        ));
                    }
                    a.transpose() * Matrix3::from_diagonal(&p) * a
                }
                _ => {
                    return Err(ModelError::invalid(
                        format!("{field}.inertia"),
                        if b.inertia.is_some() { "both inertia and principal_inertia" } else { "neither inertia nor principal_inertia" },
                        "exactly one of inertia (3 x 3 tensor) and principal_inertia (with principal_axes)",
                    ))
                }
            };
            let (origin, gens, extra) = layout[i].clone();
            let mut body = Body::new(&b.name, origin, gens, &kinds, &q, b.mass, cg, inertia)?;
            body.extra = extra;
            bodies.push(body);
        }
        let mut gbody = Body::new(
            GROUND,
            g_origin,
            g_gen,
            &kinds,
            &q,
            0.0,
            Vector3::zeros(),
            Matrix3::zeros(),
        )?;
        gbody.extra = g_extra;
        let root_slots = gbody.all_slots();
        bodies.push(gbody);

        let body_of = |field: String, name: &str| -> Result<usize, ModelError> {
            if name == GROUND {
                return Ok(ground);
            }
            index.get(name).copied().ok_or_else(|| {
                ModelError::invalid(
                    field,
                    format!("{name:?}"),
                    format!(
                        "a body of system.bodies ({}) or \"ground\"",
                        self.bodies
                            .iter()
                            .map(|b| b.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })
        };
        let body_name = |b: usize| -> &str {
            if b == ground {
                GROUND
            } else {
                &self.bodies[b].name
            }
        };
        let slot_of = |field: String,
                       b: usize,
                       name: &str,
                       kind: SlotKind|
         -> Result<(usize, Vector3<f64>), ModelError> {
            match slots[b].named.get(name) {
                Some(&(s, k, x)) if k == kind => Ok((s, x)),
                _ => Err(ModelError::invalid(
                    field,
                    format!("{name:?}"),
                    format!(
                        "a {} of {} ({})",
                        if kind == SlotKind::Point {
                            "point"
                        } else {
                            "unit vector"
                        },
                        body_name(b),
                        slots[b].list(kind)
                    ),
                )),
            }
        };

        let mut joints = Vec::new();
        let mut joint_index: BTreeMap<&str, usize> = BTreeMap::new();
        let mut theta0 = Vec::new();
        let mut theta_d0 = Vec::new();
        for (i, jc) in self.joints.iter().enumerate() {
            let field = format!("joints.{}", jc.name);
            if jc.name.is_empty() || joint_index.insert(&jc.name, i).is_some() {
                return Err(ModelError::invalid(
                    format!("system.joints[{i}].name"),
                    format!("{:?}", jc.name),
                    "a unique, non-empty name",
                ));
            }
            let pa = body_of(format!("{field}.parent"), &jc.parent)?;
            let ch = body_of(format!("{field}.child"), &jc.child)?;
            if ch == ground || ch == pa {
                return Err(ModelError::invalid(
                    format!("{field}.child"),
                    format!("{:?}", jc.child),
                    "a body other than the parent (the ground can only be a parent)",
                ));
            }
            let (_, point) = slot_of(format!("{field}.point"), ch, &jc.point, SlotKind::Point)?;
            if let Some(pp) = &jc.parent_point {
                let (_, x) = slot_of(format!("{field}.parent_point"), pa, pp, SlotKind::Point)?;
                if (x - point).norm() > 1e-9 {
                    return Err(ModelError::invalid(
                        format!("{field}.parent_point"),
                        format!(
                            "{pp:?} at {:?}, {:e} m from {:?}",
                            x.as_slice(),
                            (x - point).norm(),
                            jc.point
                        ),
                        "a point of the parent at the joint point",
                    ));
                }
            }
            let kind = JointKind::from(jc.kind);
            let axis_of = |name: &Option<String>,
                           key: &str,
                           prefer: usize,
                           other: Option<usize>|
             -> Result<Vector3<f64>, ModelError> {
                let f = format!("{field}.{key}");
                let n = name.as_deref().ok_or_else(|| {
                    ModelError::invalid(
                        f.clone(),
                        "missing",
                        format!(
                            "a unit vector of {} for a {} joint",
                            body_name(prefer),
                            kind.name()
                        ),
                    )
                })?;
                match slot_of(f.clone(), prefer, n, SlotKind::Vector) {
                    Ok((_, x)) => Ok(x),
                    Err(e) => match other {
                        Some(o) => slot_of(f, o, n, SlotKind::Vector)
                            .map(|(_, x)| x)
                            .map_err(|_| e),
                        None => Err(e),
                    },
                }
            };
            let axes = match kind {
                JointKind::Revolute | JointKind::Prismatic => {
                    vec![axis_of(&jc.axis, "axis", ch, Some(pa))?]
                }
                JointKind::Universal => vec![
                    axis_of(&jc.parent_axis, "parent_axis", pa, None)?,
                    axis_of(&jc.axis, "axis", ch, None)?,
                ],
                _ => {
                    for (key, x) in [("axis", &jc.axis), ("parent_axis", &jc.parent_axis)] {
                        if x.is_some() {
                            return Err(ModelError::invalid(
                                format!("{field}.{key}"),
                                format!("{x:?}"),
                                format!("no axis for a {} joint", kind.name()),
                            ));
                        }
                    }
                    vec![]
                }
            };
            if kind != JointKind::Universal && jc.parent_axis.is_some() {
                return Err(ModelError::invalid(
                    format!("{field}.parent_axis"),
                    format!("{:?}", jc.parent_axis),
                    "parent_axis only on universal joints",
                ));
            }
            let mut joint = build_joint(&JointSpec {
                name: &jc.name,
                kind,
                parent: (pa, &bodies[pa]),
                child: (ch, &bodies[ch]),
                point,
                axes,
                shared_point: false,
            })?;
            let d = kind.dof();
            let per_dof = |key: &str, x: &[f64], lo: f64| -> Result<Vec<f64>, ModelError> {
                if x.is_empty() {
                    return Ok(vec![0.0; d]);
                }
                if x.len() != d {
                    return Err(ModelError::invalid(
                        format!("{field}.{key}"),
                        format!("{} values", x.len()),
                        format!("one per degree of freedom of a {} joint ({d})", kind.name()),
                    ));
                }
                if let Some(bad) = x.iter().find(|v| !(v.is_finite() && **v >= lo)) {
                    return Err(ModelError::invalid(
                        format!("{field}.{key}"),
                        bad,
                        if lo == 0.0 {
                            "finite values >= 0"
                        } else {
                            "finite values"
                        },
                    ));
                }
                Ok(x.to_vec())
            };
            joint.stiffness = per_dof("stiffness", &jc.stiffness, 0.0)?;
            joint.damping = per_dof("damping", &jc.damping, 0.0)?;
            joint.rest = per_dof("rest", &jc.rest, f64::NEG_INFINITY)?;
            theta0.extend(per_dof("initial", &jc.initial, f64::NEG_INFINITY)?);
            theta_d0.extend(per_dof(
                "initial_rate",
                &jc.initial_rate,
                f64::NEG_INFINITY,
            )?);
            joints.push(joint);
        }

        let mut springs = Vec::new();
        for (i, s) in self.springs.iter().enumerate() {
            let field = format!(
                "springs.{}",
                if s.name.is_empty() {
                    i.to_string()
                } else {
                    s.name.clone()
                }
            );
            let ba = body_of(format!("{field}.body_a"), &s.body_a)?;
            let bb = body_of(format!("{field}.body_b"), &s.body_b)?;
            let (_, xa) = slot_of(format!("{field}.point_a"), ba, &s.point_a, SlotKind::Point)?;
            let (_, xb) = slot_of(format!("{field}.point_b"), bb, &s.point_b, SlotKind::Point)?;
            for (key, x) in [("stiffness", s.stiffness), ("damping", s.damping)] {
                if !(x.is_finite() && x >= 0.0) {
                    return Err(ModelError::invalid(
                        format!("{field}.{key}"),
                        x,
                        "a finite value >= 0",
                    ));
                }
            }
            let l0 = (xb - xa).norm();
            if l0 < 1e-9 {
                return Err(ModelError::invalid(
                    format!("{field}.point_b"),
                    format!("{:?} coincides with {:?}", s.point_b, s.point_a),
                    "end points apart in the reference configuration (the line of action must be defined)",
                ));
            }
            let rest = s.rest_length.unwrap_or(l0);
            if !(rest.is_finite() && rest >= 0.0) {
                return Err(ModelError::invalid(
                    format!("{field}.rest_length"),
                    rest,
                    "a finite length >= 0 m",
                ));
            }
            springs.push(Spring {
                name: s.name.clone(),
                a: bodies[ba].material_point(&xa),
                b: bodies[bb].material_point(&xb),
                stiffness: s.stiffness,
                damping: s.damping,
                rest_length: rest,
            });
        }

        let mut loads = Vec::new();
        for (i, l) in self.loads.iter().enumerate() {
            match l {
                LoadConfig::Force {
                    name,
                    body,
                    point,
                    force,
                    time,
                } => {
                    let field = format!(
                        "loads.{}",
                        if name.is_empty() {
                            i.to_string()
                        } else {
                            name.clone()
                        }
                    );
                    let b = body_of(format!("{field}.body"), body)?;
                    let (_, x) = slot_of(format!("{field}.point"), b, point, SlotKind::Point)?;
                    let f = finite3(format!("{field}.force"), force)?;
                    time.validate(&format!("{field}.time"))?;
                    loads.push(Load {
                        name: field,
                        target: LoadTarget::Force {
                            point: bodies[b].material_point(&x),
                            force: f,
                        },
                        time: time.clone(),
                    });
                }
                LoadConfig::Torque {
                    name,
                    joint,
                    dof,
                    torque,
                    time,
                } => {
                    let field = format!(
                        "loads.{}",
                        if name.is_empty() {
                            i.to_string()
                        } else {
                            name.clone()
                        }
                    );
                    let j = *joint_index.get(joint.as_str()).ok_or_else(|| {
                        ModelError::invalid(
                            format!("{field}.joint"),
                            format!("{joint:?}"),
                            format!(
                                "a joint of system.joints ({})",
                                self.joints
                                    .iter()
                                    .map(|j| j.name.as_str())
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        )
                    })?;
                    let k = joints[j].kind;
                    if *dof >= k.dof() {
                        return Err(ModelError::invalid(
                            format!("{field}.dof"),
                            dof,
                            format!(
                                "0 ..< {} (the degrees of freedom of the {} joint)",
                                k.dof(),
                                k.name()
                            ),
                        ));
                    }
                    if !torque.is_finite() {
                        return Err(ModelError::invalid(
                            format!("{field}.torque"),
                            torque,
                            "a finite number",
                        ));
                    }
                    time.validate(&format!("{field}.time"))?;
                    loads.push(Load {
                        name: field,
                        target: LoadTarget::JointTorque {
                            joint: j,
                            dof: *dof,
                            torque: *torque,
                        },
                        time: time.clone(),
                    });
                }
            }
        }
        let mut drives = Vec::new();
        let mut drive_names = std::collections::BTreeSet::new();
        for (i, d) in self.drives.iter().enumerate() {
            if d.name.is_empty() || !drive_names.insert(d.name.as_str()) {
                return Err(ModelError::invalid(
                    format!("system.drives[{i}].name"),
                    format!("{:?}", d.name),
                    "a unique, non-empty name",
                ));
            }
            let field = format!("drives.{}", d.name);
            let b = body_of(format!("{field}.body"), &d.body)?;
            if b == ground {
                return Err(ModelError::invalid(
                    format!("{field}.body"),
                    "\"ground\"",
                    "a body of system.bodies (the ground's motion is [motion])",
                ));
            }
            let (_, x) = slot_of(format!("{field}.point"), b, &d.point, SlotKind::Point)?;
            let components = [("x", &d.x), ("y", &d.y), ("z", &d.z)];
            if components.iter().all(|(_, c)| c.is_none()) {
                return Err(ModelError::invalid(
                    field,
                    "no component",
                    "at least one of x, y, z (a signal: zero, sine, ramp or table)",
                ));
            }
            for (axis, (key, c)) in components.iter().enumerate() {
                let Some(signal) = c else { continue };
                signal.validate(&format!("{field}.{key}"))?;
                drives.push(Drive {
                    name: d.name.clone(),
                    point: bodies[b].material_point(&x),
                    axis,
                    reference: x[axis],
                    signal: signal.clone(),
                });
            }
        }
        let root = Root {
            slots: root_slots,
            motion: motion.clone(),
            axis: 2,
        };
        let mut model = Model::new(kinds, names, q, bodies, Some(ground), root, joints, gravity)?;
        model.springs = springs;
        model.loads = loads;
        model.drives = drives;
        Ok(SystemModel {
            model,
            theta0,
            theta_d0,
        })
    }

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

fn jc_model(jc: &JointCoordinates) -> &Model {
    use crate::formulation::Structural;
    jc.model()
}
