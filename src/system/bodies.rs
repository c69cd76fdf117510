//! The bodies' slots: their named points and vectors checked and created, then an
//! origin and three generators chosen among them, the rest tied to the body.
use std::collections::BTreeMap;

use nalgebra::Vector3;

use super::context::{BodyLayout, Builder, Slots};
use super::{finite3, BodyConfig, GROUND};
use crate::model::{ModelError, SlotKind};

/// A named point or vector with its reference value.
type Named<'a> = (&'a String, Vector3<f64>);

impl<'a> Builder<'a> {
    /// Slots of every body, in input order: points, then vectors (each
    /// alphabetically), then the auxiliary vectors completing its generators.
    pub(super) fn lay_out_bodies(&mut self) -> Result<(), ModelError> {
        let cfg = self.cfg;
        for (i, b) in cfg.bodies.iter().enumerate() {
            self.lay_out_body(i, b)?;
        }
        Ok(())
    }

    /// Slots of body `i`.
    fn lay_out_body(&mut self, i: usize, b: &'a BodyConfig) -> Result<(), ModelError> {
        let field = format!("bodies.{}", b.name);
        if b.name.is_empty() || b.name == GROUND || self.index.insert(&b.name, i).is_some() {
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
        let pts = basic_points(&field, b)?;
        let vecs = unit_vectors(&field, b)?;
        if pts.iter().any(|(n, _)| b.vectors.contains_key(*n)) {
            return Err(ModelError::invalid(
                format!("{field}.vectors"),
                "a name used for a point and a vector",
                "distinct names",
            ));
        }
        let mut named = BTreeMap::new();
        let mut all = Vec::new();
        for (kind, list) in [(SlotKind::Point, &pts), (SlotKind::Vector, &vecs)] {
            for (n, x) in list {
                let s = self.table.add(kind, format!("{}.{n}", b.name), *x);
                named.insert((*n).clone(), (s, kind, *x));
                all.push((s, kind, *x));
            }
        }
        let layout = self.generators(&b.name, &all);
        self.layout.push(layout);
        self.slots.push(Slots { named });
        Ok(())
    }

    /// Origin and generators of a body from its slots `all` (points first), greedy
    /// by rank (Gram-Schmidt); the directions left missing are completed with
    /// auxiliary unit vectors `<body>.aux1`, `<body>.aux2`, ... created here.
    fn generators(&mut self, body: &str, all: &[(usize, SlotKind, Vector3<f64>)]) -> BodyLayout {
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
            let s = self
                .table
                .add(SlotKind::Vector, format!("{body}.aux{aux}"), e);
            basis.push(e);
            gens.push(s);
        }
        BodyLayout {
            origin,
            gens: [gens[0], gens[1], gens[2]],
            extra,
        }
    }
}

/// The basic points of `b`, finite and apart.
fn basic_points<'b>(field: &str, b: &'b BodyConfig) -> Result<Vec<Named<'b>>, ModelError> {
    let mut pts: Vec<Named<'b>> = Vec::new();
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
    Ok(pts)
}

/// The unit vectors of `b`, finite, of length 1 and of distinct directions.
fn unit_vectors<'b>(field: &str, b: &'b BodyConfig) -> Result<Vec<Named<'b>>, ModelError> {
    let mut vecs: Vec<Named<'b>> = Vec::new();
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
    Ok(vecs)
}
