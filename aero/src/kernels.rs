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
const TINY: f64 = 1e-300;
/// Points per block of the summed kernel (outputs stay in L1).
const BLOCK: usize = 256;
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
    fn k(self, c2: f64, l2: f64) -> f64;
}

#[derive(Clone, Copy)]
struct Vat(f64);
impl CoreFactor for Vat {
    #[inline(always)]
    fn k(self, c2: f64, l2: f64) -> f64 {
        1.0 / (c2 * c2 + self.0 * l2 * l2 + TINY).sqrt()
    }
}
#[derive(Clone, Copy)]
struct Lamb(f64);
impl CoreFactor for Lamb {
    #[inline(always)]
    fn k(self, c2: f64, l2: f64) -> f64 {
        let h2 = c2 / (l2 + TINY);
        (1.0 - (-self.0 * h2).exp()) / (c2 + TINY)
    }
}
#[derive(Clone, Copy)]
struct Cut(f64);
impl CoreFactor for Cut {
    #[inline(always)]
    fn k(self, c2: f64, l2: f64) -> f64 {
        let keep = if c2 > self.0 * l2 { 1.0 } else { 0.0 };
        keep / (c2 + TINY)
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
    let n = px.len().min(py.len()).min(pz.len()).min(u.len()).min(v.len()).min(w.len());
    let (px, py, pz) = (&px[..n], &py[..n], &pz[..n]);
    let (u, v, w) = (&mut u[..n], &mut v[..n], &mut w[..n]);
    for p in 0..n {
        let (r1x, r1y, r1z) = (px[p] - a[0], py[p] - a[1], pz[p] - a[2]);
        let (r2x, r2y, r2z) = (px[p] - b[0], py[p] - b[1], pz[p] - b[2]);
        let cx = r1y * r2z - r1z * r2y;
        let cy = r1z * r2x - r1x * r2z;
        let cz = r1x * r2y - r1y * r2x;
        let c2 = cx * cx + cy * cy + cz * cz;
        let n1 = 1.0 / (r1x * r1x + r1y * r1y + r1z * r1z + TINY).sqrt();
        let n2 = 1.0 / (r2x * r2x + r2y * r2y + r2z * r2z + TINY).sqrt();
        let dot = (r0x * r1x + r0y * r1y + r0z * r1z) * n1 - (r0x * r2x + r0y * r2y + r0z * r2z) * n2;
        let f = scale * dot * core.k(c2, l2);
        u[p] += f * cx;
        v[p] += f * cy;
        w[p] += f * cz;
    }
}

#[inline(always)]
fn sum_block_generic<C: CoreFactor>(
    core: C,
    seg: &Segments,
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    out: (&mut [f64], &mut [f64], &mut [f64]),
) {
    let (u, v, w) = out;
    for s in 0..seg.len() {
        let g = seg.gamma[s];
        seg_block(
            core,
            [seg.ax[s], seg.ay[s], seg.az[s]],
            [seg.bx[s], seg.by[s], seg.bz[s]],
            g * FOUR_PI_INV,
            px,
            py,
            pz,
            u,
            v,
            w,
        );
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn sum_block_avx2<C: CoreFactor>(
    core: C,
    seg: &Segments,
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    out: (&mut [f64], &mut [f64], &mut [f64]),
) {
    sum_block_generic(core, seg, px, py, pz, out)
}

fn sum_block<C: CoreFactor>(
    core: C,
    seg: &Segments,
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    out: (&mut [f64], &mut [f64], &mut [f64]),
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            unsafe { sum_block_avx2(core, seg, px, py, pz, out) };
            return;
        }
    }
    sum_block_generic(core, seg, px, py, pz, out)
}

fn velocity_sum_core<C: CoreFactor>(core: C, seg: &Segments, pts: &Points, out: &mut Velocities) {
    let n = pts.len();
    let work = n.saturating_mul(seg.len());
    let (u, v, w) = (&mut out.u[..n], &mut out.v[..n], &mut out.w[..n]);
    if work < PAR_THRESHOLD {
        for (k, ((u, v), w)) in u
            .chunks_mut(BLOCK)
            .zip(v.chunks_mut(BLOCK))
            .zip(w.chunks_mut(BLOCK))
            .enumerate()
        {
            let r = k * BLOCK..(k * BLOCK + u.len());
            sum_block(core, seg, &pts.x[r.clone()], &pts.y[r.clone()], &pts.z[r], (u, v, w));
        }
    } else {
        u.par_chunks_mut(BLOCK)
            .zip(v.par_chunks_mut(BLOCK))
            .zip(w.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each(|(k, ((u, v), w))| {
                let r = k * BLOCK..(k * BLOCK + u.len());
                sum_block(core, seg, &pts.x[r.clone()], &pts.y[r.clone()], &pts.z[r], (u, v, w));
            });
    }
}

/// Add to `out` the velocity induced at every point by all segments (summed form).
///
/// `out` must hold at least `pts.len()` entries per component; velocities are added.
pub fn velocity_sum(core: Core, seg: &Segments, pts: &Points, out: &mut Velocities) {
    if seg.is_empty() || pts.is_empty() {
        return;
    }
    match core {
        Core::Vatistas { rc4 } => velocity_sum_core(Vat(rc4), seg, pts, out),
        Core::LambOseen { a } => velocity_sum_core(Lamb(a), seg, pts, out),
        Core::CutOff { rc2 } => velocity_sum_core(Cut(rc2), seg, pts, out),
    }
}

#[inline(always)]
fn matrix_col_generic<C: CoreFactor>(
    core: C,
    seg: &Segments,
    s: usize,
    pts: &Points,
    out: (&mut [f64], &mut [f64], &mut [f64]),
) {
    let (u, v, w) = out;
    u.fill(0.0);
    v.fill(0.0);
    w.fill(0.0);
    seg_block(
        core,
        [seg.ax[s], seg.ay[s], seg.az[s]],
        [seg.bx[s], seg.by[s], seg.bz[s]],
        FOUR_PI_INV,
        &pts.x,
        &pts.y,
        &pts.z,
        u,
        v,
        w,
    );
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn matrix_col_avx2<C: CoreFactor>(
    core: C,
    seg: &Segments,
    s: usize,
    pts: &Points,
    out: (&mut [f64], &mut [f64], &mut [f64]),
) {
    matrix_col_generic(core, seg, s, pts, out)
}

fn matrix_col<C: CoreFactor>(
    core: C,
    seg: &Segments,
    s: usize,
    pts: &Points,
    out: (&mut [f64], &mut [f64], &mut [f64]),
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            unsafe { matrix_col_avx2(core, seg, s, pts, out) };
            return;
        }
    }
    matrix_col_generic(core, seg, s, pts, out)
}

fn velocity_matrix_core<C: CoreFactor>(core: C, seg: &Segments, pts: &Points, out: &mut Velocities) {
    let n = pts.len();
    let ns = seg.len();
    let run = |s: usize, (u, v, w): (&mut [f64], &mut [f64], &mut [f64])| {
        matrix_col(core, seg, s, pts, (u, v, w));
    };
    let (u, v, w) = (&mut out.u[..n * ns], &mut out.v[..n * ns], &mut out.w[..n * ns]);
    if n * ns < PAR_THRESHOLD {
        for (s, ((u, v), w)) in u.chunks_mut(n).zip(v.chunks_mut(n)).zip(w.chunks_mut(n)).enumerate() {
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
    let mut out = Velocities::zeros(seg.len() * pts.len());
    if seg.is_empty() || pts.is_empty() {
        return out;
    }
    match core {
        Core::Vatistas { rc4 } => velocity_matrix_core(Vat(rc4), seg, pts, &mut out),
        Core::LambOseen { a } => velocity_matrix_core(Lamb(a), seg, pts, &mut out),
        Core::CutOff { rc2 } => velocity_matrix_core(Cut(rc2), seg, pts, &mut out),
    }
    out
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
            o[p] = vm.u[b + p] * normals.x[p] + vm.v[b + p] * normals.y[p] + vm.w[b + p] * normals.z[p];
        }
    }
    out
}

/// Scalar reference kernel for one segment and one point (used in tests).
pub fn segment_velocity(core: Core, a: [f64; 3], b: [f64; 3], gamma: f64, p: [f64; 3]) -> [f64; 3] {
    let mut u = [0.0];
    let mut v = [0.0];
    let mut w = [0.0];
    let args = (&[p[0]][..], &[p[1]][..], &[p[2]][..]);
    match core {
        Core::Vatistas { rc4 } => {
            seg_block(Vat(rc4), a, b, gamma * FOUR_PI_INV, args.0, args.1, args.2, &mut u, &mut v, &mut w)
        }
        Core::LambOseen { a: k } => {
            seg_block(Lamb(k), a, b, gamma * FOUR_PI_INV, args.0, args.1, args.2, &mut u, &mut v, &mut w)
        }
        Core::CutOff { rc2 } => {
            seg_block(Cut(rc2), a, b, gamma * FOUR_PI_INV, args.0, args.1, args.2, &mut u, &mut v, &mut w)
        }
    }
    [u[0], v[0], w[0]]
}
