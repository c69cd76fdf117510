//! The joints: parent, child, joint point and axes resolved by name, the joint
//! built, its spring-dampers and initial state read per degree of freedom.
use std::collections::BTreeMap;

use nalgebra::Vector3;

use super::context::Builder;
use super::JointConfig;
use crate::model::{build_joint, Joint, JointKind, JointSpec, ModelError, SlotKind};

/// The joints built, in input order, with what the loads and the initial state
/// need of them.
pub(super) struct Joints<'a> {
    /// The joints.
    pub(super) joints: Vec<Joint>,
    /// Joint name -> index.
    pub(super) index: BTreeMap<&'a str, usize>,
    /// Initial joint coordinates, all joints in order.
    pub(super) theta0: Vec<f64>,
    /// Initial joint rates, all joints in order.
    pub(super) theta_d0: Vec<f64>,
}

/// One joint of the input being built.
struct JointInput<'b, 'a> {
    /// The build, for the look-ups of bodies and slots.
    builder: &'b Builder<'a>,
    /// The input.
    jc: &'a JointConfig,
    /// `joints.<name>`, the field in errors.
    field: String,
    /// Its kind.
    kind: JointKind,
}

impl<'a> Builder<'a> {
    /// The joints of `cfg.joints`; needs the bodies built.
    pub(super) fn build_joints(&self) -> Result<Joints<'a>, ModelError> {
        let cfg = self.cfg;
        let mut out = Joints {
            joints: Vec::new(),
            index: BTreeMap::new(),
            theta0: Vec::new(),
            theta_d0: Vec::new(),
        };
        for (i, jc) in cfg.joints.iter().enumerate() {
            let field = format!("joints.{}", jc.name);
            if jc.name.is_empty() || out.index.insert(&jc.name, i).is_some() {
                return Err(ModelError::invalid(
                    format!("system.joints[{i}].name"),
                    format!("{:?}", jc.name),
                    "a unique, non-empty name",
                ));
            }
            let input = JointInput {
                builder: self,
                jc,
                field,
                kind: JointKind::from(jc.kind),
            };
            let mut joint = input.joint()?;
            joint.stiffness = input.per_dof("stiffness", &jc.stiffness, 0.0)?;
            joint.damping = input.per_dof("damping", &jc.damping, 0.0)?;
            joint.rest = input.per_dof("rest", &jc.rest, f64::NEG_INFINITY)?;
            out.theta0
                .extend(input.per_dof("initial", &jc.initial, f64::NEG_INFINITY)?);
            out.theta_d0.extend(input.per_dof(
                "initial_rate",
                &jc.initial_rate,
                f64::NEG_INFINITY,
            )?);
            out.joints.push(joint);
        }
        Ok(out)
    }
}

impl JointInput<'_, '_> {
    /// The joint between its parent and child, without spring-dampers.
    fn joint(&self) -> Result<Joint, ModelError> {
        let (b, jc, field, kind) = (self.builder, self.jc, &self.field, self.kind);
        let pa = b.body_of(format!("{field}.parent"), &jc.parent)?;
        let ch = b.body_of(format!("{field}.child"), &jc.child)?;
        if ch == b.ground || ch == pa {
            return Err(ModelError::invalid(
                format!("{field}.child"),
                format!("{:?}", jc.child),
                "a body other than the parent (the ground can only be a parent)",
            ));
        }
        let (_, point) = b.slot_of(format!("{field}.point"), ch, &jc.point, SlotKind::Point)?;
        if let Some(pp) = &jc.parent_point {
            let (_, x) = b.slot_of(format!("{field}.parent_point"), pa, pp, SlotKind::Point)?;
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
        let axes = self.axes(pa, ch)?;
        if kind != JointKind::Universal && jc.parent_axis.is_some() {
            return Err(ModelError::invalid(
                format!("{field}.parent_axis"),
                format!("{:?}", jc.parent_axis),
                "parent_axis only on universal joints",
            ));
        }
        build_joint(&JointSpec {
            name: &jc.name,
            kind,
            parent: (pa, &b.bodies[pa]),
            child: (ch, &b.bodies[ch]),
            point,
            axes,
            shared_point: false,
        })
    }

    /// The axes the kind asks for, from parent `pa` and child `ch`; none given
    /// where the kind has none.
    fn axes(&self, pa: usize, ch: usize) -> Result<Vec<Vector3<f64>>, ModelError> {
        let jc = self.jc;
        Ok(match self.kind {
            JointKind::Revolute | JointKind::Prismatic => {
                vec![self.axis_of(&jc.axis, "axis", ch, Some(pa))?]
            }
            JointKind::Universal => vec![
                self.axis_of(&jc.parent_axis, "parent_axis", pa, None)?,
                self.axis_of(&jc.axis, "axis", ch, None)?,
            ],
            _ => {
                for (key, x) in [("axis", &jc.axis), ("parent_axis", &jc.parent_axis)] {
                    if x.is_some() {
                        return Err(ModelError::invalid(
                            format!("{}.{key}", self.field),
                            format!("{x:?}"),
                            format!("no axis for a {} joint", self.kind.name()),
                        ));
                    }
                }
                vec![]
            }
        })
    }

    /// The unit vector `name` (input `key`) of body `prefer`, or failing that of
    /// body `other`; the error is about `prefer`.
    fn axis_of(
        &self,
        name: &Option<String>,
        key: &str,
        prefer: usize,
        other: Option<usize>,
    ) -> Result<Vector3<f64>, ModelError> {
        let b = self.builder;
        let f = format!("{}.{key}", self.field);
        let n = name.as_deref().ok_or_else(|| {
            ModelError::invalid(
                f.clone(),
                "missing",
                format!(
                    "a unit vector of {} for a {} joint",
                    b.body_name(prefer),
                    self.kind.name()
                ),
            )
        })?;
        match b.slot_of(f.clone(), prefer, n, SlotKind::Vector) {
            Ok((_, x)) => Ok(x),
            Err(e) => match other {
                Some(o) => b
                    .slot_of(f, o, n, SlotKind::Vector)
                    .map(|(_, x)| x)
                    .map_err(|_| e),
                None => Err(e),
            },
        }
    }

    /// Values per degree of freedom (input `key`), each finite and `>= lo`; zeros
    /// when none are given.
    fn per_dof(&self, key: &str, x: &[f64], lo: f64) -> Result<Vec<f64>, ModelError> {
        let (field, kind) = (&self.field, self.kind);
        let d = kind.dof();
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
    }
}
