//! The time-dependent loads: point forces on bodies and torques on joints.
use super::context::Builder;
use super::joints::Joints;
use super::{entry_field, finite3, LoadConfig};
use crate::model::{Load, LoadTarget, ModelError, SlotKind};

impl Builder<'_> {
    /// The loads of `cfg.loads`; needs the bodies and the joints built.
    pub(super) fn build_loads(&self, joints: &Joints) -> Result<Vec<Load>, ModelError> {
        let mut loads = Vec::new();
        for (i, l) in self.cfg.loads.iter().enumerate() {
            match l {
                LoadConfig::Force {
                    name,
                    body,
                    point,
                    force,
                    time,
                } => {
                    let field = entry_field("loads", i, name);
                    let b = self.body_of(format!("{field}.body"), body)?;
                    let (_, x) =
                        self.slot_of(format!("{field}.point"), b, point, SlotKind::Point)?;
                    let f = finite3(format!("{field}.force"), force)?;
                    time.validate(&format!("{field}.time"))?;
                    loads.push(Load {
                        name: field,
                        target: LoadTarget::Force {
                            point: self.bodies[b].material_point(&x),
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
                    let field = entry_field("loads", i, name);
                    let j = self.loaded_joint(&field, joint, *dof, joints)?;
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
        Ok(loads)
    }

    /// The index of the joint `joint` of `joints` a torque acts on, checked to have
    /// the degree of freedom `dof`; `field` names the load in errors.
    fn loaded_joint(
        &self,
        field: &str,
        joint: &str,
        dof: usize,
        joints: &Joints,
    ) -> Result<usize, ModelError> {
        let j = *joints.index.get(joint).ok_or_else(|| {
            ModelError::invalid(
                format!("{field}.joint"),
                format!("{joint:?}"),
                format!(
                    "a joint of system.joints ({})",
                    self.cfg
                        .joints
                        .iter()
                        .map(|j| j.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?;
        let k = joints.joints[j].kind;
        if dof >= k.dof() {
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
        Ok(j)
    }
}
