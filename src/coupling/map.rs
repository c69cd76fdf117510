//! Lattice nodes as material points of bodies.
//!
//! A node at reference position `r` inside body `b` is `r = sum_i g_i(c) x_{slot_i}`
//! with constant shape weights `g(c)` (natural coordinates), so its position and
//! velocity are linear in `q` and `q'`, and a force `F` at the node does virtual work
//! `F . dr = (C^T F) . dq`. A node on the line between two bodies (a joint line) is
//! attached to both with weight 1/2 each: its position is the mean of the two
//! material points (which coincide on the elastic axis and differ elsewhere only by
//! the relative joint rotation), and its force is split equally, which keeps the
//! virtual work consistent.
use nalgebra::Vector3;

use crate::model::{Model, ModelError, SlotSum};

/// Tolerance (m) for a node to count as lying on a joint line.
const ON_JOINT: f64 = 1e-9;

/// The bodies a lattice rides on: one body that carries every node, or a chain
/// along y whose body `bodies[i]` carries the nodes with `stations[i] <= y <=
/// stations[i + 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceBodies {
    /// Model body indices, root to tip.
    pub bodies: Vec<usize>,
    /// Span stations (m), one more than `bodies`, increasing; empty when a single
    /// body carries every node.
    pub stations: Vec<f64>,
}

impl SurfaceBodies {
    /// A single body carrying the whole lattice.
    pub fn single(body: usize) -> Self {
        Self {
            bodies: vec![body],
            stations: Vec::new(),
        }
    }

    /// A chain of bodies between span stations; `field` names the stations in errors.
    pub fn chain(bodies: Vec<usize>, stations: Vec<f64>, field: &str) -> Result<Self, ModelError> {
        if stations.len() != bodies.len() + 1 {
            return Err(ModelError::invalid(
                field,
                format!("{} stations", stations.len()),
                format!(
                    "{} stations (one more than the surface's bodies)",
                    bodies.len() + 1
                ),
            ));
        }
        let bad = |i: usize| {
            let v: f64 = stations[i];
            !v.is_finite() || (i > 0 && v <= stations[i - 1])
        };
        if let Some(i) = (0..stations.len()).find(|&i| bad(i)) {
            return Err(ModelError::invalid(
                format!("{field}[{i}]"),
                stations[i],
                "finite stations (m), each greater than the one before it",
            ));
        }
        Ok(Self { bodies, stations })
    }

    /// The bodies that carry node `k` at span position `y`: one, or two on a joint
    /// line between bodies of a chain.
    fn owners(&self, k: usize, y: f64) -> Result<Vec<usize>, ModelError> {
        let s = &self.stations;
        if s.is_empty() {
            return Ok(self.bodies.clone());
        }
        let (y_min, y_max) = (s[0], s[s.len() - 1]);
        if y < y_min - ON_JOINT || y > y_max + ON_JOINT {
            return Err(ModelError::invalid(
                format!("aero lattice node {k}"),
                format!("y = {y} m"),
                format!("inside the structure's span [{y_min}, {y_max}] m"),
            ));
        }
        Ok(self
            .bodies
            .iter()
            .enumerate()
            .filter(|&(i, _)| y >= s[i] - ON_JOINT && y <= s[i + 1] + ON_JOINT)
            .map(|(_, &b)| b)
            .collect())
    }
}

/// Each lattice node's position as a linear combination of slots.
#[derive(Debug, Clone)]
pub struct LatticeMap {
    /// One [`SlotSum`] per node.
    pub nodes: Vec<SlotSum>,
    /// The bodies each node is attached to, with its weight (1, or 1/2 on a joint
    /// line).
    pub owners: Vec<Vec<(usize, f64)>>,
    /// Origin slot of each body (the moment reference of the per-body loads).
    pub body_origins: Vec<usize>,
}

impl LatticeMap {
    /// Attach reference nodes to the bodies that carry the surface.
    pub fn new(
        model: &Model,
        carriers: &SurfaceBodies,
        nodes_ref: &[[f64; 3]],
    ) -> Result<Self, ModelError> {
        let mut nodes = Vec::with_capacity(nodes_ref.len());
        let mut node_owners = Vec::with_capacity(nodes_ref.len());
        for (k, p) in nodes_ref.iter().enumerate() {
            let owners = carriers.owners(k, p[1])?;
            // Interior joint lines: two owners; the surface's ends: one.
            let w = 1.0 / owners.len() as f64;
            let mut dir = SlotSum::default();
            let r = Vector3::new(p[0], p[1], p[2]);
            node_owners.push(owners.iter().map(|&b| (b, w)).collect());
            for b in owners {
                let body = &model.bodies[b];
                let g = body.shape(&body.local_coords(&r));
                for (i, s) in body.slots().into_iter().enumerate() {
                    dir.terms.push((w * g[i], s));
                }
            }
            nodes.push(dir);
        }
        Ok(Self {
            nodes,
            owners: node_owners,
            body_origins: model.bodies.iter().map(|b| b.origin).collect(),
        })
    }

    /// Node positions (or velocities, from `q'`).
    pub fn positions(&self, q: &[f64], out: &mut [[f64; 3]]) {
        for (o, d) in out.iter_mut().zip(&self.nodes) {
            let v = d.eval(q);
            *o = [v[0], v[1], v[2]];
        }
    }

    /// Resultant force on each body and its moment about the body's origin point, from
    /// node forces at node positions `x` (natural coordinates `q`).
    pub fn body_loads(
        &self,
        q: &[f64],
        x: &[[f64; 3]],
        forces: &[[f64; 3]],
    ) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let nb = self.body_origins.len();
        let (mut f, mut m) = (vec![[0.0; 3]; nb], vec![[0.0; 3]; nb]);
        for ((owners, p), force) in self.owners.iter().zip(x).zip(forces) {
            let fv = Vector3::from(*force);
            for &(b, w) in owners {
                let o = 3 * self.body_origins[b];
                let arm = Vector3::new(p[0] - q[o], p[1] - q[o + 1], p[2] - q[o + 2]);
                let mv = arm.cross(&fv) * w;
                for k in 0..3 {
                    f[b][k] += w * fv[k];
                    m[b][k] += mv[k];
                }
            }
        }
        (f, m)
    }

    /// Add the generalized forces `sum C^T F` of node forces into `q_out`.
    pub fn add_forces(&self, forces: &[[f64; 3]], q_out: &mut [f64]) {
        for (f, d) in forces.iter().zip(&self.nodes) {
            d.add_grad(&Vector3::new(f[0], f[1], f[2]), 1.0, q_out);
        }
    }
}
