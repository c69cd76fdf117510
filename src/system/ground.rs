//! The ground: a prescribed massless body with the point `origin`, the vectors `x`,
//! `y`, `z` and the points of `[system.ground]`.
use std::collections::BTreeMap;

use nalgebra::{Matrix3, Vector3};

use super::context::{BodyLayout, Builder, Slots};
use super::{finite3, GROUND};
use crate::model::{Body, ModelError, SlotKind};

impl Builder<'_> {
    /// Slots of the ground, after the bodies': origin, x, y, z, then its named
    /// points; its layout.
    pub(super) fn lay_out_ground(&mut self) -> Result<BodyLayout, ModelError> {
        let mut gnamed = BTreeMap::new();
        let g_origin = self
            .table
            .add(SlotKind::Point, "ground.origin".into(), Vector3::zeros());
        gnamed.insert(
            "origin".to_string(),
            (g_origin, SlotKind::Point, Vector3::zeros()),
        );
        let mut g_gen = [0; 3];
        for (k, n) in ["x", "y", "z"].iter().enumerate() {
            let e = Vector3::ith(k, 1.0);
            g_gen[k] = self.table.add(SlotKind::Vector, format!("ground.{n}"), e);
            gnamed.insert((*n).to_string(), (g_gen[k], SlotKind::Vector, e));
        }
        let mut g_extra = Vec::new();
        for (n, p) in &self.cfg.ground.points {
            let x = finite3(format!("system.ground.points.{n}"), p)?;
            if gnamed.contains_key(n) {
                return Err(ModelError::invalid(
                    format!("system.ground.points.{n}"),
                    n,
                    "a name other than origin, x, y, z",
                ));
            }
            let s = self.table.add(SlotKind::Point, format!("ground.{n}"), x);
            gnamed.insert(n.clone(), (s, SlotKind::Point, x));
            g_extra.push(s);
        }
        self.slots.push(Slots { named: gnamed });
        Ok(BodyLayout {
            origin: g_origin,
            gens: g_gen,
            extra: g_extra,
        })
    }

    /// The ground body, appended after the bodies; its slots, all prescribed.
    pub(super) fn build_ground(&mut self, layout: BodyLayout) -> Result<Vec<usize>, ModelError> {
        let mut gbody = Body::new(
            GROUND,
            layout.origin,
            layout.gens,
            &self.table.kinds,
            &self.table.q,
            0.0,
            Vector3::zeros(),
            Matrix3::zeros(),
        )?;
        gbody.extra = layout.extra;
        let root_slots = gbody.all_slots();
        self.bodies.push(gbody);
        Ok(root_slots)
    }
}
