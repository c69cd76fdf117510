//! The influence matrix of the wing rings (with images) on the collocation points, its
//! LU factorization, and the geometry key that decides when the LU is reused.

use faer::linalg::solvers::PartialPivLu;
use faer::Mat;

use crate::error::AeroError;
use crate::kernels::{velocity_matrix, Segments};
use crate::lattice::{grid_segments, Incidence, PanelGeometry};

use super::state::UvlmSolver;

impl UvlmSolver {
    /// Build and factor the influence matrix (wing rings and their images).
    /// `extra` adds segments attached to rings (the steady solve's far wake).
    pub(super) fn factor_matrix(
        &self,
        geom: &PanelGeometry,
        extra: &[(Segments, Vec<Vec<Incidence>>)],
        time: f64,
    ) -> Result<PartialPivLu<f64>, AeroError> {
        let n = self.n_panels;
        let mut segs = Segments::default();
        let mut incs: Vec<Vec<Incidence>> = Vec::new();
        let mut noff = 0;
        let mut poff = 0;
        for d in &self.dims {
            let grid = &geom.ring_nodes[noff..noff + d.nodes()];
            grid_segments(grid, d.nc, d.ns, |a, b, inc| {
                segs.push(a, b, 1.0);
                incs.push(
                    inc.iter()
                        .map(|c| Incidence {
                            ring: c.ring + poff,
                            sign: c.sign,
                        })
                        .collect(),
                );
            });
            noff += d.nodes();
            poff += d.panels();
        }
        for (s, i) in extra {
            for k in 0..s.len() {
                segs.push(
                    [s.ax[k], s.ay[k], s.az[k]],
                    [s.bx[k], s.by[k], s.bz[k]],
                    1.0,
                );
            }
            incs.extend(i.iter().cloned());
        }
        let ext_pts = self.mirrors.extend_points(&geom.colloc);
        let vm = velocity_matrix(self.core, &segs, &ext_pts);
        let next = ext_pts.len();
        let mut a = Mat::<f64>::zeros(n, n);
        let mut col = vec![0.0; n];
        for (s, inc) in incs.iter().enumerate() {
            if inc.is_empty() {
                continue;
            }
            col.iter_mut().for_each(|c| *c = 0.0);
            for (m, mv) in self.mirrors.0.iter().enumerate() {
                let b = s * next + m * n;
                for (p, c) in col.iter_mut().enumerate() {
                    // v_img . n = v(Mx) . (M n)
                    *c += vm.u[b + p] * mv[0] * geom.normals.x[p]
                        + vm.v[b + p] * mv[1] * geom.normals.y[p]
                        + vm.w[b + p] * mv[2] * geom.normals.z[p];
                }
            }
            for c in inc {
                let mut colm = a.col_mut(c.ring);
                for (p, v) in col.iter().enumerate() {
                    colm[p] += c.sign * v;
                }
            }
        }
        if a.col_iter()
            .flat_map(|c| c.iter().copied().collect::<Vec<_>>())
            .any(|v| !v.is_finite())
        {
            return Err(AeroError::NonFinite {
                field: "influence matrix".into(),
                time,
            });
        }
        let lu = a.partial_piv_lu();
        let diag = lu.U().diagonal();
        let mut dmin = f64::INFINITY;
        let mut dmax = 0.0f64;
        for k in 0..n {
            let v = diag[k].abs();
            dmin = dmin.min(v);
            dmax = dmax.max(v);
        }
        let ratio = if dmax > 0.0 { dmin / dmax } else { 0.0 };
        if ratio.is_nan() || ratio <= 1e-12 {
            return Err(AeroError::SingularMatrix {
                time,
                pivot_ratio: ratio,
            });
        }
        Ok(lu)
    }

    pub(super) fn geometry_key(&self, nodes: &[[f64; 3]], geom: &PanelGeometry) -> Vec<[f64; 3]> {
        let mut key: Vec<[f64; 3]> = nodes.to_vec();
        key.extend_from_slice(&geom.ring_nodes);
        if !self.settings.ground && !self.settings.symmetry {
            // Free air: only the shape matters (rigid translations reuse the matrix).
            let o = key[0];
            for k in &mut key {
                *k = [k[0] - o[0], k[1] - o[1], k[2] - o[2]];
            }
        }
        key
    }

    pub(super) fn same_key(a: &[[f64; 3]], b: &[[f64; 3]]) -> bool {
        if a.len() != b.len() {
            return false;
        }
        let scale = a
            .iter()
            .flatten()
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(1.0);
        let tol = 1e-13 * scale;
        a.iter()
            .zip(b)
            .all(|(p, q)| (0..3).all(|k| (p[k] - q[k]).abs() <= tol))
    }
}
