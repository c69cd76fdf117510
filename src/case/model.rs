//! The model a structural or coupled case describes: the wing generator's chain from
//! `[wing]`, or the bodies and joints of `[system]`; and the quantities derived from
//! the case that the run needs (span stations, the tip load, output times).
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Vector3;

use super::schema::{Case, MassConfig, StiffnessConfig};
use crate::coupling::SurfaceBodies;
use crate::model::wing::{
    build_chain, BodyMass, BoxSection, ChainSlots, ChainSpec, RootKind, Stiffness,
};
use crate::model::{Model, ModelError, PointLoad};

static MODEL_BUILDS: AtomicUsize = AtomicUsize::new(0);

/// How many models have been built from cases in this process (a debug counter:
/// the plan builds each run's model once).
pub fn model_builds() -> usize {
    MODEL_BUILDS.load(Ordering::Relaxed)
}

impl Case {
    /// The bodies that carry the lattice of a coupled case: the wing generator's
    /// chain between its span stations y_0 = 0 .. y_N = semi-span, or the
    /// `coupling.bodies` of a `[system]` (rules in [`Case::placed_aero`]).
    pub fn surface_bodies(&self, model: &Model) -> Result<SurfaceBodies, ModelError> {
        if let Some(w) = &self.wing {
            let h = w.semi_span / w.bodies as f64;
            let stations = (0..=w.bodies).map(|i| i as f64 * h).collect();
            return SurfaceBodies::chain((0..w.bodies).collect(), stations, "wing.bodies");
        }
        let c = &self.coupling;
        let mut bodies = Vec::with_capacity(c.bodies.len());
        for (i, name) in c.bodies.iter().enumerate() {
            match model.bodies.iter().position(|b| &b.name == name) {
                Some(b) if !bodies.contains(&b) => bodies.push(b),
                found => {
                    let names: Vec<&str> = model.bodies.iter().map(|b| b.name.as_str()).collect();
                    let why = if found.is_some() {
                        "listed once"
                    } else {
                        "a body of [system]"
                    };
                    return Err(ModelError::invalid(
                        format!("coupling.bodies[{i}]"),
                        format!("\"{name}\""),
                        format!("{why} (bodies: {})", names.join(", ")),
                    ));
                }
            }
        }
        match (bodies.len(), c.span_stations.is_empty()) {
            (0, _) => Err(ModelError::invalid(
                "coupling.bodies",
                "empty",
                "the [system] bodies that carry the [aero] lattice, root to tip",
            )),
            (1, true) => Ok(SurfaceBodies::single(bodies[0])),
            _ => SurfaceBodies::chain(bodies, c.span_stations.clone(), "coupling.span_stations"),
        }
    }

    /// The chain specification of the wing.
    pub fn chain_spec(&self) -> Result<ChainSpec, ModelError> {
        let w = self
            .wing
            .as_ref()
            .ok_or_else(|| ModelError::invalid("wing", "missing", "a [wing] table"))?;
        let h = w.semi_span / w.bodies as f64;
        let masses = match &w.mass {
            MassConfig::Table {
                mass,
                inertia,
                cg_offset,
            } => mass
                .iter()
                .zip(inertia)
                .map(|(m, i)| BodyMass {
                    mass: *m,
                    inertia: *i,
                    cg_offset: *cg_offset,
                })
                .collect(),
            MassConfig::Uniform {
                per_length,
                polar_per_length,
            } => {
                let own = per_length * h.powi(3) / 12.0;
                vec![
                    BodyMass {
                        mass: per_length * h,
                        inertia: [own, polar_per_length * h, own + polar_per_length * h],
                        cg_offset: 0.0,
                    };
                    w.bodies
                ]
            }
        };
        let stiffness = match &w.stiffness {
            StiffnessConfig::Uniform { ei, gj } => Stiffness::Uniform { ei: *ei, gj: *gj },
            StiffnessConfig::Box {
                root_chord,
                taper,
                thickness_root,
                thickness_tip,
                skin,
                box_width_fraction,
                young,
                shear,
            } => Stiffness::Box(BoxSection {
                root_chord: *root_chord,
                taper: *taper,
                semi_span: w.semi_span,
                thickness_root: *thickness_root,
                thickness_tip: *thickness_tip,
                skin: *skin,
                box_width_fraction: *box_width_fraction,
                young: *young,
                shear: *shear,
            }),
        };
        Ok(ChainSpec {
            lengths: vec![h; w.bodies],
            masses,
            root: if w.root == "ground" {
                RootKind::Ground
            } else {
                RootKind::WeldedBody
            },
            stiffness,
            stiffness_damping: w.stiffness_damping,
            z0: w.height,
            motion: self.motion.clone(),
            gravity: Vector3::from(self.gravity),
        })
    }

    /// Build the model (the chain's slots are empty for `[system]`).
    pub fn model(&self) -> Result<(Model, ChainSlots), ModelError> {
        MODEL_BUILDS.fetch_add(1, Ordering::Relaxed);
        match &self.system {
            Some(s) => Ok((
                s.build(&self.motion, Vector3::from(self.gravity))?.model,
                ChainSlots::default(),
            )),
            None => build_chain(&self.chain_spec()?),
        }
    }

    /// The tip load of the initial condition, as a point load on the tip body.
    pub fn tip_load(&self, model: &Model, force: [f64; 3]) -> PointLoad {
        // The tip point is the last body's first generator: weights [0, 1, 0, 0].
        let b = model.bodies.len() - 1;
        PointLoad {
            body: b,
            weights: nalgebra::Vector4::new(0.0, 1.0, 0.0, 0.0),
            force: Vector3::from(force),
        }
    }

    /// Output times from the solver settings.
    pub fn output_times(&self) -> Vec<f64> {
        let n = (self.solver.t_end / self.solver.output_dt).round().max(1.0) as usize;
        (1..=n)
            .map(|i| (i as f64 * self.solver.output_dt).min(self.solver.t_end))
            .collect()
    }
}
