//! Biot-Savart kernels of straight vortex segments, as pure functions over flat
//! structure-of-arrays slices.
//!
//! Velocity induced at P by a segment A -> B of circulation Gamma
//! (Katz & Plotkin, Low-Speed Aerodynamics, eq. 10.115 / 2.68):
//!
//! ```text
//! r0 = B - A, r1 = P - A, r2 = P - B, c = r1 x r2
//! v  = Gamma / (4 pi) * c / |c|^2 * r0 . (r1/|r1| - r2/|r2|)
//! ```
//!
//! The factor 1/|c|^2 = 1 / (h^2 |r0|^2) (h the distance from the segment's line) is
//! replaced by a branch-free core factor K(|c|^2, |r0|^2):
//! - Vatistas n = 2: K = 1 / sqrt(|c|^4 + (r_c |r0|)^4)  (v_theta ~ h / sqrt(h^4 + r_c^4));
//! - Lamb-Oseen: K = (1 - exp(-1.25643 h^2 / r_c^2)) / |c|^2;
//! - cut-off: K = [h > r_c] / |c|^2 (a select, no branch).
//!
//! Two forms: [`velocity_sum`] (velocity at many points from many segments, summed)
//! and [`velocity_matrix`] / [`normal_influence`] (one column per segment, unit
//! circulation, for influence matrices). Points are the inner loop so the compiler
//! vectorizes across points; the work is split over points (or segments) with rayon.
//! On x86-64 an AVX2 copy of each loop is selected at run time.

use rayon::prelude::*;

use crate::config::CoreConfig;

const FOUR_PI_INV: f64 = 1.0 / (4.0 * std::f64::consts::PI);
/// Guards 0/0 at segment end points and on zero-length segments (gives v = 0 there).
const TINY: f64 = 1e-30;
/// Points per block of the summed kernel (outputs stay in L1).
const BLOCK: usize = 128;
/// Below this many segment-point pairs the kernels run on the calling thread.
const PAR_THRESHOLD: usize = 1 << 15;

/// Core model with precomputed parameters (see module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Core {
    /// Vatistas n = 2 with r_c^4.
    Vatistas {
        /// r_c^4, m^4.
        rc4: f64,
    },
    /// Lamb-Oseen with 1.25643 / r_c^2.
    LambOseen {
        /// 1.25643 / r_c^2, 1/m^2.
        a: f64,
    },
    /// Cut-off with r_c^2.
    CutOff {
        /// r_c^2, m^2.
        rc2: f64,
    },
}

impl From<CoreConfig> for Core {
    fn from(c: CoreConfig) -> Self {
        match c {
            CoreConfig::Vatistas { radius } => Core::Vatistas {
                rc4: radius.powi(4),
            },
            CoreConfig::LambOseen { radius } => Core::LambOseen {
                a: 1.25643 / (radius * radius),
            },
            CoreConfig::CutOff { radius } => Core::CutOff {
                rc2: radius * radius,
            },
        }
    }
}

trait CoreFactor: Copy + Send + Sync {
    /// Core factor K = mult / den as the pair (mult, den), from |c|^2, |r0|^2, 1/|r0|^2.
    fn k(self, c2: f64, l2: f64, inv_l2: f64) -> (f64, f64);
}

#[derive(Clone, Copy)]
struct Vat(f64);
impl CoreFactor for Vat {
    #[inline(always)]
    fn k(self, c2: f64, l2: f64, _inv_l2: f64) -> (f64, f64) {
        (1.0, (c2 * c2 + self.0 * l2 * l2 + TINY).sqrt())
    }
}
#[derive(Clone, Copy)]
struct Lamb(f64);
impl CoreFactor for Lamb {
    #[inline(always)]
    fn k(self, c2: f64, _l2: f64, inv_l2: f64) -> (f64, f64) {
        (1.0 - (-self.0 * c2 * inv_l2).exp(), c2 + TINY)
    }
}
#[derive(Clone, Copy)]
struct Cut(f64);
impl CoreFactor for Cut {
    #[inline(always)]
    fn k(self, c2: f64, l2: f64, _inv_l2: f64) -> (f64, f64) {
        let keep = if c2 > self.0 * l2 { 1.0 } else { 0.0 };
        (keep, c2 + TINY)
    }
}

/// Straight vortex segments A -> B with circulations, structure of arrays.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Segments {
    /// A, x components, m.
    pub ax: Vec<f64>,
    /// A, y.
    pub ay: Vec<f64>,
    /// A, z.
    pub az: Vec<f64>,
    /// B, x.
    pub bx: Vec<f64>,
    /// B, y.
    pub by: Vec<f64>,
    /// B, z.
    pub bz: Vec<f64>,
    /// Circulation, m^2/s (ignored by the matrix forms, which use 1).
    pub gamma: Vec<f64>,
}

impl Segments {
    /// Number of segments.
    pub fn len(&self) -> usize {
        self.ax.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.ax.is_empty()
    }
    /// Append a segment.
    pub fn push(&mut self, a: [f64; 3], b: [f64; 3], gamma: f64) {
        self.ax.push(a[0]);
        self.ay.push(a[1]);
        self.az.push(a[2]);
        self.bx.push(b[0]);
        self.by.push(b[1]);
        self.bz.push(b[2]);
        self.gamma.push(gamma);
    }
    /// Remove all segments, keeping capacity.
    pub fn clear(&mut self) {
        for v in [
            &mut self.ax,
            &mut self.ay,
            &mut self.az,
            &mut self.bx,
            &mut self.by,
            &mut self.bz,
            &mut self.gamma,
        ] {
            v.clear();
        }
    }
}

/// Points (structure of arrays), m.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Points {
    /// x.
    pub x: Vec<f64>,
    /// y.
    pub y: Vec<f64>,
    /// z.
    pub z: Vec<f64>,
}

impl Points {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// Append a point.
    pub fn push(&mut self, p: [f64; 3]) {
        self.x.push(p[0]);
        self.y.push(p[1]);
        self.z.push(p[2]);
    }
    /// Build from an array of points.
    pub fn from_slice(p: &[[f64; 3]]) -> Self {
        let mut out = Points::default();
        for q in p {
            out.push(*q);
        }
        out
    }
}

/// Velocities (structure of arrays), m/s.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Velocities {
    /// u (x component).
    pub u: Vec<f64>,
    /// v (y).
    pub v: Vec<f64>,
    /// w (z).
    pub w: Vec<f64>,
}

impl Velocities {
    /// Zeroed velocities for n points.
    pub fn zeros(n: usize) -> Self {
        Velocities {
            u: vec![0.0; n],
            v: vec![0.0; n],
            w: vec![0.0; n],
        }
    }
    /// Velocity of point i as an array.
    pub fn get(&self, i: usize) -> [f64; 3] {
        [self.u[i], self.v[i], self.w[i]]
    }
}

/// One segment's velocity at a block of points, accumulated (the inner loop).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn seg_block<C: CoreFactor>(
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

/// AVX2 + FMA version of [`seg_block`] for the Vatistas and cut-off cores: the square
/// roots and the division are replaced by a single-precision reciprocal square root
/// refined by three Newton steps (12 -> 24 -> 48 -> full double precision bits), so the
/// loop has no sqrt or div instructions.
#[cfg(target_arch = "x86_64")]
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
    let (r0x, r0y, r0z) = (b[0] - a[0], b[1] - a[1], b[2] - a[2]);
    let l2 = r0x * r0x + r0y * r0y + r0z * r0z;
    let (vat, k4, rc2l2) = match core {
        Core::Vatistas { rc4 } => (true, rc4 * l2 * l2, 0.0),
        Core::CutOff { rc2 } => (false, 0.0, rc2 * l2),
        Core::LambOseen { a: k } => {
            // exp() has no vector form here: the portable loop.
            seg_block(Lamb(k), a, b, scale, px, py, pz, u, v, w);
            return;
        }
    };
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn rsqrt(x: __m256d) -> __m256d {
        let y0 = _mm256_cvtps_pd(_mm_rsqrt_ps(_mm256_cvtpd_ps(x)));
        let hx = _mm256_mul_pd(_mm256_set1_pd(0.5), x);
        let th = _mm256_set1_pd(1.5);
        let y1 = _mm256_mul_pd(y0, _mm256_fnmadd_pd(hx, _mm256_mul_pd(y0, y0), th));
        let y2 = _mm256_mul_pd(y1, _mm256_fnmadd_pd(hx, _mm256_mul_pd(y1, y1), th));
        _mm256_mul_pd(y2, _mm256_fnmadd_pd(hx, _mm256_mul_pd(y2, y2), th))
    }
    let floor = _mm256_set1_pd(1e-30);
    let (ax, ay, az) = (
        _mm256_set1_pd(a[0]),
        _mm256_set1_pd(a[1]),
        _mm256_set1_pd(a[2]),
    );
    let (bx, by, bz) = (
        _mm256_set1_pd(b[0]),
        _mm256_set1_pd(b[1]),
        _mm256_set1_pd(b[2]),
    );
    let (ox, oy, oz) = (
        _mm256_set1_pd(r0x),
        _mm256_set1_pd(r0y),
        _mm256_set1_pd(r0z),
    );
    let vk4 = _mm256_set1_pd(k4);
    let vrc = _mm256_set1_pd(rc2l2);
    let vs = _mm256_set1_pd(scale);
    let mut p = 0;
    while p + 4 <= n {
        // SAFETY: p + 4 <= n and every slice holds at least n elements.
        let (x, y, z) = unsafe {
            (
                _mm256_loadu_pd(px.as_ptr().add(p)),
                _mm256_loadu_pd(py.as_ptr().add(p)),
                _mm256_loadu_pd(pz.as_ptr().add(p)),
            )
        };
        let (r1x, r1y, r1z) = (
            _mm256_sub_pd(x, ax),
            _mm256_sub_pd(y, ay),
            _mm256_sub_pd(z, az),
        );
        let (r2x, r2y, r2z) = (
            _mm256_sub_pd(x, bx),
            _mm256_sub_pd(y, by),
            _mm256_sub_pd(z, bz),
        );
        let cx = _mm256_fmsub_pd(r1y, r2z, _mm256_mul_pd(r1z, r2y));
        let cy = _mm256_fmsub_pd(r1z, r2x, _mm256_mul_pd(r1x, r2z));
        let cz = _mm256_fmsub_pd(r1x, r2y, _mm256_mul_pd(r1y, r2x));
        let c2 = _mm256_fmadd_pd(cx, cx, _mm256_fmadd_pd(cy, cy, _mm256_mul_pd(cz, cz)));
        let q1 = _mm256_fmadd_pd(r1x, r1x, _mm256_fmadd_pd(r1y, r1y, _mm256_mul_pd(r1z, r1z)));
        let q2 = _mm256_fmadd_pd(r2x, r2x, _mm256_fmadd_pd(r2y, r2y, _mm256_mul_pd(r2z, r2z)));
        let y1 = rsqrt(_mm256_max_pd(q1, floor));
        let y2 = rsqrt(_mm256_max_pd(q2, floor));
        let d1 = _mm256_fmadd_pd(ox, r1x, _mm256_fmadd_pd(oy, r1y, _mm256_mul_pd(oz, r1z)));
        let d2 = _mm256_fmadd_pd(ox, r2x, _mm256_fmadd_pd(oy, r2y, _mm256_mul_pd(oz, r2z)));
        let num = _mm256_fmsub_pd(d1, y1, _mm256_mul_pd(d2, y2));
        let kf = if vat {
            rsqrt(_mm256_max_pd(_mm256_fmadd_pd(c2, c2, vk4), floor))
        } else {
            let y3 = rsqrt(_mm256_max_pd(c2, floor));
            let keep = _mm256_cmp_pd::<_CMP_GT_OQ>(c2, vrc);
            _mm256_and_pd(keep, _mm256_mul_pd(y3, y3))
        };
        let f = _mm256_mul_pd(vs, _mm256_mul_pd(num, kf));
        // SAFETY: as for the loads.
        unsafe {
            let pu = u.as_mut_ptr().add(p);
            let pv = v.as_mut_ptr().add(p);
            let pw = w.as_mut_ptr().add(p);
            _mm256_storeu_pd(pu, _mm256_fmadd_pd(f, cx, _mm256_loadu_pd(pu)));
            _mm256_storeu_pd(pv, _mm256_fmadd_pd(f, cy, _mm256_loadu_pd(pv)));
            _mm256_storeu_pd(pw, _mm256_fmadd_pd(f, cz, _mm256_loadu_pd(pw)));
        }
        p += 4;
    }
    if p < n {
        let (tu, tv, tw) = (&mut u[p..n], &mut v[p..n], &mut w[p..n]);
        match core {
            Core::Vatistas { rc4 } => seg_block(
                Vat(rc4),
                a,
                b,
                scale,
                &px[p..n],
                &py[p..n],
                &pz[p..n],
                tu,
                tv,
                tw,
            ),
            Core::CutOff { rc2 } => seg_block(
                Cut(rc2),
                a,
                b,
                scale,
                &px[p..n],
                &py[p..n],
                &pz[p..n],
                tu,
                tv,
                tw,
            ),
            Core::LambOseen { a: k } => seg_block(
                Lamb(k),
                a,
                b,
                scale,
                &px[p..n],
                &py[p..n],
                &pz[p..n],
                tu,
                tv,
                tw,
            ),
        }
    }
}

/// AVX-512 version of [`seg_block_avx2`]: eight lanes, `vrsqrt14pd` (14 bits) refined by
/// two Newton steps (28 -> 56 bits, i.e. full double precision), 32 vector registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
fn seg_block_avx512(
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
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn rsqrt(x: __m512d) -> __m512d {
        let y0 = _mm512_rsqrt14_pd(x);
        let hx = _mm512_mul_pd(_mm512_set1_pd(0.5), x);
        let th = _mm512_set1_pd(1.5);
        let y1 = _mm512_mul_pd(y0, _mm512_fnmadd_pd(hx, _mm512_mul_pd(y0, y0), th));
        _mm512_mul_pd(y1, _mm512_fnmadd_pd(hx, _mm512_mul_pd(y1, y1), th))
    }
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
    while p + 8 <= n {
        // SAFETY: p + 8 <= n and every slice holds at least n elements.
        let (x, y, z) = unsafe {
            (
                _mm512_loadu_pd(px.as_ptr().add(p)),
                _mm512_loadu_pd(py.as_ptr().add(p)),
                _mm512_loadu_pd(pz.as_ptr().add(p)),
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
            _mm512_storeu_pd(pu, _mm512_fmadd_pd(f, cx, _mm512_loadu_pd(pu)));
            _mm512_storeu_pd(pv, _mm512_fmadd_pd(f, cy, _mm512_loadu_pd(pv)));
            _mm512_storeu_pd(pw, _mm512_fmadd_pd(f, cz, _mm512_loadu_pd(pw)));
        }
        p += 8;
    }
    if p < n {
        let (tu, tv, tw) = (&mut u[p..n], &mut v[p..n], &mut w[p..n]);
        match core {
            Core::Vatistas { rc4 } => seg_block(
                Vat(rc4),
                a,
                b,
                scale,
                &px[p..n],
                &py[p..n],
                &pz[p..n],
                tu,
                tv,
                tw,
            ),
            Core::CutOff { rc2 } => seg_block(
                Cut(rc2),
                a,
                b,
                scale,
                &px[p..n],
                &py[p..n],
                &pz[p..n],
                tu,
                tv,
                tw,
            ),
            Core::LambOseen { a: k } => seg_block(
                Lamb(k),
                a,
                b,
                scale,
                &px[p..n],
                &py[p..n],
                &pz[p..n],
                tu,
                tv,
                tw,
            ),
        }
    }
}

/// Vector instruction set chosen at run time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Isa {
    Portable,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

fn isa() -> Isa {
    static ISA: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
    *ISA.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if std::env::var_os("WINGDYN_AERO_NO_AVX512").is_none()
                && std::arch::is_x86_feature_detected!("avx512f")
            {
                return Isa::Avx512;
            }
            if has_avx2() {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    })
}

/// Name of the kernel loop in use: "avx512", "avx2" or "portable" (set the environment
/// variable `WINGDYN_AERO_NO_AVX512` to fall back from AVX-512 to AVX2).
pub fn kernel_isa() -> &'static str {
    match isa() {
        Isa::Portable => "portable",
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => "avx2",
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => "avx512",
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn sum_block_avx512(core: Core, seg: &Segments, px: &[f64], py: &[f64], pz: &[f64], out: Out) {
    let (u, v, w) = out;
    for s in 0..seg.len() {
        let (a, b) = seg_of(seg, s);
        seg_block_avx512(core, a, b, seg.gamma[s] * FOUR_PI_INV, px, py, pz, u, v, w);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn matrix_col_avx512(core: Core, a: [f64; 3], b: [f64; 3], pts: &Points, out: Out) {
    let (u, v, w) = out;
    seg_block_avx512(core, a, b, FOUR_PI_INV, &pts.x, &pts.y, &pts.z, u, v, w);
}

fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// One segment at a block of points, dispatched on the core and the CPU.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn seg_block_portable(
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

type Out<'a> = (&'a mut [f64], &'a mut [f64], &'a mut [f64]);

fn seg_of(seg: &Segments, s: usize) -> ([f64; 3], [f64; 3]) {
    (
        [seg.ax[s], seg.ay[s], seg.az[s]],
        [seg.bx[s], seg.by[s], seg.bz[s]],
    )
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn sum_block_avx2(core: Core, seg: &Segments, px: &[f64], py: &[f64], pz: &[f64], out: Out) {
    let (u, v, w) = out;
    for s in 0..seg.len() {
        let (a, b) = seg_of(seg, s);
        seg_block_avx2(core, a, b, seg.gamma[s] * FOUR_PI_INV, px, py, pz, u, v, w);
    }
}

fn sum_block(core: Core, seg: &Segments, px: &[f64], py: &[f64], pz: &[f64], out: Out) {
    match isa() {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => {
            // SAFETY: the CPU supports AVX-512F (checked by `isa`).
            unsafe { sum_block_avx512(core, seg, px, py, pz, out) };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => {
            // SAFETY: the CPU supports AVX2 and FMA (checked by `isa`).
            unsafe { sum_block_avx2(core, seg, px, py, pz, out) };
            return;
        }
        Isa::Portable => {}
    }
    let (u, v, w) = out;
    for s in 0..seg.len() {
        let (a, b) = seg_of(seg, s);
        seg_block_portable(core, a, b, seg.gamma[s] * FOUR_PI_INV, px, py, pz, u, v, w);
    }
}

fn velocity_sum_core(core: Core, seg: &Segments, pts: &Points, out: &mut Velocities) {
    let n = pts.len();
    let work = n.saturating_mul(seg.len());
    let (u, v, w) = (&mut out.u[..n], &mut out.v[..n], &mut out.w[..n]);
    let run = |k: usize, (u, v, w): Out| {
        let r = k * BLOCK..(k * BLOCK + u.len());
        sum_block(
            core,
            seg,
            &pts.x[r.clone()],
            &pts.y[r.clone()],
            &pts.z[r],
            (u, v, w),
        );
    };
    if work < PAR_THRESHOLD {
        for (k, ((u, v), w)) in u
            .chunks_mut(BLOCK)
            .zip(v.chunks_mut(BLOCK))
            .zip(w.chunks_mut(BLOCK))
            .enumerate()
        {
            run(k, (u, v, w));
        }
    } else {
        u.par_chunks_mut(BLOCK)
            .zip(v.par_chunks_mut(BLOCK))
            .zip(w.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each(|(k, ((u, v), w))| run(k, (u, v, w)));
    }
}

/// Add to `out` the velocity induced at every point by all segments (summed form).
///
/// `out` must hold at least `pts.len()` entries per component; velocities are added.
pub fn velocity_sum(core: Core, seg: &Segments, pts: &Points, out: &mut Velocities) {
    if seg.is_empty() || pts.is_empty() {
        return;
    }
    velocity_sum_core(core, seg, pts, out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn matrix_col_avx2(core: Core, a: [f64; 3], b: [f64; 3], pts: &Points, out: Out) {
    let (u, v, w) = out;
    seg_block_avx2(core, a, b, FOUR_PI_INV, &pts.x, &pts.y, &pts.z, u, v, w);
}

/// Add segment s's unit-strength velocity at every point to `out` (which the caller
/// provides zeroed).
fn matrix_col(core: Core, seg: &Segments, s: usize, pts: &Points, out: Out) {
    let (u, v, w) = out;
    let (a, b) = seg_of(seg, s);
    match isa() {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => {
            // SAFETY: the CPU supports AVX-512F (checked by `isa`).
            unsafe { matrix_col_avx512(core, a, b, pts, (u, v, w)) };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => {
            // SAFETY: the CPU supports AVX2 and FMA (checked by `isa`).
            unsafe { matrix_col_avx2(core, a, b, pts, (u, v, w)) };
            return;
        }
        Isa::Portable => {}
    }
    seg_block_portable(core, a, b, FOUR_PI_INV, &pts.x, &pts.y, &pts.z, u, v, w);
}

fn velocity_matrix_core(core: Core, seg: &Segments, pts: &Points, out: &mut Velocities) {
    let n = pts.len();
    let ns = seg.len();
    let run = |s: usize, o: Out| matrix_col(core, seg, s, pts, o);
    let (u, v, w) = (
        &mut out.u[..n * ns],
        &mut out.v[..n * ns],
        &mut out.w[..n * ns],
    );
    if n * ns < PAR_THRESHOLD {
        for (s, ((u, v), w)) in u
            .chunks_mut(n)
            .zip(v.chunks_mut(n))
            .zip(w.chunks_mut(n))
            .enumerate()
        {
            run(s, (u, v, w));
        }
    } else {
        u.par_chunks_mut(n)
            .zip(v.par_chunks_mut(n))
            .zip(w.par_chunks_mut(n))
            .enumerate()
            .for_each(|(s, ((u, v), w))| run(s, (u, v, w)));
    }
}

/// Velocity of every segment with unit circulation at every point (matrix form).
///
/// Returns segment-major arrays: entry `s * pts.len() + p` is the velocity of segment s
/// at point p (the segments' `gamma` is ignored).
pub fn velocity_matrix(core: Core, seg: &Segments, pts: &Points) -> Velocities {
    let mut out = Velocities::default();
    velocity_matrix_into(core, seg, pts, &mut out);
    out
}

/// [`velocity_matrix`] into a reused buffer (resized and overwritten): avoids the page
/// faults of a fresh allocation when called repeatedly.
pub fn velocity_matrix_into(core: Core, seg: &Segments, pts: &Points, out: &mut Velocities) {
    let len = seg.len() * pts.len();
    for c in [&mut out.u, &mut out.v, &mut out.w] {
        c.clear();
        c.resize(len, 0.0);
    }
    if len == 0 {
        return;
    }
    velocity_matrix_core(core, seg, pts, out);
}

/// Normal component of [`velocity_matrix`]: entry `s * pts.len() + p` is
/// v_s(x_p) . n_p for unit circulation. `normals` are SoA unit vectors per point.
pub fn normal_influence(core: Core, seg: &Segments, pts: &Points, normals: &Points) -> Vec<f64> {
    let n = pts.len();
    let vm = velocity_matrix(core, seg, pts);
    let mut out = vec![0.0; seg.len() * n];
    for (s, o) in out.chunks_mut(n.max(1)).enumerate().take(seg.len()) {
        let b = s * n;
        for p in 0..n {
            o[p] = vm.u[b + p] * normals.x[p]
                + vm.v[b + p] * normals.y[p]
                + vm.w[b + p] * normals.z[p];
        }
    }
    out
}

/// Portable (scalar-vectorizable) kernel for one segment and one point, the reference the
/// AVX2 loop is tested against.
pub fn segment_velocity(core: Core, a: [f64; 3], b: [f64; 3], gamma: f64, p: [f64; 3]) -> [f64; 3] {
    let mut u = [0.0];
    let mut v = [0.0];
    let mut w = [0.0];
    seg_block_portable(
        core,
        a,
        b,
        gamma * FOUR_PI_INV,
        &[p[0]],
        &[p[1]],
        &[p[2]],
        &mut u,
        &mut v,
        &mut w,
    );
    [u[0], v[0], w[0]]
}
