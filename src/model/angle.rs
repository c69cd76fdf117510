//! Relative rotation angles of a joint as functions of the natural coordinates.
use nalgebra::Vector3;

use super::SlotSum;

/// The angle from direction `a` to direction `b` about `axis`:
/// `theta = atan2((a x b) . axis, a . b)`. Exact when `a` and `b` are normal to a
/// unit `axis` (which the universal-joint constraint guarantees); the magnitude of
/// `a` and `b` does not matter.
#[derive(Debug, Clone, PartialEq)]
pub struct JointAngle {
    /// Direction fixed in the first body.
    pub a: SlotSum,
    /// Direction fixed in the second body.
    pub b: SlotSum,
    /// Rotation axis (unit length in the reference configuration).
    pub axis: SlotSum,
}

impl JointAngle {
    /// The angle at `q`.
    pub fn value(&self, q: &[f64]) -> f64 {
        let (a, b, e) = (self.a.eval(q), self.b.eval(q), self.axis.eval(q));
        a.cross(&b).dot(&e).atan2(a.dot(&b))
    }

    /// The angle and its gradient `d theta / d q` (added into `grad` scaled by `w`).
    pub fn value_and_grad(&self, q: &[f64], w: f64, grad: &mut [f64]) -> f64 {
        self.value_and_add_grad(q, |_| w, grad)
    }

    /// The angle `theta` and its gradient added into `grad` scaled by `weight(theta)`
    /// (a spring torque, say), in one evaluation of the directions.
    pub fn value_and_add_grad(
        &self,
        q: &[f64],
        weight: impl FnOnce(f64) -> f64,
        grad: &mut [f64],
    ) -> f64 {
        let (a, b, e) = (self.a.eval(q), self.b.eval(q), self.axis.eval(q));
        let (y, x) = (a.cross(&b).dot(&e), a.dot(&b));
        let theta = y.atan2(x);
        let w = weight(theta);
        let r2 = x * x + y * y;
        // d theta = (x dy - y dx) / r2; dy = (b x e).da + (e x a).db + (a x b).de;
        // dx = b.da + a.db.
        let ga: Vector3<f64> = (x * b.cross(&e) - y * b) / r2;
        let gb: Vector3<f64> = (x * e.cross(&a) - y * a) / r2;
        let ge: Vector3<f64> = x * a.cross(&b) / r2;
        self.a.add_grad(&ga, w, grad);
        self.b.add_grad(&gb, w, grad);
        self.axis.add_grad(&ge, w, grad);
        theta
    }

    /// The angle's rate `theta' = (d theta / d q) q'`.
    pub fn rate(&self, q: &[f64], qd: &[f64]) -> f64 {
        let (a, b, e) = (self.a.eval(q), self.b.eval(q), self.axis.eval(q));
        let (ad, bd, ed) = (self.a.eval(qd), self.b.eval(qd), self.axis.eval(qd));
        let (y, x) = (a.cross(&b).dot(&e), a.dot(&b));
        let yd = ad.cross(&b).dot(&e) + a.cross(&bd).dot(&e) + a.cross(&b).dot(&ed);
        let xd = ad.dot(&b) + a.dot(&bd);
        (x * yd - y * xd) / (x * x + y * y)
    }
}
