//! The portable inner loop: one segment at a block of points, written so the compiler
//! vectorizes across points, generic over the core factor.

use super::cores::{Core, CoreFactor, Cut, Lamb, Vat, TINY};

/// 1 / (4 pi), the Biot-Savart prefactor.
pub(super) const FOUR_PI_INV: f64 = 1.0 / (4.0 * std::f64::consts::PI);

/// One segment's velocity at a block of points, accumulated (the inner loop).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn seg_block<C: CoreFactor>(
    core: C,
    a: [f64; 3],
    b: [f64; 3],
    scale: f64,
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    u: &mut [f64],
    v: &mut [f64],
    w: &mut [f64],
) {
    let (r0x, r0y, r0z) = (b[0] - a[0], b[1] - a[1], b[2] - a[2]);
    let l2 = r0x * r0x + r0y * r0y + r0z * r0z;
    let inv_l2 = 1.0 / (l2 + TINY);
    let n = px
        .len()
        .min(py.len())
        .min(pz.len())
        .min(u.len())
        .min(v.len())
        .min(w.len());
    let (px, py, pz) = (&px[..n], &py[..n], &pz[..n]);
    let (u, v, w) = (&mut u[..n], &mut v[..n], &mut w[..n]);
    for p in 0..n {
        let (r1x, r1y, r1z) = (px[p] - a[0], py[p] - a[1], pz[p] - a[2]);
        let (r2x, r2y, r2z) = (px[p] - b[0], py[p] - b[1], pz[p] - b[2]);
        let cx = r1y * r2z - r1z * r2y;
        let cy = r1z * r2x - r1x * r2z;
        let cz = r1x * r2y - r1y * r2x;
        let c2 = cx * cx + cy * cy + cz * cz;
        let s1 = (r1x * r1x + r1y * r1y + r1z * r1z + TINY).sqrt();
        let s2 = (r2x * r2x + r2y * r2y + r2z * r2z + TINY).sqrt();
        // r0 . (r1/|r1| - r2/|r2|) K = [(r0.r1)|r2| - (r0.r2)|r1|] mult / (|r1||r2| den):
        // three square roots and one division per evaluation.
        let num =
            (r0x * r1x + r0y * r1y + r0z * r1z) * s2 - (r0x * r2x + r0y * r2y + r0z * r2z) * s1;
        let (mult, den) = core.k(c2, l2, inv_l2);
        let f = scale * num * mult / (s1 * s2 * den);
        u[p] += f * cx;
        v[p] += f * cy;
        w[p] += f * cz;
    }
}

/// One segment at a block of points, dispatched on the core model.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn seg_block_portable(
    core: Core,
    a: [f64; 3],
    b: [f64; 3],
    scale: f64,
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    u: &mut [f64],
    v: &mut [f64],
    w: &mut [f64],
) {
    match core {
        Core::Vatistas { rc4 } => seg_block(Vat(rc4), a, b, scale, px, py, pz, u, v, w),
        Core::LambOseen { a: k } => seg_block(Lamb(k), a, b, scale, px, py, pz, u, v, w),
        Core::CutOff { rc2 } => seg_block(Cut(rc2), a, b, scale, px, py, pz, u, v, w),
    }
}
