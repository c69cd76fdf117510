//! The treecode: a binary cluster tree over the segments (median splits along the
//! longest side), target points grouped into batches the same way, and for every
//! batch a walk down the tree that takes a cluster's expansion where the cluster and
//! the batch are well separated and the exact kernel (with its core) elsewhere.

use rayon::prelude::*;

use crate::kernels::{add_evaluations, sum_block_near, Core, Points, Segments, Velocities};

use super::expansion::{Expansion, Scratch};
use super::{add_expansion_evaluations, TreeParams};

/// Segments per leaf cluster.
const LEAF: usize = 32;
/// Target points per batch.
const BATCH: usize = 64;
/// Below this many batch x segment pairs the batches run on the calling thread.
const PAR_THRESHOLD: usize = 1 << 16;

/// A cluster of segments `start..end` (in tree order).
#[derive(Debug, Clone)]
struct Cluster {
    centre: [f64; 3],
    /// Radius of the ball about `centre` holding every segment end point.
    radius: f64,
    start: usize,
    end: usize,
    children: Option<[usize; 2]>,
}

/// A batch of target points `start..end` (in batch order).
#[derive(Debug, Clone)]
struct Batch {
    centre: [f64; 3],
    radius: f64,
    start: usize,
    end: usize,
}

/// Bounding-box centre of the points `at(i)`, i in `ids`.
fn box_centre<F: Fn(usize) -> [f64; 3]>(ids: &[usize], at: F) -> [f64; 3] {
    let (lo, hi) = bounds(ids, at);
    [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]))
}

fn bounds<F: Fn(usize) -> [f64; 3]>(ids: &[usize], at: F) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &i in ids {
        let p = at(i);
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// Split `ids` at the median of `key` along the longest side of their bounding box.
fn split_median<F: Fn(usize) -> [f64; 3]>(ids: &mut [usize], key: F) {
    let (lo, hi) = bounds(ids, &key);
    let ext = [0, 1, 2].map(|k| hi[k] - lo[k]);
    let axis = (0..3)
        .max_by(|&a, &b| ext[a].total_cmp(&ext[b]))
        .unwrap_or(0);
    let mid = ids.len() / 2;
    ids.select_nth_unstable_by(mid, |&a, &b| key(a)[axis].total_cmp(&key(b)[axis]));
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The cluster tree of a segment set, with every cluster's moments.
pub(super) struct SegmentTree<'a> {
    core: Core,
    params: TreeParams,
    expansion: &'a Expansion,
    /// The segments in tree order (every cluster a contiguous range).
    segs: Segments,
    clusters: Vec<Cluster>,
    /// Moments of cluster n at `n * terms ..`.
    moments: Vec<[f64; 3]>,
}

impl<'a> SegmentTree<'a> {
    /// Build the tree of `seg` and its moments.
    pub(super) fn new(
        core: Core,
        params: TreeParams,
        expansion: &'a Expansion,
        seg: &Segments,
    ) -> Self {
        let mids: Vec<[f64; 3]> = (0..seg.len())
            .map(|i| {
                [
                    0.5 * (seg.ax[i] + seg.bx[i]),
                    0.5 * (seg.ay[i] + seg.by[i]),
                    0.5 * (seg.az[i] + seg.bz[i]),
                ]
            })
            .collect();
        let mid = |i: usize| mids[i];
        let mut order: Vec<usize> = (0..seg.len()).collect();
        let mut clusters = Vec::with_capacity(2 * seg.len() / LEAF + 1);
        // Pre-order: a parent is pushed before its children.
        let mut todo = vec![(0usize, seg.len(), usize::MAX, 0usize)];
        while let Some((start, end, parent, side)) = todo.pop() {
            let me = clusters.len();
            clusters.push(Cluster {
                centre: [0.0; 3],
                radius: 0.0,
                start,
                end,
                children: None,
            });
            if parent != usize::MAX {
                let p: &mut Cluster = &mut clusters[parent];
                let mut ch = p.children.unwrap_or([0, 0]);
                ch[side] = me;
                p.children = Some(ch);
            }
            if end - start > LEAF {
                split_median(&mut order[start..end], mid);
                let m = start + (end - start) / 2;
                todo.push((m, end, me, 1));
                todo.push((start, m, me, 0));
            }
        }
        let mut segs = Segments::default();
        for &i in &order {
            segs.push(
                [seg.ax[i], seg.ay[i], seg.az[i]],
                [seg.bx[i], seg.by[i], seg.bz[i]],
                seg.gamma[i],
            );
        }
        let ends = |i: usize| -> [[f64; 3]; 2] {
            [
                [segs.ax[i], segs.ay[i], segs.az[i]],
                [segs.bx[i], segs.by[i], segs.bz[i]],
            ]
        };
        // Centres and radii, then the leaves' moments: independent per cluster.
        clusters.par_iter_mut().for_each(|c| {
            let ids = &order[c.start..c.end];
            c.centre = box_centre(ids, mid);
            c.radius = (c.start..c.end)
                .flat_map(ends)
                .map(|p| distance(p, c.centre))
                .fold(0.0, f64::max);
        });
        let terms = expansion.terms();
        let mut moments = vec![[0.0; 3]; clusters.len() * terms];
        moments
            .par_chunks_mut(terms)
            .zip(clusters.par_iter())
            .filter(|(_, c)| c.children.is_none())
            .for_each(|(own, c)| {
                expansion.add_segment_moments(&segs, c.start..c.end, c.centre, own)
            });
        // Parents from their children's moments: children come after their parent, so
        // walking backwards finds them ready.
        for n in (0..clusters.len()).rev() {
            let c = &clusters[n];
            let (own, after) = moments[n * terms..].split_at_mut(terms);
            for k in c.children.into_iter().flatten() {
                // Children have larger indices: their moments lie in `after`.
                let off = (k - n - 1) * terms;
                let cc = clusters[k].centre;
                let delta = [0, 1, 2].map(|i| cc[i] - c.centre[i]);
                expansion.add_shifted(&after[off..off + terms], delta, own);
            }
        }
        SegmentTree {
            core,
            params,
            expansion,
            segs,
            clusters,
            moments,
        }
    }

    /// Velocity at the batch's points into `out` (zeroed by the caller): clusters
    /// seen from every point of the batch under the opening ratio theta,
    /// R_cluster < theta (d - R_batch), by their expansion; the others directly.
    /// Returns (direct pairs, expansion evaluations).
    fn batch_velocity(&self, b: &Batch, pts: &Points, out: &mut Velocities) -> (u64, u64) {
        let r = b.start..b.end;
        let (px, py, pz) = (&pts.x[r.clone()], &pts.y[r.clone()], &pts.z[r]);
        let n = px.len();
        let terms = self.expansion.terms();
        let cost = self.expansion.evaluation_cost();
        let (mut direct, mut far) = (0u64, 0u64);
        let mut scratch = Scratch::new();
        let mut stack = vec![0usize];
        while let Some(k) = stack.pop() {
            let c = &self.clusters[k];
            let count = c.end - c.start;
            let d = distance(c.centre, b.centre);
            let separated = c.radius < self.params.theta * (d - b.radius);
            let out3 = (&mut out.u[..], &mut out.v[..], &mut out.w[..]);
            if separated && count >= cost {
                let m = &self.moments[k * terms..(k + 1) * terms];
                self.expansion
                    .add_velocity(&mut scratch, m, c.centre, (px, py, pz), out3);
                far += n as u64;
            } else if let (false, Some([c0, c1])) = (separated, c.children) {
                stack.push(c1);
                stack.push(c0);
            } else {
                sum_block_near(self.core, &self.segs, c.start..c.end, px, py, pz, out3);
                direct += (n * count) as u64;
            }
        }
        (direct, far)
    }

    /// Add the velocity induced at `pts` by the tree's segments to `out`;
    /// `pts` holds `copies` mirror images of n points (copy k of point i at k n + i).
    pub(super) fn velocity(&self, pts: &Points, copies: usize, out: &mut Velocities) {
        let (order, batches) = batches(pts, copies);
        let sorted = Points {
            x: order.iter().map(|&i| pts.x[i]).collect(),
            y: order.iter().map(|&i| pts.y[i]).collect(),
            z: order.iter().map(|&i| pts.z[i]).collect(),
        };
        let run = |b: &Batch| {
            let mut v = Velocities::zeros(b.end - b.start);
            let counts = self.batch_velocity(b, &sorted, &mut v);
            (v, counts)
        };
        let results: Vec<(Velocities, (u64, u64))> =
            if pts.len().saturating_mul(self.segs.len()) / BATCH < PAR_THRESHOLD {
                batches.iter().map(run).collect()
            } else {
                batches.par_iter().map(run).collect()
            };
        let (mut direct, mut far) = (0, 0);
        for (b, (v, (d, f))) in batches.iter().zip(results) {
            for (q, &i) in order[b.start..b.end].iter().enumerate() {
                out.u[i] += v.u[q];
                out.v[i] += v.v[q];
                out.w[i] += v.w[q];
            }
            direct += d;
            far += f;
        }
        add_evaluations(direct);
        add_expansion_evaluations(far);
    }
}

/// Target points grouped into batches of about [`BATCH`] by median splits of the
/// first `pts.len() / copies` points; copy k of point i (at k n + i, the mirror images
/// of the direct sum) joins the batch of point i, so that a point and its image see
/// the same clusters the same way (the normal velocity on a mirror plane then
/// vanishes as it does for the direct sum). Returns the permutation (batch order ->
/// point index) and the batches.
fn batches(pts: &Points, copies: usize) -> (Vec<usize>, Vec<Batch>) {
    let at = |i: usize| [pts.x[i], pts.y[i], pts.z[i]];
    let n = pts.len() / copies.max(1);
    let per_batch = (BATCH / copies.max(1)).max(1);
    let mut base: Vec<usize> = (0..n).collect();
    let mut order = Vec::with_capacity(pts.len());
    let mut out = Vec::with_capacity(n / per_batch + 1);
    let mut todo = vec![(0usize, n)];
    while let Some((start, end)) = todo.pop() {
        if end - start > per_batch {
            split_median(&mut base[start..end], at);
            let m = start + (end - start) / 2;
            todo.push((m, end));
            todo.push((start, m));
        } else {
            let first = order.len();
            for k in 0..copies.max(1) {
                order.extend(base[start..end].iter().map(|&i| k * n + i));
            }
            let ids = &order[first..];
            let centre = box_centre(ids, at);
            let radius = ids
                .iter()
                .map(|&i| distance(at(i), centre))
                .fold(0.0, f64::max);
            out.push(Batch {
                centre,
                radius,
                start: first,
                end: order.len(),
            });
        }
    }
    (order, out)
}
