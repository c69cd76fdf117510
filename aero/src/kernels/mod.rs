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
//! - cut-off: K = \[h > r_c\] / |c|^2 (a select, no branch).
//!
//! Two forms: [`velocity_sum`] (velocity at many points from many segments, summed)
//! and [`velocity_matrix`] / [`normal_influence`] (one column per segment, unit
//! circulation, for influence matrices). Points are the inner loop so the compiler
//! vectorizes across points; the work is split over points (or segments) with rayon.
//! On x86-64 an AVX2 copy of each loop is selected at run time.
//!
//! Layout: `soa` (the structure-of-arrays [`Segments`], [`Points`], [`Velocities`]),
//! `cores` (the [`Core`] models and their factors K), `portable` (the scalar loop),
//! `x86` (the AVX2 and AVX-512 loops), `isa` (the run-time choice, [`kernel_isa`]);
//! this file holds the public entry points and their blocking over points or segments.

mod cores;
mod isa;
mod portable;
mod soa;
#[cfg(target_arch = "x86_64")]
mod x86;

use std::ops::Range;

use rayon::prelude::*;

pub use cores::Core;
pub use isa::kernel_isa;
pub use soa::{Points, Segments, Velocities};

pub(crate) use isa::{isa, Isa};
use portable::{seg_block_portable, FOUR_PI_INV};
use soa::seg_of;
pub(crate) use soa::Out;

/// Points per block of the summed kernel (outputs stay in L1).
const BLOCK: usize = 128;
/// Below this many segment-point pairs the kernels run on the calling thread.
const PAR_THRESHOLD: usize = 1 << 15;

/// [`sum_block_to`] for a treecode's near field, whose error bound is at least 1e-6:
/// the AVX-512 loop refines its reciprocal square roots once instead of twice (a
/// relative error of about 2e-8 per evaluation), saving 9 of its 60-odd vector
/// operations; the AVX2 and portable loops are the same at both precisions.
pub(crate) fn sum_block_near(
    core: Core,
    seg: &Segments,
    range: Range<usize>,
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    out: Out,
) {
    sum_block_to::<false>(core, seg, range, px, py, pz, out)
}

/// Add the velocity of segments `range` of `seg` at the points (px, py, pz) to `out`
/// (the summed kernel on one block, to double precision where `FULL`; no counting).
fn sum_block_to<const FULL: bool>(
    core: Core,
    seg: &Segments,
    range: Range<usize>,
    px: &[f64],
    py: &[f64],
    pz: &[f64],
    out: Out,
) {
    match isa() {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => {
            // SAFETY: the CPU supports AVX-512F (checked by `isa`).
            unsafe { x86::sum_block_avx512::<FULL>(core, seg, range, px, py, pz, out) };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => {
            // SAFETY: the CPU supports AVX2 and FMA (checked by `isa`).
            unsafe { x86::sum_block_avx2(core, seg, range, px, py, pz, out) };
            return;
        }
        Isa::Portable => {}
    }
    let (u, v, w) = out;
    for s in range {
        let (a, b) = seg_of(seg, s);
        seg_block_portable(core, a, b, seg.gamma[s] * FOUR_PI_INV, px, py, pz, u, v, w);
    }
}

fn velocity_sum_core<const FULL: bool>(
    core: Core,
    seg: &Segments,
    pts: &Points,
    out: &mut Velocities,
) {
    let n = pts.len();
    let work = n.saturating_mul(seg.len());
    let (u, v, w) = (&mut out.u[..n], &mut out.v[..n], &mut out.w[..n]);
    let run = |k: usize, (u, v, w): Out| {
        let r = k * BLOCK..(k * BLOCK + u.len());
        sum_block_to::<FULL>(
            core,
            seg,
            0..seg.len(),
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

thread_local! {
    /// Segment-point kernel evaluations made on this thread (each entry point adds
    /// segments x points before it fans out to rayon's workers).
    static EVALUATIONS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

fn count(seg: &Segments, pts: &Points) {
    add_evaluations((seg.len() * pts.len()) as u64);
}

/// Count `n` segment-point kernel evaluations on this thread (for the callers that
/// run [`sum_block_near`] themselves).
pub(crate) fn add_evaluations(n: u64) {
    EVALUATIONS.with(|c| c.set(c.get() + n));
}

/// Segment-point kernel evaluations made by calls from this thread so far: the cost
/// measure of the UVLM (its solver takes differences around its steps).
pub fn evaluations() -> u64 {
    EVALUATIONS.with(std::cell::Cell::get)
}

/// Add to `out` the velocity induced at every point by all segments (summed form).
///
/// `out` must hold at least `pts.len()` entries per component; velocities are added.
pub fn velocity_sum(core: Core, seg: &Segments, pts: &Points, out: &mut Velocities) {
    if seg.is_empty() || pts.is_empty() {
        return;
    }
    count(seg, pts);
    velocity_sum_core::<true>(core, seg, pts, out);
}

/// [`velocity_sum`] with the precision of a treecode's near field
/// ([`sum_block_near`]): for the sums a treecode leaves direct because they are too
/// small to gain from it.
pub(crate) fn velocity_sum_near(core: Core, seg: &Segments, pts: &Points, out: &mut Velocities) {
    if seg.is_empty() || pts.is_empty() {
        return;
    }
    count(seg, pts);
    velocity_sum_core::<false>(core, seg, pts, out);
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
            unsafe { x86::matrix_col_avx512(core, a, b, pts, (u, v, w)) };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => {
            // SAFETY: the CPU supports AVX2 and FMA (checked by `isa`).
            unsafe { x86::matrix_col_avx2(core, a, b, pts, (u, v, w)) };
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
    count(seg, pts);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The near-field loop against the double-precision one on a cloud of segments
    /// and points (some on or beside the segments, 77 points for a masked last
    /// group): one Newton step on `vrsqrt14pd`'s 14 bits leaves 6e-9 per root, three
    /// roots per evaluation; bound 1e-7 of the largest velocity (measured on an
    /// AVX-512 machine: 4.2e-9 of 4.1, i.e. 1.0e-9; elsewhere the two loops are the
    /// same and agree exactly).
    #[test]
    fn near_field_loop_is_within_its_precision_of_the_full_one() {
        let mut seg = Segments::default();
        for k in 0..40 {
            let f = k as f64;
            seg.push(
                [0.1 * f, (0.7 * f).sin(), 0.2 * (0.3 * f).cos()],
                [0.1 * f + 0.3, (0.7 * f).sin() + 0.25, 0.1],
                (0.37 * f).cos(),
            );
        }
        let (mut px, mut py, mut pz) = (vec![], vec![], vec![]);
        for k in 0..77 {
            let f = k as f64;
            px.push(0.05 * f);
            py.push((0.013 * f).cos());
            pz.push(0.3 * (0.11 * f).sin());
        }
        px[0] = seg.ax[0];
        py[0] = seg.ay[0];
        pz[0] = seg.az[0];
        let n = px.len();
        let core = Core::Vatistas { rc4: 1e-8 };
        let (mut full, mut near) = (Velocities::zeros(n), Velocities::zeros(n));
        let all = 0..seg.len();
        sum_block_to::<true>(
            core,
            &seg,
            all.clone(),
            &px,
            &py,
            &pz,
            (&mut full.u, &mut full.v, &mut full.w),
        );
        sum_block_near(
            core,
            &seg,
            all,
            &px,
            &py,
            &pz,
            (&mut near.u, &mut near.v, &mut near.w),
        );
        let largest = full
            .u
            .iter()
            .chain(&full.v)
            .chain(&full.w)
            .fold(0.0f64, |a, x| a.max(x.abs()));
        let worst = (0..n)
            .map(|i| {
                (full.u[i] - near.u[i])
                    .abs()
                    .max((full.v[i] - near.v[i]).abs())
                    .max((full.w[i] - near.w[i]).abs())
            })
            .fold(0.0f64, f64::max);
        println!(
            "near-field loop: largest difference {:.2e} of {largest:.2e}",
            worst
        );
        assert!(
            worst.is_finite() && worst <= 1e-7 * largest,
            "{worst:e} of {largest:e}"
        );
    }
}
