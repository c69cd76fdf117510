//! Vortex segments of the wing rings and of the wakes, with their circulations summed
//! over the rings that share them.

use crate::kernels::Segments;
use crate::lattice::{grid_segments, PanelGeometry};

use super::state::UvlmSolver;

impl UvlmSolver {
    /// Wing segments with circulations: (all, trailing system = chordwise segments and
    /// the trailing ring line).
    pub(super) fn wing_segments(
        &self,
        geom: &PanelGeometry,
        gamma: &[f64],
    ) -> (Segments, Segments) {
        let mut all = Segments::default();
        let mut chordwise = Segments::default();
        let mut noff = 0;
        let mut poff = 0;
        for d in &self.dims {
            let grid = &geom.ring_nodes[noff..noff + d.nodes()];
            // Spanwise segments come first, line by line; the trailing line (i = nc)
            // belongs to the trailing system with the chordwise segments.
            let te_start = d.nc * d.ns;
            let mut k = 0;
            grid_segments(grid, d.nc, d.ns, |a, b, inc| {
                let g: f64 = inc.iter().map(|c| c.sign * gamma[poff + c.ring]).sum();
                all.push(a, b, g);
                if k >= te_start {
                    chordwise.push(a, b, g);
                }
                k += 1;
            });
            noff += d.nodes();
            poff += d.panels();
        }
        (all, chordwise)
    }

    /// Unique wake segments of every surface with summed circulations, for ring rows
    /// `from_row..` of each wake; segments with negligible circulation are skipped.
    pub(super) fn wake_segments(&self, geom: &PanelGeometry, from_row: &[usize]) -> Segments {
        let mut segs = Segments::default();
        let mut noff = 0;
        for (s, d) in self.dims.iter().enumerate() {
            let w = &self.wakes[s];
            let nn = d.ns + 1;
            let r0 = from_row[s];
            if w.rows() > r0 {
                let te = &geom.ring_nodes[noff + d.nc * nn..noff + (d.nc + 1) * nn];
                let full = w.grid_with(te);
                let grid = &full[r0 * nn..];
                let gam = &w.gamma[r0 * d.ns..];
                let gmax = gam.iter().fold(0.0f64, |m, g| m.max(g.abs()));
                let tol = 1e-13 * gmax;
                grid_segments(grid, w.rows() - r0, d.ns, |a, b, inc| {
                    let g: f64 = inc.iter().map(|c| c.sign * gam[c.ring]).sum();
                    if g.abs() > tol {
                        segs.push(a, b, g);
                    }
                });
            }
            noff += d.nodes();
        }
        segs
    }

    /// Wing segments (circulations `gamma`) followed by every wake segment: the
    /// vortex system whose field the free wake moves in.
    pub(super) fn field_segments(&self, geom: &PanelGeometry, gamma: &[f64]) -> Segments {
        let (mut segs, _) = self.wing_segments(geom, gamma);
        let wake = self.wake_segments(geom, &vec![0; self.dims.len()]);
        for k in 0..wake.len() {
            segs.push(
                [wake.ax[k], wake.ay[k], wake.az[k]],
                [wake.bx[k], wake.by[k], wake.bz[k]],
                wake.gamma[k],
            );
        }
        segs
    }
}
