//! The state threaded through the steps of [`SystemConfig::build`]: the slots
//! created so far, the bodies' names and slots, and the look-ups of bodies, points
//! and vectors by name that the joints, springs, loads and drives share.
use std::collections::BTreeMap;

use nalgebra::Vector3;

use super::{SystemConfig, GROUND};
use crate::model::{Body, ModelError, SlotKind};

/// Slots of the model in creation order: kind, name and reference value.
#[derive(Default)]
pub(super) struct SlotTable {
    /// Kind of each slot.
    pub(super) kinds: Vec<SlotKind>,
    /// Name of each slot, `<body>.<point or vector>`.
    pub(super) names: Vec<String>,
    /// Reference values, three per slot.
    pub(super) q: Vec<f64>,
}

impl SlotTable {
    /// Append a slot; its index.
    pub(super) fn add(&mut self, kind: SlotKind, name: String, x: Vector3<f64>) -> usize {
        self.kinds.push(kind);
        self.names.push(name);
        self.q.extend_from_slice(x.as_slice());
        self.kinds.len() - 1
    }
}

/// Slots of one body in the model.
pub(super) struct Slots {
    /// Name -> (slot, kind, reference position).
    pub(super) named: BTreeMap<String, (usize, SlotKind, Vector3<f64>)>,
}

impl Slots {
    /// The names of the slots of one kind, for error messages.
    pub(super) fn list(&self, kind: SlotKind) -> String {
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

/// How a body's slots enter [`Body::new`]: origin, generators, and the further
/// slots tied to them.
#[derive(Clone)]
pub(super) struct BodyLayout {
    /// The origin slot.
    pub(super) origin: usize,
    /// The three generator slots.
    pub(super) gens: [usize; 3],
    /// Further slots of the body, tied by linear constraints.
    pub(super) extra: Vec<usize>,
}

/// The build in progress.
pub(super) struct Builder<'a> {
    /// The input.
    pub(super) cfg: &'a SystemConfig,
    /// Every slot created so far.
    pub(super) table: SlotTable,
    /// Body name -> index in `cfg.bodies`.
    pub(super) index: BTreeMap<&'a str, usize>,
    /// Named slots per body, the ground last.
    pub(super) slots: Vec<Slots>,
    /// Layout of each body of `cfg.bodies`.
    pub(super) layout: Vec<BodyLayout>,
    /// The bodies built, the ground last.
    pub(super) bodies: Vec<Body>,
    /// Index of the ground: after the bodies of `cfg.bodies`.
    pub(super) ground: usize,
}

impl<'a> Builder<'a> {
    /// An empty build of `cfg`.
    pub(super) fn new(cfg: &'a SystemConfig) -> Self {
        Self {
            cfg,
            table: SlotTable::default(),
            index: BTreeMap::new(),
            slots: Vec::new(),
            layout: Vec::new(),
            bodies: Vec::new(),
            ground: cfg.bodies.len(),
        }
    }

    /// The body (or the ground) called `name`; `field` names the input in errors.
    pub(super) fn body_of(&self, field: String, name: &str) -> Result<usize, ModelError> {
        if name == GROUND {
            return Ok(self.ground);
        }
        self.index.get(name).copied().ok_or_else(|| {
            ModelError::invalid(
                field,
                format!("{name:?}"),
                format!(
                    "a body of system.bodies ({}) or \"ground\"",
                    self.cfg
                        .bodies
                        .iter()
                        .map(|b| b.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })
    }

    /// The name of body `b`, `ground` for the ground.
    pub(super) fn body_name(&self, b: usize) -> &str {
        if b == self.ground {
            GROUND
        } else {
            &self.cfg.bodies[b].name
        }
    }

    /// The slot and reference value of the point or vector `name` of body `b`.
    pub(super) fn slot_of(
        &self,
        field: String,
        b: usize,
        name: &str,
        kind: SlotKind,
    ) -> Result<(usize, Vector3<f64>), ModelError> {
        match self.slots[b].named.get(name) {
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
                    self.body_name(b),
                    self.slots[b].list(kind)
                ),
            )),
        }
    }
}
