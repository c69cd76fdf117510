//! The far field of a cluster of vortex segments: a Cartesian Taylor (multipole)
//! expansion of its vector potential about the cluster's centre, evaluated at target
//! points.
//!
//! A segment A -> B of circulation Gamma carries the vorticity Gamma dl. Its vector
//! potential psi(x) = Gamma / (4 pi) int dl / |x - y| has as curl the segment's
//! Biot-Savart velocity (open segments included), so for a cluster with centre c
//!
//! ```text
//! 1/|x - y| = sum_k a_k(x - c) (y - c)^k,   a_k = D_y^k (1/|x - y|) / k!  at y = c
//! psi(x)    = 1/(4 pi) sum_k a_k M_k,       M_k = sum Gamma (B - A) int_0^1 (y(s) - c)^k ds
//! u(x)      = curl psi = -1/(4 pi) sum_k g_k x M_k,   g_k,i = (k_i + 1) a_{k + e_i}
//! ```
//!
//! summed over |k| <= p (the order). The Taylor coefficients of 1/r follow the
//! recurrence of Lindsay & Krasny (J. Comput. Phys. 172, 2001, eq. 17), with r = x - c:
//! `|k| |r|^2 a_k = (2|k| - 1) sum_i r_i a_{k - e_i} - (|k| - 1) sum_i a_{k - 2 e_i}`.
//! The moments' line integrals are exact with p / 2 + 1 Gauss-Legendre points, and a
//! parent's moments are its children's shifted by the binomial theorem.
//!
//! The truncation error of one cluster at a point x is of relative size
//! (R / |x - c|)^(p + 1) (R the cluster radius); the core model is left out of the far
//! field, where every segment is many core radii away.

use crate::kernels::{isa, Isa, Out, Segments};

use super::indices::{count_up_to, MultiIndices, MAX_ORDER, SLOTS};

/// Points evaluated together (the inner loops run over them, so they vectorize).
const LANES: usize = 8;

/// -1 / (4 pi): the velocity's prefactor, folded into the moments.
const MINUS_FOUR_PI_INV: f64 = -1.0 / (4.0 * std::f64::consts::PI);

/// Gauss-Legendre nodes and weights on [-1, 1] for 1..=5 points (exact to degree 9).
const GAUSS: [&[(f64, f64)]; 5] = [
    &[(0.0, 2.0)],
    &[
        (-0.577_350_269_189_625_8, 1.0),
        (0.577_350_269_189_625_8, 1.0),
    ],
    &[
        (-0.774_596_669_241_483_4, 5.0 / 9.0),
        (0.0, 8.0 / 9.0),
        (0.774_596_669_241_483_4, 5.0 / 9.0),
    ],
    &[
        (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
        (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    ],
    &[
        (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
        (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
        (0.0, 0.568_888_888_888_888_9),
        (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
        (0.906_179_845_938_664, 0.236_926_885_056_189_1),
    ],
];

/// One term of a linear map between coefficient arrays: out[to] += factor * a[from]
/// (times a third coefficient where the map has one).
#[derive(Debug, Clone, Copy)]
struct Term {
    to: usize,
    from: usize,
    via: usize,
    factor: f64,
}

/// The expansion of one order p: its tables, built once per summation.
#[derive(Debug, Clone)]
pub(super) struct Expansion {
    /// Multi-indices up to p + 1 (the velocity needs a_k one order up).
    mi: MultiIndices,
    /// Moments per cluster: the multi-indices up to p.
    terms: usize,
    /// Recurrence factors ((2n - 1) / n, (n - 1) / n) per multi-index, n = |k|.
    recurrence: Vec<(f64, f64)>,
    /// Gauss-Legendre points s and weights on [0, 1] for the moments.
    gauss: Vec<(f64, f64)>,
    /// Moment shift: out[k] += binomial(k, j) delta^(k - j) M[j] (to k, from j, via k - j).
    shift: Vec<Term>,
    /// (k_i + 1) per moment and axis: the gradient's factors.
    gradient: Vec<[f64; 3]>,
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |b, i| b * (n - i) as f64 / (i + 1) as f64)
}

/// Every j <= k componentwise.
fn below(k: [usize; 3]) -> impl Iterator<Item = [usize; 3]> {
    (0..=k[0]).flat_map(move |x| (0..=k[1]).flat_map(move |y| (0..=k[2]).map(move |z| [x, y, z])))
}

impl Expansion {
    /// Tables of order `order` (clamped to 1 ..= [`MAX_ORDER`]).
    pub(super) fn new(order: usize) -> Self {
        let order = order.clamp(1, MAX_ORDER);
        let mi = MultiIndices::new(order + 1);
        let terms = count_up_to(order);
        let recurrence = mi
            .degree
            .iter()
            .map(|&n| {
                let n = n.max(1) as f64;
                ((2.0 * n - 1.0) / n, (n - 1.0) / n)
            })
            .collect();
        let gauss = GAUSS[order / 2]
            .iter()
            .map(|&(x, w)| (0.5 * (1.0 + x), 0.5 * w))
            .collect();
        let low = &mi.k[..terms];
        let mut shift = Vec::new();
        for (to, &k) in low.iter().enumerate() {
            for j in below(k) {
                let factor = (0..3).map(|i| binomial(k[i], j[i])).product();
                let via = mi.index([k[0] - j[0], k[1] - j[1], k[2] - j[2]]);
                shift.push(Term {
                    to,
                    from: mi.index(j),
                    via,
                    factor,
                });
            }
        }
        let gradient = low.iter().map(|q| q.map(|ki| (ki + 1) as f64)).collect();
        Expansion {
            mi,
            terms,
            recurrence,
            gauss,
            shift,
            gradient,
        }
    }

    /// Coefficients per expansion.
    pub(super) fn terms(&self) -> usize {
        self.terms
    }

    /// Cost of evaluating the expansion at one point in kernel evaluations (about 40
    /// flops each; the recurrence about 10 flops per coefficient, the curl 15 per
    /// moment): clusters of fewer segments are cheaper to sum directly.
    pub(super) fn evaluation_cost(&self) -> usize {
        (10 * self.mi.len() + 15 * self.terms) / 40 + 1
    }

    /// Monomials y^k for the first `out.len()` multi-indices.
    fn monomials(&self, y: [f64; 3], out: &mut [f64]) {
        out[0] = 1.0;
        for m in 1..out.len() {
            let (p, axis) = self.mi.parent[m];
            out[m] = out[p] * y[axis];
        }
    }

    /// Add the moments about `c` of segments `range` of `seg` to `out` (`terms`
    /// entries, scaled by -1 / (4 pi)).
    pub(super) fn add_segment_moments(
        &self,
        seg: &Segments,
        range: std::ops::Range<usize>,
        c: [f64; 3],
        out: &mut [[f64; 3]],
    ) {
        let mut mono = vec![0.0; self.terms];
        for s in range {
            let a = [seg.ax[s], seg.ay[s], seg.az[s]];
            let l = [seg.bx[s] - a[0], seg.by[s] - a[1], seg.bz[s] - a[2]];
            let g = seg.gamma[s] * MINUS_FOUR_PI_INV;
            for &(t, w) in &self.gauss {
                let y = [0, 1, 2].map(|i| a[i] + t * l[i] - c[i]);
                self.monomials(y, &mut mono);
                let gw = g * w;
                for (o, &m) in out.iter_mut().zip(&mono) {
                    for i in 0..3 {
                        o[i] += gw * m * l[i];
                    }
                }
            }
        }
    }

    /// Add a child's moments (about its centre, `delta` = child centre - parent centre)
    /// to the parent's `out`: (y - c_p)^k = sum_j binomial(k, j) (y - c_c)^j delta^(k - j).
    pub(super) fn add_shifted(&self, child: &[[f64; 3]], delta: [f64; 3], out: &mut [[f64; 3]]) {
        let mut mono = vec![0.0; self.terms];
        self.monomials(delta, &mut mono);
        for t in &self.shift {
            let f = t.factor * mono[t.via];
            for i in 0..3 {
                out[t.to][i] += f * child[t.from][i];
            }
        }
    }

    /// Add the velocity of a cluster (moments `moments` about `c`) at the points
    /// `pts` to `out`, with the widest vector instructions the CPU has.
    pub(super) fn add_velocity(
        &self,
        scratch: &mut Scratch,
        moments: &[[f64; 3]],
        c: [f64; 3],
        pts: Targets,
        out: Out,
    ) {
        match isa() {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                // SAFETY: the CPU supports AVX-512F (checked by `isa`).
                unsafe { velocity_avx512(self, scratch, moments, c, pts, out) }
            }
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => {
                // SAFETY: the CPU supports AVX2 and FMA (checked by `isa`).
                unsafe { velocity_avx2(self, scratch, moments, c, pts, out) }
            }
            Isa::Portable => velocity(self, scratch, moments, c, pts, out),
        }
    }
}

/// Working rows of the 1/r coefficients, [`LANES`] points each (allocated once per
/// batch; the last row stays zero).
pub(super) struct Scratch(Box<[[f64; LANES]; SLOTS]>);

impl Scratch {
    pub(super) fn new() -> Self {
        Scratch(Box::new([[0.0; LANES]; SLOTS]))
    }
}

/// Target points as x, y, z slices.
pub(super) type Targets<'a> = (&'a [f64], &'a [f64], &'a [f64]);

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn velocity_avx2(
    e: &Expansion,
    scratch: &mut Scratch,
    moments: &[[f64; 3]],
    c: [f64; 3],
    pts: Targets,
    out: Out,
) {
    velocity(e, scratch, moments, c, pts, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn velocity_avx512(
    e: &Expansion,
    scratch: &mut Scratch,
    moments: &[[f64; 3]],
    c: [f64; 3],
    pts: Targets,
    out: Out,
) {
    velocity(e, scratch, moments, c, pts, out)
}

/// The expansion's velocity at the points (see [`Expansion::add_velocity`]): the 1/r
/// coefficients by the recurrence, then the curl of the potential, [`LANES`] points
/// at a time.
#[inline(always)]
fn velocity(
    e: &Expansion,
    scratch: &mut Scratch,
    moments: &[[f64; 3]],
    c: [f64; 3],
    pts: Targets,
    out: Out,
) {
    let (px, py, pz) = pts;
    let (u, v, w) = out;
    let n = px.len();
    let coefficients = e.mi.len();
    let a = &mut scratch.0;
    for start in (0..n).step_by(LANES) {
        let len = (n - start).min(LANES);
        // Unused lanes get a harmless unit distance.
        let (mut dx, mut dy, mut dz) = ([1.0; LANES], [0.0; LANES], [0.0; LANES]);
        for l in 0..len {
            dx[l] = px[start + l] - c[0];
            dy[l] = py[start + l] - c[1];
            dz[l] = pz[start + l] - c[2];
        }
        let mut inv_r2 = [0.0; LANES];
        for l in 0..LANES {
            inv_r2[l] = 1.0 / (dx[l] * dx[l] + dy[l] * dy[l] + dz[l] * dz[l]);
            a[0][l] = inv_r2[l].sqrt();
        }
        for m in 1..coefficients {
            let (c1, c2) = e.recurrence[m];
            let [i1, j1, k1] = e.mi.minus1[m];
            let [i2, j2, k2] = e.mi.minus2[m];
            let (x1, y1, z1) = (&a[i1], &a[j1], &a[k1]);
            let (x2, y2, z2) = (&a[i2], &a[j2], &a[k2]);
            let mut t = [0.0; LANES];
            for l in 0..LANES {
                let first = dx[l] * x1[l] + dy[l] * y1[l] + dz[l] * z1[l];
                let second = x2[l] + y2[l] + z2[l];
                t[l] = (c1 * first - c2 * second) * inv_r2[l];
            }
            a[m] = t;
        }
        let (mut su, mut sv, mut sw) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
        for m in 0..e.terms {
            let [ix, iy, iz] = e.mi.plus[m];
            let [fx, fy, fz] = e.gradient[m];
            let [mx, my, mz] = moments[m];
            let (ax, ay, az) = (&a[ix], &a[iy], &a[iz]);
            for l in 0..LANES {
                let gx = fx * ax[l];
                let gy = fy * ay[l];
                let gz = fz * az[l];
                su[l] += gy * mz - gz * my;
                sv[l] += gz * mx - gx * mz;
                sw[l] += gx * my - gy * mx;
            }
        }
        for l in 0..len {
            u[start + l] += su[l];
            v[start + l] += sv[l];
            w[start + l] += sw[l];
        }
    }
}
