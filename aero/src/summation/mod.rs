//! Induced velocities of many vortex segments at many points: the direct sum of the
//! kernels, or a treecode whose far field is a Cartesian Taylor expansion of the
//! segments' vector potential, with a stated error.
//!
//! The treecode (`tree`) groups the segments into a binary cluster tree and the target
//! points into batches; where every point of a batch sees a cluster under the opening
//! ratio theta (R_cluster < theta (d - R_batch), d the distance of the centres), the
//! cluster's multipole expansion of order p is evaluated at the batch's points
//! (`expansion`, multi-index tables in `indices`); elsewhere the segments are summed
//! exactly (core included). Its cost grows as N log N instead of N^2.
//!
//! [`Summation::tree`] picks (theta, p) for a tolerance: the relative 2-norm error of
//! the induced velocities against the direct sum. The pairs are calibrated on free
//! wakes and on random segment sets (tests/summation.rs checks every tolerance).

mod expansion;
mod indices;
mod tree;

use std::cell::Cell;

#[cfg(doc)]
use crate::config::SummationConfig;
use crate::kernels::{
    velocity_sum as direct_sum, velocity_sum_near, Core, Points, Segments, Velocities,
};

pub use indices::MAX_ORDER;

/// Parameters of the treecode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TreeParams {
    /// Opening ratio: a cluster is expanded at a batch when
    /// R_cluster < theta (distance - R_batch). In (0, 1).
    pub theta: f64,
    /// Expansion order p, 1 ..= [`MAX_ORDER`].
    pub order: usize,
}

/// How induced velocities are summed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Summation {
    /// Every segment at every point.
    Direct,
    /// The treecode (direct where the problem is too small to gain).
    Tree(TreeParams),
}

/// Tolerances [`Summation::tree`] accepts, and the (theta, order) each maps to.
/// Calibrated: the error measured on the sets of tests/summation.rs stays below the
/// tolerance for every entry.
const TOLERANCE_TABLE: [(f64, f64, usize); 5] = [
    (1e-2, 0.6, 2),
    (1e-3, 0.5, 3),
    (1e-4, 0.4, 4),
    (1e-5, 0.3, 5),
    (1e-6, 0.25, 6),
];

/// Below this many segment-point pairs, or this few segments, the direct sum is used:
/// the tree cannot gain there.
const DIRECT_BELOW_PAIRS: usize = 1 << 21;
const DIRECT_BELOW_SEGMENTS: usize = 256;

impl Summation {
    /// The treecode for a relative error `tolerance` in
    /// [`SummationConfig::TOLERANCE_RANGE`] (values between table entries take the
    /// tighter entry; the configuration's validation checks the range).
    pub fn tree(tolerance: f64) -> Self {
        let (_, theta, order) = TOLERANCE_TABLE
            .iter()
            .copied()
            .find(|&(t, _, _)| tolerance >= t * (1.0 - 1e-12))
            .unwrap_or(TOLERANCE_TABLE[TOLERANCE_TABLE.len() - 1]);
        Summation::Tree(TreeParams { theta, order })
    }
}

thread_local! {
    /// Point-cluster expansion evaluations made on this thread.
    static EXPANSIONS: Cell<u64> = const { Cell::new(0) };
}

fn add_expansion_evaluations(n: u64) {
    EXPANSIONS.with(|c| c.set(c.get() + n));
}

/// Point-cluster expansion evaluations made by calls from this thread so far (the
/// treecode's far field; its near field counts as kernel evaluations).
pub fn expansion_evaluations() -> u64 {
    EXPANSIONS.with(Cell::get)
}

/// Add to `out` the velocity induced at every point by all segments, summed as
/// `summation` says. `out` holds at least `pts.len()` entries per component.
pub fn velocity_sum(
    summation: Summation,
    core: Core,
    seg: &Segments,
    pts: &Points,
    out: &mut Velocities,
) {
    velocity_sum_mirrored(summation, core, seg, pts, 1, out)
}

/// [`velocity_sum`] at points that are `copies` mirror images of n points (copy k of
/// point i at k n + i, as [`crate::lattice::Mirrors::extend_points`] lays them out):
/// the treecode then treats a point and its images alike, so that the velocity normal
/// to a mirror plane vanishes on it as it does for the direct sum.
pub fn velocity_sum_mirrored(
    summation: Summation,
    core: Core,
    seg: &Segments,
    pts: &Points,
    copies: usize,
    out: &mut Velocities,
) {
    match summation {
        Summation::Tree(params)
            if seg.len() >= DIRECT_BELOW_SEGMENTS
                && seg.len().saturating_mul(pts.len()) >= DIRECT_BELOW_PAIRS =>
        {
            let expansion = expansion::Expansion::new(params.order);
            tree::SegmentTree::new(core, params, &expansion, seg).velocity(pts, copies, out);
        }
        // Too small to gain from the tree: summed directly, to the tree's precision.
        Summation::Tree(_) => velocity_sum_near(core, seg, pts, out),
        Summation::Direct => direct_sum(core, seg, pts, out),
    }
}
