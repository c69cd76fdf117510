//! The wake's induced velocity on the wing (the wash): prescribed-wake rows from the
//! per-age cache while the lattice does not move, every other row directly.

use crate::kernels::{velocity_matrix, Segments, Velocities};
use crate::lattice::{velocity_with_images, PanelGeometry};

use super::caches::Wash;
use super::state::UvlmSolver;

impl UvlmSolver {
    /// Velocities of ring row `row` of surface `s` (unit circulation, with images) at the
    /// evaluation points (collocation, then force points): ring-major (ring j at j * npts + p).
    pub(super) fn row_influence(&self, geom: &PanelGeometry, s: usize, row: usize) -> Wash {
        let d = self.dims[s];
        let nn = d.ns + 1;
        let noff: usize = self.dims[..s].iter().map(|d| d.nodes()).sum();
        let w = &self.wakes[s];
        let te = &geom.ring_nodes[noff + d.nc * nn..noff + (d.nc + 1) * nn];
        let line = |k: usize, j: usize| -> [f64; 3] {
            if k == 0 {
                te[j]
            } else {
                w.lines[(k - 1) * nn + j]
            }
        };
        // Segments: lead (ns), trail (ns), chordwise (ns + 1).
        let mut segs = Segments::default();
        for j in 0..d.ns {
            segs.push(line(row, j), line(row, j + 1), 1.0);
        }
        for j in 0..d.ns {
            segs.push(line(row + 1, j), line(row + 1, j + 1), 1.0);
        }
        for j in 0..nn {
            segs.push(line(row, j), line(row + 1, j), 1.0);
        }
        let pts = geom.eval_points();
        let ext = self.mirrors.extend_points(&pts);
        let np = pts.len();
        let vm = velocity_matrix(self.core, &segs, &ext);
        let next = ext.len();
        let seg_vel = |sidx: usize| -> Velocities {
            let b = sidx * next;
            let part = Velocities {
                u: vm.u[b..b + next].to_vec(),
                v: vm.v[b..b + next].to_vec(),
                w: vm.w[b..b + next].to_vec(),
            };
            self.mirrors.fold(&part, np, false)
        };
        let lead: Vec<Velocities> = (0..d.ns).map(seg_vel).collect();
        let trail: Vec<Velocities> = (0..d.ns).map(|j| seg_vel(d.ns + j)).collect();
        let chord: Vec<Velocities> = (0..nn).map(|j| seg_vel(2 * d.ns + j)).collect();
        let mut ring = Velocities::zeros(np);
        let mut out = Wash::default();
        for j in 0..d.ns {
            for p in 0..np {
                ring.u[p] = lead[j].u[p] - trail[j].u[p] + chord[j + 1].u[p] - chord[j].u[p];
                ring.v[p] = lead[j].v[p] - trail[j].v[p] + chord[j + 1].v[p] - chord[j].v[p];
                ring.w[p] = lead[j].w[p] - trail[j].w[p] + chord[j + 1].w[p] - chord[j].w[p];
            }
            out.push_projected(&ring, 0, geom);
        }
        out
    }

    /// Wash of all wakes and their images on the wing (see [`Wash`]).
    pub(super) fn wake_wash(
        &mut self,
        nodes: &[[f64; 3]],
        node_vel: &[[f64; 3]],
        geom: &PanelGeometry,
    ) -> Wash {
        let np = geom.area.len();
        let step = self.stats.steps;
        let mut from_row = vec![0usize; self.dims.len()];
        let mut out = Wash::zeros(np);
        if !self.settings.wake.is_free() && self.settings.age_cache {
            let mut key = nodes.to_vec();
            key.extend_from_slice(node_vel);
            if key != self.age.key {
                self.age.key = key;
                self.age.epoch_start = step;
                for r in &mut self.age.rows {
                    r.clear();
                }
            }
            for s in 0..self.dims.len() {
                let w = &self.wakes[s];
                // Rows whose trailing line was shed within the epoch are age-invariant.
                let n_cached = w
                    .born
                    .iter()
                    .take_while(|&&b| b >= self.age.epoch_start)
                    .count();
                while self.age.rows[s].len() < n_cached {
                    let row = self.age.rows[s].len();
                    let inf = self.row_influence(geom, s, row);
                    self.age.rows[s].push(inf);
                }
                let ns = self.dims[s].ns;
                let w = &self.wakes[s];
                for row in 0..n_cached {
                    let inf = &self.age.rows[s][row];
                    for j in 0..ns {
                        let g = w.gamma[row * ns + j];
                        let r = j * np..(j + 1) * np;
                        for (o, i) in [
                            (&mut out.n, &inf.n[r.clone()]),
                            (&mut out.tc, &inf.tc[r.clone()]),
                            (&mut out.ts, &inf.ts[r.clone()]),
                            (&mut out.nf, &inf.nf[r.clone()]),
                        ] {
                            for (x, y) in o.iter_mut().zip(i) {
                                *x += g * y;
                            }
                        }
                    }
                }
                from_row[s] = n_cached;
                self.stats.cached_rows += n_cached;
                self.stats.direct_rows += w.rows() - n_cached;
            }
        } else {
            for w in &self.wakes {
                self.stats.direct_rows += w.rows();
            }
        }
        let segs = self.wake_segments(geom, &from_row);
        if !segs.is_empty() {
            let v = velocity_with_images(
                self.settings.wash_summation,
                self.core,
                &segs,
                &geom.eval_points(),
                &self.mirrors,
                false,
            );
            let mut direct = Wash::default();
            direct.push_projected(&v, 0, geom);
            out.add(&direct);
        }
        out
    }
}
