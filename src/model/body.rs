//! Rigid bodies in natural coordinates and their constant mass matrices
//! (Garcia de Jalon & Bayo, Kinematic and Dynamic Simulation of Multibody Systems,
//! ch. 3 and 5).
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

use super::{ModelError, SlotSum};

/// What a slot of `q` holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlotKind {
    /// A basic point (m).
    Point,
    /// A unit vector.
    Vector,
}

/// A rigid body: an origin point and three generators (points or unit vectors) that
/// span space, plus mass properties. Every material point is
/// `r = r0 + X c` with `X = [d1 d2 d3]`, `d_k = x_k - r0` for a point generator and
/// `d_k = x_k` for a vector, and `c` constant.
#[derive(Debug, Clone)]
pub struct Body {
    /// Name for messages and output.
    pub name: String,
    /// Slot of the origin point.
    pub origin: usize,
    /// Slots of the three generators.
    pub generators: [usize; 3],
    /// Which generators are points.
    pub generator_is_point: [bool; 3],
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the reference configuration (m, global axes).
    pub cg: Vector3<f64>,
    /// Inertia tensor about the centre of mass (kg m^2, global reference axes).
    pub inertia: Matrix3<f64>,
    /// Reference generator matrix `X0` (columns d1, d2, d3).
    pub x0: Matrix3<f64>,
    /// Reference origin position.
    pub r0: Vector3<f64>,
    /// `G = integral of g g^T dm` (4 x 4); the body's mass matrix is `G (x) I3`.
    pub g: Matrix4<f64>,
    /// `integral of g dm`: gravity and uniform loads enter through it.
    pub g_first: Vector4<f64>,
    /// Further slots of the body beyond its origin and generators, each tied to them
    /// by a linear constraint (empty for the wing chain).
    pub extra: Vec<usize>,
}

impl Body {
    /// Build a body from reference slot positions, checking its geometry and mass.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: &str,
        origin: usize,
        generators: [usize; 3],
        kinds: &[SlotKind],
        q_ref: &[f64],
        mass: f64,
        cg: Vector3<f64>,
        inertia: Matrix3<f64>,
    ) -> Result<Self, ModelError> {
        let at = |s: usize| Vector3::new(q_ref[3 * s], q_ref[3 * s + 1], q_ref[3 * s + 2]);
        let r0 = at(origin);
        let mut x0 = Matrix3::zeros();
        let mut is_point = [false; 3];
        for (k, &s) in generators.iter().enumerate() {
            is_point[k] = kinds[s] == SlotKind::Point;
            let d = if is_point[k] { at(s) - r0 } else { at(s) };
            if is_point[k] && d.norm() < 1e-9 {
                return Err(ModelError::invalid(
                    format!("bodies.{name}.points"),
                    "coincident basic points",
                    "distinct points (distance > 1e-9 m)",
                ));
            }
            x0.set_column(k, &d);
        }
        let det = x0.determinant();
        let scale = x0.column(0).norm() * x0.column(1).norm() * x0.column(2).norm();
        if det.abs() <= 1e-9 * scale {
            return Err(ModelError::invalid(
                format!("bodies.{name}"),
                "generators are parallel or coplanar",
                "two points and vectors that span space (independent directions)",
            ));
        }
        if !(mass.is_finite() && mass >= 0.0) {
            return Err(ModelError::invalid(
                format!("bodies.{name}.mass"),
                mass,
                "a finite mass >= 0 kg (0 only for a ground or prescribed body)",
            ));
        }
        check_inertia(name, mass, &inertia)?;
        let x0_inv = x0.try_inverse().ok_or_else(|| {
            ModelError::invalid(
                format!("bodies.{name}"),
                "singular generators",
                "independent",
            )
        })?;
        // First moment a = m c_G and second moment J = X0^-1 J_rho X0^-T about r0,
        // J_rho = 1/2 tr(I_O) I - I_O with I_O the inertia about r0 (parallel axes).
        let d = cg - r0;
        let i_o = inertia + mass * (Matrix3::identity() * d.norm_squared() - d * d.transpose());
        let j_rho = Matrix3::identity() * (0.5 * i_o.trace()) - i_o;
        let a = mass * (x0_inv * d);
        let j = x0_inv * j_rho * x0_inv.transpose();
        let p = Vector3::new(
            f64::from(u8::from(is_point[0])),
            f64::from(u8::from(is_point[1])),
            f64::from(u8::from(is_point[2])),
        );
        let jp = j * p;
        let mut g = Matrix4::zeros();
        g[(0, 0)] = mass - 2.0 * p.dot(&a) + p.dot(&jp);
        for k in 0..3 {
            g[(0, k + 1)] = a[k] - jp[k];
            g[(k + 1, 0)] = a[k] - jp[k];
            for l in 0..3 {
                g[(k + 1, l + 1)] = j[(k, l)];
            }
        }
        let g_first = Vector4::new(mass - p.dot(&a), a[0], a[1], a[2]);
        Ok(Self {
            name: name.to_string(),
            origin,
            generators,
            generator_is_point: is_point,
            mass,
            cg,
            inertia,
            x0,
            r0,
            g,
            g_first,
            extra: Vec::new(),
        })
    }

    /// The four slots `[origin, g1, g2, g3]` in the order of `G`.
    pub fn slots(&self) -> [usize; 4] {
        [
            self.origin,
            self.generators[0],
            self.generators[1],
            self.generators[2],
        ]
    }

    /// Generator direction `d_k` as a [`SlotSum`].
    pub fn generator_dir(&self, k: usize) -> SlotSum {
        if self.generator_is_point[k] {
            SlotSum::between(self.origin, self.generators[k], 1.0)
        } else {
            SlotSum::slot(self.generators[k])
        }
    }

    /// The material point at `r_ref` (reference configuration) as a [`SlotSum`] over the
    /// body's four slots: `sum_i g_i(c) x_i`.
    pub fn material_point(&self, r_ref: &Vector3<f64>) -> SlotSum {
        let w = self.shape(&self.local_coords(r_ref));
        let s = self.slots();
        SlotSum {
            terms: (0..4)
                .filter(|&i| w[i] != 0.0)
                .map(|i| (w[i], s[i]))
                .collect(),
        }
    }

    /// The material direction equal to `d_ref` in the reference configuration:
    /// `X c` with `c = X0^-1 d_ref`.
    pub fn material_dir(&self, d_ref: &Vector3<f64>) -> SlotSum {
        let c = self.x0.try_inverse().unwrap_or_else(Matrix3::identity) * d_ref;
        let mut d = SlotSum::default();
        for k in 0..3 {
            if c[k] != 0.0 {
                d = d.plus(&self.generator_dir(k).scaled(c[k]));
            }
        }
        d
    }

    /// Every slot of the body: origin, generators and extra slots.
    pub fn all_slots(&self) -> Vec<usize> {
        let mut v = self.slots().to_vec();
        v.extend(&self.extra);
        v
    }

    /// Local coordinates `c` of a material point given in the reference configuration.
    pub fn local_coords(&self, r_ref: &Vector3<f64>) -> Vector3<f64> {
        self.x0.try_inverse().unwrap_or_else(Matrix3::identity) * (r_ref - self.r0)
    }

    /// Shape weights `g(c) = [1 - sum over point generators c_k, c1, c2, c3]`: the
    /// point is `sum_i g_i x_{slot_i}`.
    pub fn shape(&self, c: &Vector3<f64>) -> Vector4<f64> {
        let mut g0 = 1.0;
        for k in 0..3 {
            if self.generator_is_point[k] {
                g0 -= c[k];
            }
        }
        Vector4::new(g0, c[0], c[1], c[2])
    }
}

/// An inertia tensor must be symmetric positive definite and satisfy the triangle
/// inequality of its principal moments (I1 <= I2 + I3 and permutations).
fn check_inertia(name: &str, mass: f64, i: &Matrix3<f64>) -> Result<(), ModelError> {
    let field = format!("bodies.{name}.inertia");
    if mass == 0.0 && i.norm() == 0.0 {
        return Ok(());
    }
    if (i - i.transpose()).norm() > 1e-9 * i.norm() {
        return Err(ModelError::invalid(
            field,
            format!("{i:?}"),
            "a symmetric tensor",
        ));
    }
    let eig = i.symmetric_eigenvalues();
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    if a <= 0.0 || b <= 0.0 || c <= 0.0 {
        return Err(ModelError::invalid(
            field,
            format!("principal moments {a:.6e}, {b:.6e}, {c:.6e}"),
            "positive definite (all principal moments > 0 kg m^2)",
        ));
    }
    let tol = 1e-9 * (a + b + c);
    if a > b + c + tol || b > a + c + tol || c > a + b + tol {
        return Err(ModelError::invalid(
            field,
            format!("principal moments {a:.6e}, {b:.6e}, {c:.6e}"),
            "principal moments that satisfy the triangle inequality (each <= sum of the others)",
        ));
    }
    Ok(())
}
