//! The point-to-point spring-dampers.
use super::context::Builder;
use super::entry_field;
use crate::model::{ModelError, SlotKind, Spring};

impl Builder<'_> {
    /// The springs of `cfg.springs`; needs the bodies built.
    pub(super) fn build_springs(&self) -> Result<Vec<Spring>, ModelError> {
        let mut springs = Vec::new();
        for (i, s) in self.cfg.springs.iter().enumerate() {
            let field = entry_field("springs", i, &s.name);
            let ba = self.body_of(format!("{field}.body_a"), &s.body_a)?;
            let bb = self.body_of(format!("{field}.body_b"), &s.body_b)?;
            let (_, xa) =
                self.slot_of(format!("{field}.point_a"), ba, &s.point_a, SlotKind::Point)?;
            let (_, xb) =
                self.slot_of(format!("{field}.point_b"), bb, &s.point_b, SlotKind::Point)?;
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
                a: self.bodies[ba].material_point(&xa),
                b: self.bodies[bb].material_point(&xb),
                stiffness: s.stiffness,
                damping: s.damping,
                rest_length: rest,
            });
        }
        Ok(springs)
    }
}
