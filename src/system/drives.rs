//! The drives: global coordinates of points of bodies prescribed in time.
use std::collections::BTreeSet;

use super::context::Builder;
use crate::model::{Drive, ModelError, SlotKind};

impl Builder<'_> {
    /// The drives of `cfg.drives`, one per given component; needs the bodies built.
    pub(super) fn build_drives(&self) -> Result<Vec<Drive>, ModelError> {
        let mut drives = Vec::new();
        let mut drive_names = BTreeSet::new();
        for (i, d) in self.cfg.drives.iter().enumerate() {
            if d.name.is_empty() || !drive_names.insert(d.name.as_str()) {
                return Err(ModelError::invalid(
                    format!("system.drives[{i}].name"),
                    format!("{:?}", d.name),
                    "a unique, non-empty name",
                ));
            }
            let field = format!("drives.{}", d.name);
            let b = self.body_of(format!("{field}.body"), &d.body)?;
            if b == self.ground {
                return Err(ModelError::invalid(
                    format!("{field}.body"),
                    "\"ground\"",
                    "a body of system.bodies (the ground's motion is [motion])",
                ));
            }
            let (_, x) = self.slot_of(format!("{field}.point"), b, &d.point, SlotKind::Point)?;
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
                    point: self.bodies[b].material_point(&x),
                    axis,
                    reference: x[axis],
                    signal: signal.clone(),
                });
            }
        }
        Ok(drives)
    }
}
