//! Linear combinations of natural-coordinate slots: the building block of
//! constraints, joint angles and material points.
use nalgebra::Vector3;

/// A 3-vector that is a fixed linear combination of slots (basic points or unit
/// vectors) of `q`: `d(q) = sum_k c_k x_{s_k}`, where `x_s = q[3 s .. 3 s + 3]`.
/// Because natural coordinates make every geometric quantity linear in `q`, its
/// derivatives are exact and cheap.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SlotSum {
    /// `(coefficient, slot)` terms.
    pub terms: Vec<(f64, usize)>,
}

impl SlotSum {
    /// The slot itself.
    pub fn slot(s: usize) -> Self {
        Self {
            terms: vec![(1.0, s)],
        }
    }
    /// `(x_to - x_from) * scale`.
    pub fn between(from: usize, to: usize, scale: f64) -> Self {
        Self {
            terms: vec![(scale, to), (-scale, from)],
        }
    }
    /// Evaluate on a stacked vector (`q`, `q'` or `q''`).
    #[inline]
    pub fn eval(&self, q: &[f64]) -> Vector3<f64> {
        let mut v = Vector3::zeros();
        for &(c, s) in &self.terms {
            v += c * Vector3::new(q[3 * s], q[3 * s + 1], q[3 * s + 2]);
        }
        v
    }
    /// Add `g^T d d(q)/dq`, the gradient of `g . d(q)`, into `out` scaled by `w`.
    #[inline]
    pub fn add_grad(&self, g: &Vector3<f64>, w: f64, out: &mut [f64]) {
        for &(c, s) in &self.terms {
            for k in 0..3 {
                out[3 * s + k] += w * c * g[k];
            }
        }
    }
    /// Call `f(index, value)` for every nonzero of the gradient of `g . d(q)`.
    #[inline]
    pub fn for_grad(&self, g: &Vector3<f64>, mut f: impl FnMut(usize, f64)) {
        for &(c, s) in &self.terms {
            for k in 0..3 {
                f(3 * s + k, c * g[k]);
            }
        }
    }

    /// `self * s`.
    pub fn scaled(&self, s: f64) -> Self {
        Self {
            terms: self.terms.iter().map(|&(c, k)| (c * s, k)).collect(),
        }
    }
    /// `self + other`, with terms of the same slot merged and zero terms dropped.
    pub fn plus(&self, other: &SlotSum) -> Self {
        let mut terms: Vec<(f64, usize)> = Vec::new();
        for &(c, s) in self.terms.iter().chain(&other.terms) {
            match terms.iter_mut().find(|t| t.1 == s) {
                Some(t) => t.0 += c,
                None => terms.push((c, s)),
            }
        }
        terms.retain(|t| t.0 != 0.0);
        Self { terms }
    }
}
