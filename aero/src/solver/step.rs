//! One time step: the circulations at the given lattice (the right-hand side from the
//! kinematic and wake-induced normal velocity, solved with the reused LU), dGamma/dt,
//! and the loads; [`UvlmSolver::step`] then advances the wake, while
//! [`UvlmSolver::trial_step`] leaves the state alone.

use faer::linalg::solvers::Solve;
use faer::Mat;

use crate::error::AeroError;
use crate::gust::gust_velocity;
use crate::kernels::{Points, Velocities};
use crate::lattice::{build_geometry, dot, velocity_with_images, Mirrors, PanelGeometry};
use crate::loads::{compute_loads, StepLoads};
use crate::summation::Summation;

use super::caches::LuCache;
use super::caches::Wash;
use super::state::{Trial, UvlmSolver};

impl UvlmSolver {
    /// Advance one step at time `t`: the lattice is at `nodes` moving with `node_vel`
    /// (both (nc+1)(ns+1) per surface, node (i, j) at i * (ns + 1) + j, m and m/s).
    /// Solves the circulations, returns the loads at `t`, then sheds the trailing-edge
    /// rings into the wake and convects the wake to `t + dt`.
    ///
    /// Times must follow each other by `dt` (the first step may start at any time).
    /// After an error the solver's wake may be partly advanced: keep a clone if the run
    /// is to be continued differently.
    pub fn step(
        &mut self,
        t: f64,
        nodes: &[[f64; 3]],
        node_vel: &[[f64; 3]],
    ) -> Result<StepLoads, AeroError> {
        let evaluations = crate::kernels::evaluations();
        let expansions = crate::summation::expansion_evaluations();
        // The converged iterate of a strongly coupled step was solved already: the
        // same inputs give the same solve.
        let (geom, gamma, loads) = match self.last_trial.take() {
            Some(tr) if tr.t == t && tr.nodes == nodes && tr.node_vel == node_vel => {
                (tr.geom, tr.gamma, tr.loads)
            }
            _ => self.solve_at(t, nodes, node_vel)?,
        };
        self.advance_wake(&geom, &gamma, t)?;
        self.gamma_prev2 = self.gamma_prev.take();
        self.gamma_prev = Some(gamma);
        self.t_prev = Some(t);
        self.stats.steps += 1;
        self.stats.kernel_evaluations += crate::kernels::evaluations() - evaluations;
        self.stats.expansion_evaluations += crate::summation::expansion_evaluations() - expansions;
        Ok(loads)
    }

    /// The loads [`step`](Self::step) would return at `t` for this lattice, without
    /// shedding, convecting or recording anything: for the sub-iterations of a strongly
    /// coupled step (call it with each structural iterate, then `step` once with the
    /// converged one). Same argument rules as `step`.
    pub fn trial_step(
        &mut self,
        t: f64,
        nodes: &[[f64; 3]],
        node_vel: &[[f64; 3]],
    ) -> Result<StepLoads, AeroError> {
        let evaluations = crate::kernels::evaluations();
        let expansions = crate::summation::expansion_evaluations();
        let (geom, gamma, loads) = self.solve_at(t, nodes, node_vel)?;
        self.stats.kernel_evaluations += crate::kernels::evaluations() - evaluations;
        self.stats.expansion_evaluations += crate::summation::expansion_evaluations() - expansions;
        self.last_trial = Some(Trial {
            t,
            nodes: nodes.to_vec(),
            node_vel: node_vel.to_vec(),
            geom,
            gamma,
            loads: loads.clone(),
        });
        Ok(loads)
    }

    /// Geometry, circulations and loads at `t` (the state is not advanced; only the
    /// reusable LU and age caches are updated).
    pub(super) fn solve_at(
        &mut self,
        t: f64,
        nodes: &[[f64; 3]],
        node_vel: &[[f64; 3]],
    ) -> Result<(PanelGeometry, Vec<f64>, StepLoads), AeroError> {
        self.check_inputs(t, nodes, node_vel)?;
        let dt = self.settings.dt;
        if let Some(tp) = self.t_prev {
            if ((t - tp) - dt).abs() > 1e-6 * dt {
                return Err(AeroError::TimeOrder {
                    time: t,
                    previous: tp,
                    dt,
                });
            }
        }
        let v_inf = self.v_inf();
        let geom = build_geometry(
            &self.dims,
            nodes,
            node_vel,
            v_inf,
            dt,
            self.settings.wake.shed_fraction(),
            t,
        )?;
        // Influence matrix: reuse when the geometry did not change.
        let key = self.geometry_key(nodes, &geom);
        let reuse = self
            .lu
            .as_ref()
            .is_some_and(|c| Self::same_key(&c.key, &key));
        if !reuse {
            let lu = self.factor_matrix(&geom, &[], t)?;
            self.lu = Some(LuCache { key, lu });
            self.stats.matrix_builds += 1;
        }
        let wash = self.wake_wash(nodes, node_vel, &geom);
        let np = self.n_panels;
        let mut rhs = Mat::<f64>::zeros(np, 1);
        let mut v_kin = Vec::with_capacity(np);
        for p in 0..np {
            let x = [geom.colloc.x[p], geom.colloc.y[p], geom.colloc.z[p]];
            let wg = gust_velocity(
                &self.settings.gust,
                (self.settings.speed, self.settings.density),
                x[0],
                t,
            );
            let vb = geom.colloc_vel[p];
            let vk = [v_inf[0] - vb[0], v_inf[1] - vb[1], v_inf[2] + wg - vb[2]];
            let n = [geom.normals.x[p], geom.normals.y[p], geom.normals.z[p]];
            rhs[(p, 0)] = -(dot(vk, n) + wash.n[p]);
            v_kin.push(vk);
        }
        let gamma = match &self.lu {
            Some(c) => c.lu.solve(&rhs),
            None => {
                return Err(AeroError::SingularMatrix {
                    time: t,
                    pivot_ratio: 0.0,
                })
            }
        };
        let gamma: Vec<f64> = (0..np).map(|p| gamma[(p, 0)]).collect();
        if gamma.iter().any(|g| !g.is_finite()) {
            return Err(AeroError::NonFinite {
                field: "circulation".into(),
                time: t,
            });
        }
        // dGamma/dt: second-order backward difference (3 G_n - 4 G_n-1 + G_n-2) / (2 dt)
        // once two previous steps exist; first order at the second step; at the first
        // step the impulsive start from rest, G / dt.
        let dgdt: Vec<f64> = match (&self.gamma_prev, &self.gamma_prev2) {
            (Some(g1), Some(g2)) => (0..np)
                .map(|p| (3.0 * gamma[p] - 4.0 * g1[p] + g2[p]) / (2.0 * dt))
                .collect(),
            (Some(g1), None) => gamma.iter().zip(g1).map(|(g, h)| (g - h) / dt).collect(),
            _ => gamma.iter().map(|g| g / dt).collect(),
        };
        let loads = self.loads(&geom, &gamma, &dgdt, &v_kin, &wash, t);
        Ok((geom, gamma, loads))
    }

    /// Loads, given the wake's wash on the wing.
    pub(super) fn loads(
        &self,
        geom: &PanelGeometry,
        gamma: &[f64],
        dgdt: &[f64],
        v_kin: &[[f64; 3]],
        wash: &Wash,
        t: f64,
    ) -> StepLoads {
        let np = gamma.len();
        let (wing_all, wing_trail) = self.wing_segments(geom, gamma);
        // Ground images of the wing (and of its mirrored half) act on the wing like the
        // wake; the symmetry image is the wing's own other half and stays out, as the
        // real wing's bound rings do.
        let ground_images = Mirrors(
            self.mirrors
                .0
                .iter()
                .filter(|m| m[2] < 0.0)
                .copied()
                .collect(),
        );
        let v_img = if ground_images.0.is_empty() {
            Velocities::zeros(np)
        } else {
            velocity_with_images(
                Summation::Direct,
                self.core,
                &wing_all,
                &geom.colloc,
                &ground_images,
                false,
            )
        };
        let fp = Points::from_slice(&geom.force_point);
        let v_tr_wing = velocity_with_images(
            Summation::Direct,
            self.core,
            &wing_trail,
            &fp,
            &self.mirrors,
            false,
        );
        let mut v_tc = Vec::with_capacity(np);
        let mut v_ts = Vec::with_capacity(np);
        let mut w_tr = Vec::with_capacity(np);
        for p in 0..np {
            let v = [
                v_kin[p][0] + v_img.u[p],
                v_kin[p][1] + v_img.v[p],
                v_kin[p][2] + v_img.w[p],
            ];
            let n = [geom.normals.x[p], geom.normals.y[p], geom.normals.z[p]];
            v_tc.push(dot(v, geom.tau_c[p]) + wash.tc[p]);
            v_ts.push(dot(v, geom.tau_s[p]) + wash.ts[p]);
            w_tr.push(dot(v_tr_wing.get(p), n) + wash.nf[p]);
        }
        compute_loads(
            &self.load_refs(),
            &self.dims,
            geom,
            gamma,
            dgdt,
            &v_tc,
            &v_ts,
            &w_tr,
            t,
        )
    }
}
