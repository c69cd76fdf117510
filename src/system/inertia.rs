//! The bodies' mass, centre of mass and inertia, checked, and the bodies built on
//! their slots.
use nalgebra::Matrix3;

use super::context::Builder;
use super::{finite3, BodyConfig};
use crate::model::{Body, ModelError};

impl Builder<'_> {
    /// The bodies of `cfg.bodies`, on the layouts of [`Self::lay_out_bodies`];
    /// needs every slot, the ground's included, created.
    pub(super) fn build_bodies(&mut self) -> Result<(), ModelError> {
        let cfg = self.cfg;
        for (i, b) in cfg.bodies.iter().enumerate() {
            let field = format!("bodies.{}", b.name);
            if !(b.mass.is_finite() && b.mass > 0.0) {
                return Err(ModelError::invalid(
                    format!("{field}.mass"),
                    b.mass,
                    "a finite mass > 0 kg",
                ));
            }
            let cg = finite3(format!("{field}.cg"), &b.cg)?;
            let inertia = inertia_of(&field, b)?;
            let layout = self.layout[i].clone();
            let mut body = Body::new(
                &b.name,
                layout.origin,
                layout.gens,
                &self.table.kinds,
                &self.table.q,
                b.mass,
                cg,
                inertia,
            )?;
            body.extra = layout.extra;
            self.bodies.push(body);
        }
        Ok(())
    }
}

/// The inertia tensor of `b` about its centre of mass, global reference axes: as
/// given, or from its principal moments and axes.
fn inertia_of(field: &str, b: &BodyConfig) -> Result<Matrix3<f64>, ModelError> {
    match (&b.inertia, &b.principal_inertia) {
        (Some(t), None) => {
            let m = Matrix3::from_fn(|r, c| t[r][c]);
            if m.iter().any(|x| !x.is_finite()) {
                return Err(ModelError::invalid(
                    format!("{field}.inertia"),
                    format!("{t:?}"),
                    "finite numbers",
                ));
            }
            Ok(m)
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
            Ok(a.transpose() * Matrix3::from_diagonal(&p) * a)
        }
        _ => Err(ModelError::invalid(
            format!("{field}.inertia"),
            if b.inertia.is_some() {
                "both inertia and principal_inertia"
            } else {
                "neither inertia nor principal_inertia"
            },
            "exactly one of inertia (3 x 3 tensor) and principal_inertia (with principal_axes)",
        )),
    }
}
