//! The x86-64 inner loops: AVX2 + FMA and AVX-512 copies of the portable loop for the
//! Vatistas and cut-off cores (Lamb-Oseen uses the portable loop; the last partial
//! group of points runs masked), and the per-segment drivers compiled with those
//! features.

use std::ops::Range;

use super::cores::{Core, Lamb, TINY};
use super::portable::{seg_block, FOUR_PI_INV};
use super::soa::{seg_of, Out, Points, Segments};

/// One segment's constants broadcast to the four lanes of [`seg_block_avx2`].
#[derive(Clone, Copy)]
struct SegmentLanes {
    a: [std::arch::x86_64::__m256d; 3],
    r0: [std::arch::x86_64::__m256d; 3],
    /// (r_c |r0|)^4 + TINY for Vatistas.
    k4: std::arch::x86_64::__m256d,
    /// r_c^2 |r0|^2 for the cut-off.
    rc2l2: std::arch::x86_64::__m256d,
    vatistas: bool,
}

/// The segment's velocity per unit circulation / (4 pi) at four points: the three
/// components of f c with c = r1 x r2.
#[inline]
#[target_feature(enable = "avx2,fma")]
fn lanes_avx2(
    s: &SegmentLanes,
    x: std::arch::x86_64::__m256d,
    y: std::arch::x86_64::__m256d,
    z: std::arch::x86_64::__m256d,
) -> [std::arch::x86_64::__m256d; 3] {
    use std::arch::x86_64::*;
    // The portable loop's guards (TINY under each root and in the core denominator), so
    // both give v = 0 at end points and on the segment's line.
    let tiny = _mm256_set1_pd(TINY);
    let [ox, oy, oz] = s.r0;
    let (r1x, r1y, r1z) = (
        _mm256_sub_pd(x, s.a[0]),
        _mm256_sub_pd(y, s.a[1]),
        _mm256_sub_pd(z, s.a[2]),
    );
    let (r2x, r2y, r2z) = (
        _mm256_sub_pd(r1x, ox),
        _mm256_sub_pd(r1y, oy),
        _mm256_sub_pd(r1z, oz),
    );
    // r1 x r2 = r1 x (r1 - r0) = r0 x r1.
    let cx = _mm256_fmsub_pd(oy, r1z, _mm256_mul_pd(oz, r1y));
    let cy = _mm256_fmsub_pd(oz, r1x, _mm256_mul_pd(ox, r1z));
    let cz = _mm256_fmsub_pd(ox, r1y, _mm256_mul_pd(oy, r1x));
    let c2 = _mm256_fmadd_pd(cx, cx, _mm256_fmadd_pd(cy, cy, _mm256_mul_pd(cz, cz)));
    let q1 = _mm256_fmadd_pd(r1x, r1x, _mm256_fmadd_pd(r1y, r1y, _mm256_mul_pd(r1z, r1z)));
    let q2 = _mm256_fmadd_pd(r2x, r2x, _mm256_fmadd_pd(r2y, r2y, _mm256_mul_pd(r2z, r2z)));
    let s1 = _mm256_sqrt_pd(_mm256_add_pd(q1, tiny));
    let s2 = _mm256_sqrt_pd(_mm256_add_pd(q2, tiny));
    let d1 = _mm256_fmadd_pd(ox, r1x, _mm256_fmadd_pd(oy, r1y, _mm256_mul_pd(oz, r1z)));
    let d2 = _mm256_fmadd_pd(ox, r2x, _mm256_fmadd_pd(oy, r2y, _mm256_mul_pd(oz, r2z)));
    // r0 . (r1/|r1| - r2/|r2|) K = [(r0.r1)|r2| - (r0.r2)|r1|] / (|r1||r2| den).
    let num = _mm256_fmsub_pd(d1, s2, _mm256_mul_pd(d2, s1));
    let (num, den) = if s.vatistas {
        (num, _mm256_sqrt_pd(_mm256_fmadd_pd(c2, c2, s.k4)))
    } else {
        let keep = _mm256_cmp_pd::<_CMP_GT_OQ>(c2, s.rc2l2);
        (_mm256_and_pd(keep, num), _mm256_add_pd(c2, tiny))
    };
    let f = _mm256_div_pd(num, _mm256_mul_pd(_mm256_mul_pd(s1, s2), den));
    [
        _mm256_mul_pd(f, cx),
        _mm256_mul_pd(f, cy),
        _mm256_mul_pd(f, cz),
    ]
}

/// AVX2 + FMA version of [`seg_block`] for the Vatistas and cut-off cores: four lanes
/// (the last partial group through masked loads and stores), the hardware square root
/// and division (two or three `vsqrtpd` and one `vdivpd` per four evaluations), the
/// cross product taken as r0 x r1 and r2 as r1 - r0 so the loop holds only A and r0.
///
/// The square root and divide unit runs beside the multiply-add pipes, so this beats a
/// single-precision reciprocal square root refined by Newton steps, whose 30-odd extra
/// multiply-adds lengthen the chain: on a Zen 1 EPYC (256-bit operations split in two)
/// 1.4e8 against 8.6e7 evaluations per second and core.
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
fn seg_block_avx2(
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
    use std::arch::x86_64::*;
    let n = px
        .len()
        .min(py.len())
        .min(pz.len())
        .min(u.len())
        .min(v.len())
        .min(w.len());
    let r0 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let l2 = r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2];
    let (vatistas, k4, rc2l2) = match core {
        Core::Vatistas { rc4 } => (true, rc4 * l2 * l2, 0.0),
        Core::CutOff { rc2 } => (false, 0.0, rc2 * l2),
        Core::LambOseen { a: k } => {
            // exp() has no vector form here: the portable loop.
            seg_block(Lamb(k), a, b, scale, px, py, pz, u, v, w);
            return;
        }
    };
    let lanes = SegmentLanes {
        a: a.map(|c| _mm256_set1_pd(c)),
        r0: r0.map(|c| _mm256_set1_pd(c)),
        k4: _mm256_set1_pd(k4 + TINY),
        rc2l2: _mm256_set1_pd(rc2l2),
        vatistas,
    };
    let vs = _mm256_set1_pd(scale);
    let mut p = 0;
    while p + 4 <= n {
        // SAFETY: p + 4 <= n and every slice holds at least n elements.
        unsafe {
            let x = _mm256_loadu_pd(px.as_ptr().add(p));
            let y = _mm256_loadu_pd(py.as_ptr().add(p));
            let z = _mm256_loadu_pd(pz.as_ptr().add(p));
            let [fx, fy, fz] = lanes_avx2(&lanes, x, y, z);
            for (out, f) in [(&mut *u, fx), (&mut *v, fy), (&mut *w, fz)] {
                let q = out.as_mut_ptr().add(p);
                _mm256_storeu_pd(q, _mm256_fmadd_pd(vs, f, _mm256_loadu_pd(q)));
            }
        }
        p += 4;
    }
    if p < n {
        // Lanes p..n of the last group: masked-off lanes load 0 (a finite evaluation at
        // the origin) and are not stored.
        let left = (n - p) as i64;
        let mask = _mm256_set_epi64x(
            -i64::from(left > 3),
            -i64::from(left > 2),
            -i64::from(left > 1),
            -i64::from(left > 0),
        );
        // SAFETY: the mask reads and writes only lanes below n - p.
        unsafe {
            let x = _mm256_maskload_pd(px.as_ptr().add(p), mask);
            let y = _mm256_maskload_pd(py.as_ptr().add(p), mask);
            let z = _mm256_maskload_pd(pz.as_ptr().add(p), mask);
            let [fx, fy, fz] = lanes_avx2(&lanes, x, y, z);
            for (out, f) in [(&mut *u, fx), (&mut *v, fy), (&mut *w, fz)] {
                let q = out.as_mut_ptr().add(p);
                let sum = _mm256_fmadd_pd(vs, f, _mm256_maskload_pd(q, mask));
                _mm256_maskstore_pd(q, mask, sum);
            }
        }
    }
}

/// `1 / sqrt(x)` from `vrsqrt14pd` (14 bits) refined by two Newton steps (28 -> 56
/// bits, full double precision) where `FULL`, by one (28 bits: a relative error of
/// about 6e-9) where not.
#[inline]
#[target_feature(enable = "avx512f")]
fn rsqrt_avx512<const FULL: bool>(x: std::arch::x86_64::__m512d) -> std::arch::x86_64::__m512d {
    use std::arch::x86_64::*;
    let y0 = _mm512_rsqrt14_pd(x);
    let hx = _mm512_mul_pd(_mm512_set1_pd(0.5), x);
    let th = _mm512_set1_pd(1.5);
    let y1 = _mm512_mul_pd(y0, _mm512_fnmadd_pd(hx, _mm512_mul_pd(y0, y0), th));
    if FULL {
        _mm512_mul_pd(y1, _mm512_fnmadd_pd(hx, _mm512_mul_pd(y1, y1), th))
    } else {
        y1
    }
}

/// AVX-512 version of [`seg_block_avx2`]: eight lanes, [`rsqrt_avx512`] (full double
/// precision where `FULL`, 28 bits for a treecode's near field), 32 vector registers,
/// the last partial group masked. The tree's near field calls it on batches of 20-64
/// points, where a scalar remainder loop would cost as much as the vector groups.
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
fn seg_block_avx512<const FULL: bool>(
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
    use std::arch::x86_64::*;
    let n = px
        .len()
        .min(py.len())
        .min(pz.len())
        .min(u.len())
        .min(v.len())
        .min(w.len());
    let (r0x, r0y, r0z) = (b[0] - a[0], b[1] - a[1], b[2] - a[2]);
    let l2 = r0x * r0x + r0y * r0y + r0z * r0z;
    let (vat, k4, rc2l2) = match core {
        Core::Vatistas { rc4 } => (true, rc4 * l2 * l2, 0.0),
        Core::CutOff { rc2 } => (false, 0.0, rc2 * l2),
        Core::LambOseen { a: k } => {
            seg_block(Lamb(k), a, b, scale, px, py, pz, u, v, w);
            return;
        }
    };
    let rsqrt = |x| rsqrt_avx512::<FULL>(x);
    let floor = _mm512_set1_pd(1e-30);
    let (ax, ay, az) = (
        _mm512_set1_pd(a[0]),
        _mm512_set1_pd(a[1]),
        _mm512_set1_pd(a[2]),
    );
    let (bx, by, bz) = (
        _mm512_set1_pd(b[0]),
        _mm512_set1_pd(b[1]),
        _mm512_set1_pd(b[2]),
    );
    let (ox, oy, oz) = (
        _mm512_set1_pd(r0x),
        _mm512_set1_pd(r0y),
        _mm512_set1_pd(r0z),
    );
    let vk4 = _mm512_set1_pd(k4);
    let vrc = _mm512_set1_pd(rc2l2);
    let vs = _mm512_set1_pd(scale);
    let mut p = 0;
    while p < n {
        // The last partial group through masked loads and stores: masked-off lanes
        // load 0 (a finite evaluation at the origin) and are not stored.
        let mask: __mmask8 = if n - p >= 8 {
            0xff
        } else {
            (1u8 << (n - p)) - 1
        };
        // SAFETY: the mask reads and writes only lanes below n - p, and every slice
        // holds at least n elements.
        let (x, y, z) = unsafe {
            (
                _mm512_maskz_loadu_pd(mask, px.as_ptr().add(p)),
                _mm512_maskz_loadu_pd(mask, py.as_ptr().add(p)),
                _mm512_maskz_loadu_pd(mask, pz.as_ptr().add(p)),
            )
        };
        let (r1x, r1y, r1z) = (
            _mm512_sub_pd(x, ax),
            _mm512_sub_pd(y, ay),
            _mm512_sub_pd(z, az),
        );
        let (r2x, r2y, r2z) = (
            _mm512_sub_pd(x, bx),
            _mm512_sub_pd(y, by),
            _mm512_sub_pd(z, bz),
        );
        let cx = _mm512_fmsub_pd(r1y, r2z, _mm512_mul_pd(r1z, r2y));
        let cy = _mm512_fmsub_pd(r1z, r2x, _mm512_mul_pd(r1x, r2z));
        let cz = _mm512_fmsub_pd(r1x, r2y, _mm512_mul_pd(r1y, r2x));
        let c2 = _mm512_fmadd_pd(cx, cx, _mm512_fmadd_pd(cy, cy, _mm512_mul_pd(cz, cz)));
        let q1 = _mm512_fmadd_pd(r1x, r1x, _mm512_fmadd_pd(r1y, r1y, _mm512_mul_pd(r1z, r1z)));
        let q2 = _mm512_fmadd_pd(r2x, r2x, _mm512_fmadd_pd(r2y, r2y, _mm512_mul_pd(r2z, r2z)));
        let y1 = rsqrt(_mm512_max_pd(q1, floor));
        let y2 = rsqrt(_mm512_max_pd(q2, floor));
        let d1 = _mm512_fmadd_pd(ox, r1x, _mm512_fmadd_pd(oy, r1y, _mm512_mul_pd(oz, r1z)));
        let d2 = _mm512_fmadd_pd(ox, r2x, _mm512_fmadd_pd(oy, r2y, _mm512_mul_pd(oz, r2z)));
        let num = _mm512_fmsub_pd(d1, y1, _mm512_mul_pd(d2, y2));
        let kf = if vat {
            rsqrt(_mm512_max_pd(_mm512_fmadd_pd(c2, c2, vk4), floor))
        } else {
            let y3 = rsqrt(_mm512_max_pd(c2, floor));
            let keep = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(c2, vrc);
            _mm512_maskz_mul_pd(keep, y3, y3)
        };
        let f = _mm512_mul_pd(vs, _mm512_mul_pd(num, kf));
        // SAFETY: as for the loads.
        unsafe {
            let pu = u.as_mut_ptr().add(p);
            let pv = v.as_mut_ptr().add(p);
            let pw = w.as_mut_ptr().add(p);
            let su = _mm512_fmadd_pd(f, cx, _mm512_maskz_loadu_pd(mask, pu));
            let sv = _mm512_fmadd_pd(f, cy, _mm512_maskz_loadu_pd(mask, pv));
            let sw = _mm512_fmadd_pd(f, cz, _mm512_maskz_loadu_pd(mask, pw));
            _mm512_mask_storeu_pd(pu, mask, su);
            _mm512_mask_storeu_pd(pv, mask, sv);
            _mm512_mask_storeu_pd(pw, mask, sw);
        }
        p += 8;
    }
}

#[target_feature(enable = "avx2,fma")]
pub(super) fn sum_block_avx2(
    core: Core,
    seg: &Segments,
    range: Range<usize>,
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    out: Out,
) {
    let (u, v, w) = out;
    for s in range {
        let (a, b) = seg_of(seg, s);
        seg_block_avx2(core, a, b, seg.gamma[s] * FOUR_PI_INV, px, py, pz, u, v, w);
    }
}

#[target_feature(enable = "avx2,fma")]
pub(super) fn matrix_col_avx2(core: Core, a: [f64; 3], b: [f64; 3], pts: &Points, out: Out) {
    let (u, v, w) = out;
    seg_block_avx2(core, a, b, FOUR_PI_INV, &pts.x, &pts.y, &pts.z, u, v, w);
}

/// The summed AVX-512 loop over segments `range`; `FULL` as for [`seg_block_avx512`].
#[target_feature(enable = "avx512f")]
pub(super) fn sum_block_avx512<const FULL: bool>(
    core: Core,
    seg: &Segments,
    range: Range<usize>,
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    out: Out,
) {
    let (u, v, w) = out;
    for s in range {
        let (a, b) = seg_of(seg, s);
        seg_block_avx512::<FULL>(core, a, b, seg.gamma[s] * FOUR_PI_INV, px, py, pz, u, v, w);
    }
}

#[target_feature(enable = "avx512f")]
pub(super) fn matrix_col_avx512(core: Core, a: [f64; 3], b: [f64; 3], pts: &Points, out: Out) {
    let (u, v, w) = out;
    seg_block_avx512::<true>(core, a, b, FOUR_PI_INV, &pts.x, &pts.y, &pts.z, u, v, w);
}
