//! The wake's motion: shedding the trailing-edge rings and convecting the wake nodes
//! (free stream only, or the local velocity with Adams-Bashforth 2), and the velocity
//! field the free wake moves in ([`UvlmSolver::velocity_at`]).

use crate::error::AeroError;
use crate::gust::gust_velocity;
use crate::kernels::Points;
use crate::lattice::{build_geometry, velocity_with_images, PanelGeometry};

use super::state::UvlmSolver;

impl UvlmSolver {
    /// Shed the trailing-edge rings and convect the wake from t to t + dt.
    pub(super) fn advance_wake(
        &mut self,
        geom: &PanelGeometry,
        gamma: &[f64],
        t: f64,
    ) -> Result<(), AeroError> {
        let dt = self.settings.dt;
        let v_inf = self.v_inf();
        let free = self.settings.wake.is_free();
        let freeze = self.settings.wake.freeze_after();
        // Full line grids (line 0 = trailing ring line) per surface.
        let mut grids: Vec<Vec<[f64; 3]>> = Vec::with_capacity(self.dims.len());
        let mut noff = 0;
        for (s, d) in self.dims.iter().enumerate() {
            let nn = d.ns + 1;
            let te = &geom.ring_nodes[noff + d.nc * nn..noff + (d.nc + 1) * nn];
            grids.push(self.wakes[s].grid_with(te));
            noff += d.nodes();
        }
        // Velocities of every node of every grid.
        let mut vel: Vec<Vec<[f64; 3]>> = grids.iter().map(|g| vec![v_inf; g.len()]).collect();
        if free {
            let mut pts = Points::default();
            let mut map = Vec::new();
            for (s, g) in grids.iter().enumerate() {
                let nn = self.dims[s].ns + 1;
                for (k, p) in g.iter().enumerate() {
                    let line = k / nn;
                    if freeze.is_some_and(|f| line > f) {
                        continue;
                    }
                    pts.push(*p);
                    map.push((s, k));
                }
            }
            if !pts.is_empty() {
                let v = self.field_velocity(geom, gamma, &pts, t);
                for (q, &(s, k)) in map.iter().enumerate() {
                    vel[s][k] = v[q];
                }
            }
        }
        let step = self.stats.steps;
        let ground = self.settings.ground;
        let max_rows = self.settings.wake.max_rows();
        let mut poff = 0;
        for (s, d) in self.dims.iter().enumerate() {
            let nn = d.ns + 1;
            let w = &mut self.wakes[s];
            let g = &grids[s];
            let v = &vel[s];
            let mut new_lines = Vec::with_capacity(g.len());
            for (k, p) in g.iter().enumerate() {
                // Adams-Bashforth 2 where the node has a previous velocity, Euler otherwise.
                let vp = if k >= nn {
                    Some(w.vel_prev[k - nn])
                } else {
                    None
                };
                let step_v = match vp {
                    Some(o) if free => [
                        1.5 * v[k][0] - 0.5 * o[0],
                        1.5 * v[k][1] - 0.5 * o[1],
                        1.5 * v[k][2] - 0.5 * o[2],
                    ],
                    _ => v[k],
                };
                new_lines.push([
                    p[0] + dt * step_v[0],
                    p[1] + dt * step_v[1],
                    p[2] + dt * step_v[2],
                ]);
            }
            let mut new_gamma = Vec::with_capacity(w.gamma.len() + d.ns);
            new_gamma.extend_from_slice(&gamma[poff + (d.nc - 1) * d.ns..poff + d.nc * d.ns]);
            new_gamma.extend_from_slice(&w.gamma);
            let mut born = Vec::with_capacity(w.born.len() + 1);
            born.push(step);
            born.extend_from_slice(&w.born);
            w.last_te_line = g[..nn].to_vec();
            w.lines = new_lines;
            w.vel_prev = v.clone();
            w.gamma = new_gamma;
            w.born = born;
            if let Some(m) = max_rows {
                w.truncate(m);
            }
            if ground {
                if let Some((index, p)) = w.lines.iter().enumerate().find(|(_, p)| p[2] <= 0.0) {
                    return Err(AeroError::GroundCrossing {
                        what: "wake",
                        index,
                        z: p[2],
                        time: t + dt,
                    });
                }
            }
            if w.lines.iter().flatten().any(|x| !x.is_finite()) {
                return Err(AeroError::NonFinite {
                    field: "wake nodes".into(),
                    time: t + dt,
                });
            }
            poff += d.panels();
        }
        Ok(())
    }

    /// Velocity induced at arbitrary points by the wing (circulations of the last step),
    /// the wake and all images, plus the free stream and gust at time `t` — the field the
    /// free wake moves in. Uses the geometry of the last step (`nodes`, `node_vel`).
    pub fn velocity_at(
        &self,
        nodes: &[[f64; 3]],
        node_vel: &[[f64; 3]],
        points: &[[f64; 3]],
        t: f64,
    ) -> Result<Vec<[f64; 3]>, AeroError> {
        self.check_inputs(t, nodes, node_vel)?;
        let geom = build_geometry(
            &self.dims,
            nodes,
            node_vel,
            self.v_inf(),
            self.settings.dt,
            self.settings.wake.shed_fraction(),
            t,
        )?;
        let zeros = vec![0.0; self.n_panels];
        let gamma = self.gamma_prev.as_deref().unwrap_or(&zeros);
        Ok(self.field_velocity(&geom, gamma, &Points::from_slice(points), t))
    }

    /// The free stream, the gust at time `t` and the velocity induced by wing
    /// (circulations `gamma`), wake and images, at `pts`: the field the free wake
    /// moves in.
    fn field_velocity(
        &self,
        geom: &PanelGeometry,
        gamma: &[f64],
        pts: &Points,
        t: f64,
    ) -> Vec<[f64; 3]> {
        let segs = self.field_segments(geom, gamma);
        let v = velocity_with_images(
            self.settings.convection_summation,
            self.core,
            &segs,
            pts,
            &self.mirrors,
            false,
        );
        let v_inf = self.v_inf();
        let flow = (self.settings.speed, self.settings.density);
        (0..pts.len())
            .map(|q| {
                let wg = gust_velocity(&self.settings.gust, flow, pts.x[q], t);
                [v_inf[0] + v.u[q], v_inf[1] + v.v[q], v_inf[2] + wg + v.w[q]]
            })
            .collect()
    }
}
