//! The steady vortex-lattice solution with a flat far wake (Katz & Plotkin 12.3).

use faer::linalg::solvers::Solve;
use faer::Mat;

use crate::error::AeroError;
use crate::kernels::Segments;
use crate::lattice::{build_geometry, dot, grid_segments, velocity_with_images, Incidence};
use crate::loads::StepLoads;
use crate::validate::check_pos;

use super::caches::Wash;
use super::state::UvlmSolver;

impl UvlmSolver {
    /// Steady solution with a flat wake of length `wake_length` (m) trailing from the
    /// trailing ring line along +x with the trailing-edge circulation (the classic
    /// vortex-lattice method, Katz & Plotkin 12.3). Does not change the solver's state.
    pub fn solve_steady(
        &self,
        nodes: &[[f64; 3]],
        wake_length: f64,
    ) -> Result<StepLoads, AeroError> {
        let zero = vec![[0.0; 3]; nodes.len()];
        self.check_inputs(0.0, nodes, &zero)?;
        check_pos("wake_length", wake_length)?;
        let v_inf = self.v_inf();
        let geom = build_geometry(
            &self.dims,
            nodes,
            &zero,
            v_inf,
            self.settings.dt,
            self.settings.wake.shed_fraction(),
            0.0,
        )?;
        // Far wake: one ring per column, attached to the trailing-edge ring.
        let mut segs = Segments::default();
        let mut incs = Vec::new();
        let mut noff = 0;
        let mut poff = 0;
        for d in &self.dims {
            let nn = d.ns + 1;
            let te: Vec<[f64; 3]> =
                geom.ring_nodes[noff + d.nc * nn..noff + (d.nc + 1) * nn].to_vec();
            let mut grid = te.clone();
            grid.extend(te.iter().map(|p| [p[0] + wake_length, p[1], p[2]]));
            let base = poff + (d.nc - 1) * d.ns;
            grid_segments(&grid, 1, d.ns, |a, b, inc| {
                segs.push(a, b, 1.0);
                incs.push(
                    inc.iter()
                        .map(|c| Incidence {
                            ring: base + c.ring,
                            sign: c.sign,
                        })
                        .collect::<Vec<_>>(),
                );
            });
            noff += d.nodes();
            poff += d.panels();
        }
        let lu = self.factor_matrix(&geom, &[(segs.clone(), incs.clone())], 0.0)?;
        let np = self.n_panels;
        let mut rhs = Mat::<f64>::zeros(np, 1);
        for p in 0..np {
            let n = [geom.normals.x[p], geom.normals.y[p], geom.normals.z[p]];
            rhs[(p, 0)] = -dot(v_inf, n);
        }
        let sol = lu.solve(&rhs);
        let gamma: Vec<f64> = (0..np).map(|p| sol[(p, 0)]).collect();
        if gamma.iter().any(|g| !g.is_finite()) {
            return Err(AeroError::NonFinite {
                field: "circulation".into(),
                time: 0.0,
            });
        }
        // Far-wake segments with their circulations.
        let mut wake = Segments::default();
        for (k, inc) in incs.iter().enumerate() {
            let g: f64 = inc.iter().map(|c| c.sign * gamma[c.ring]).sum();
            wake.push(
                [segs.ax[k], segs.ay[k], segs.az[k]],
                [segs.bx[k], segs.by[k], segs.bz[k]],
                g,
            );
        }
        let v_wake = velocity_with_images(
            self.settings.wash_summation,
            self.core,
            &wake,
            &geom.eval_points(),
            &self.mirrors,
            false,
        );
        let mut wash = Wash::default();
        wash.push_projected(&v_wake, 0, &geom);
        let v_kin = vec![v_inf; np];
        let dgdt = vec![0.0; np];
        Ok(self.loads(&geom, &gamma, &dgdt, &v_kin, &wash, 0.0))
    }
}
