//! The step-driven UVLM solver (Katz & Plotkin 13.12), with lattice nodes given from
//! outside at every step.
//!
//! Per step (PteraSoftware's order): move the lattice to the given nodes, rebuild the
//! influence matrix if the geometry changed (reuse its LU otherwise), compute the wake-
//! and gust-induced normal velocity, solve for the ring circulations, compute loads,
//! then shed the trailing-edge rings into the wake and convect the wake.

use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::Mat;

use crate::config::{CoreConfig, GustConfig, WakeConfig};
use crate::error::AeroError;
use crate::gust::gust_velocity;
use crate::kernels::{velocity_matrix, Core, Points, Segments, Velocities};
use crate::lattice::{
    build_geometry, dot, grid_segments, velocity_with_images, Incidence, Mirrors, PanelGeometry,
    SurfaceDims,
};
use crate::loads::{compute_loads, LoadRefs, StepLoads};
use crate::wake::{Wake, WakeSnapshot};

/// Physical and numerical settings of the solver (everything but the geometry).
#[derive(Debug, Clone, PartialEq)]
pub struct SolverSettings {
    /// Free-stream speed U, m/s; V_inf = (U, 0, 0).
    pub speed: f64,
    /// Air density, kg/m^3.
    pub density: f64,
    /// Fixed time step, s.
    pub dt: f64,
    /// Wake model.
    pub wake: WakeConfig,
    /// Vortex core.
    pub core: CoreConfig,
    /// Ground plane z = 0 (image method).
    pub ground: bool,
    /// Symmetry plane y = 0 (image method; totals doubled).
    pub symmetry: bool,
    /// Gust field.
    pub gust: GustConfig,
    /// Moment reference point, m.
    pub moment_ref: [f64; 3],
    /// Reference area, m^2.
    pub ref_area: f64,
    /// Reference chord, m.
    pub ref_chord: f64,
    /// Cache prescribed-wake row influences by age while the lattice does not move
    /// (exact up to round-off; `false` only to check or benchmark the direct path).
    pub age_cache: bool,
}

impl SolverSettings {
    /// Settings of a configuration (validated here); dt resolved (`auto`: see
    /// [`crate::geometry::auto_dt`]).
    pub fn from_config(cfg: &crate::config::AeroConfig) -> Result<Self, AeroError> {
        cfg.validate()?;
        let dt = cfg.time.dt.unwrap_or_else(|| crate::geometry::auto_dt(cfg));
        Ok(SolverSettings {
            speed: cfg.flow.speed,
            density: cfg.flow.density,
            dt,
            wake: cfg.wake.clone(),
            core: cfg.core,
            ground: cfg.ground.is_some(),
            symmetry: cfg.surface.symmetry,
            gust: cfg.gust.clone(),
            moment_ref: cfg
                .loads
                .moment_ref
                .unwrap_or_else(|| crate::geometry::root_pitch_point(cfg)),
            ref_area: cfg.ref_area(),
            ref_chord: cfg.ref_chord(),
            age_cache: true,
        })
    }
}

/// Counters of the work done, to pin the solver's behaviour in tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SolverStats {
    /// Steps taken.
    pub steps: usize,
    /// Influence matrices built and factored.
    pub matrix_builds: usize,
    /// Wake rows whose influence was taken from the age cache.
    pub cached_rows: usize,
    /// Wake rows whose influence was computed directly.
    pub direct_rows: usize,
}

/// Projections of an induced velocity field that the solver needs: normal (n),
/// chordwise (tc) and spanwise (ts) components at the collocation points, and the normal
/// component at the force points (nf). One entry per panel (or, in the age cache, per
/// ring and panel, ring-major).
#[derive(Debug, Clone, Default)]
struct Wash {
    n: Vec<f64>,
    tc: Vec<f64>,
    ts: Vec<f64>,
    nf: Vec<f64>,
}

impl Wash {
    fn zeros(n: usize) -> Self {
        Wash {
            n: vec![0.0; n],
            tc: vec![0.0; n],
            ts: vec![0.0; n],
            nf: vec![0.0; n],
        }
    }

    /// Append the projections of `v`, given at the collocation points followed by the
    /// force points (2 np entries from `offset`).
    fn push_projected(&mut self, v: &Velocities, offset: usize, geom: &PanelGeometry) {
        let np = geom.area.len();
        for p in 0..np {
            let c = [v.u[offset + p], v.v[offset + p], v.w[offset + p]];
            let f = [
                v.u[offset + np + p],
                v.v[offset + np + p],
                v.w[offset + np + p],
            ];
            let n = [geom.normals.x[p], geom.normals.y[p], geom.normals.z[p]];
            self.n.push(dot(c, n));
            self.tc.push(dot(c, geom.tau_c[p]));
            self.ts.push(dot(c, geom.tau_s[p]));
            self.nf.push(dot(f, n));
        }
    }

    fn add(&mut self, other: &Wash) {
        for (a, b) in [
            (&mut self.n, &other.n),
            (&mut self.tc, &other.tc),
            (&mut self.ts, &other.ts),
            (&mut self.nf, &other.nf),
        ] {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
    }
}

#[derive(Debug, Clone)]
struct LuCache {
    key: Vec<[f64; 3]>,
    lu: PartialPivLu<f64>,
}

/// Per-age influence of prescribed-wake rows on the collocation points, valid while the
/// lattice (nodes and velocities) stays exactly the same.
#[derive(Debug, Clone, Default)]
struct AgeCache {
    key: Vec<[f64; 3]>,
    epoch_start: usize,
    /// [surface][row] -> ring washes, ring-major (ring j at j * np + p).
    rows: Vec<Vec<Wash>>,
}

/// Unsteady vortex-lattice solver holding the wake and the previous circulations.
///
/// Lattice nodes of surface s are `(nc + 1)(ns + 1)` entries, node (i, j) at
/// `i * (ns + 1) + j` (i chordwise from the leading edge, j spanwise with increasing y),
/// the surfaces one after another. Panels are numbered `i * ns + j` likewise.
///
/// # Example
/// ```
/// use wingdyn_aero::{AeroConfig, UvlmSolver, build_mesh};
/// let mut cfg = AeroConfig::default();
/// cfg.surface.incidence_deg = 5.0;
/// cfg.surface.ns = 8;
/// let mesh = build_mesh(&cfg).unwrap();
/// let mut solver = UvlmSolver::from_config(&cfg).unwrap();
/// let vel = vec![[0.0; 3]; mesh.nodes.len()];
/// let dt = solver.dt();
/// for n in 0..5 {
///     let loads = solver.step(n as f64 * dt, &mesh.nodes, &vel).unwrap();
///     assert!(loads.lift > 0.0);
/// }
/// ```
#[derive(Debug, Clone)]
pub struct UvlmSolver {
    settings: SolverSettings,
    dims: Vec<SurfaceDims>,
    core: Core,
    mirrors: Mirrors,
    n_panels: usize,
    n_nodes: usize,
    wakes: Vec<Wake>,
    gamma_prev: Option<Vec<f64>>,
    gamma_prev2: Option<Vec<f64>>,
    t_prev: Option<f64>,
    lu: Option<LuCache>,
    age: AgeCache,
    stats: SolverStats,
}

fn check_pos(field: &str, v: f64) -> Result<(), AeroError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(AeroError::invalid(field, v, "finite and > 0"))
    }
}

impl UvlmSolver {
    /// A solver for surfaces of the given sizes.
    pub fn new(settings: SolverSettings, dims: Vec<SurfaceDims>) -> Result<Self, AeroError> {
        check_pos("flow.speed", settings.speed)?;
        check_pos("flow.density", settings.density)?;
        check_pos("time.dt", settings.dt)?;
        check_pos("core.radius", settings.core.radius())?;
        check_pos("loads.ref_area", settings.ref_area)?;
        check_pos("loads.ref_chord", settings.ref_chord)?;
        if dims.is_empty() {
            return Err(AeroError::invalid("surfaces", 0, ">= 1 surface"));
        }
        for d in &dims {
            if d.nc < 1 {
                return Err(AeroError::invalid("surface.nc", d.nc, ">= 1"));
            }
            if d.ns < 1 {
                return Err(AeroError::invalid("surface.ns", d.ns, ">= 1"));
            }
        }
        let n_panels = dims.iter().map(|d| d.panels()).sum();
        let n_nodes = dims.iter().map(|d| d.nodes()).sum();
        Ok(UvlmSolver {
            core: Core::from(settings.core),
            mirrors: Mirrors::new(settings.ground, settings.symmetry),
            wakes: dims.iter().map(|d| Wake::new(d.ns)).collect(),
            age: AgeCache {
                rows: vec![Vec::new(); dims.len()],
                ..Default::default()
            },
            settings,
            dims,
            n_panels,
            n_nodes,
            gamma_prev: None,
            gamma_prev2: None,
            t_prev: None,
            lu: None,
            stats: SolverStats::default(),
        })
    }

    /// A one-surface solver from a configuration (validated here).
    pub fn from_config(cfg: &crate::config::AeroConfig) -> Result<Self, AeroError> {
        UvlmSolver::new(
            SolverSettings::from_config(cfg)?,
            vec![SurfaceDims {
                nc: cfg.surface.nc,
                ns: cfg.surface.ns,
            }],
        )
    }

    /// Time step, s.
    pub fn dt(&self) -> f64 {
        self.settings.dt
    }
    /// Settings.
    pub fn settings(&self) -> &SolverSettings {
        &self.settings
    }
    /// Surface sizes.
    pub fn dims(&self) -> &[SurfaceDims] {
        &self.dims
    }
    /// Work counters.
    pub fn stats(&self) -> SolverStats {
        self.stats
    }
    /// Number of wake rows of surface `s` (0 if no such surface).
    pub fn wake_rows(&self, s: usize) -> usize {
        self.wakes.get(s).map_or(0, |w| w.rows())
    }

    /// Wake of surface `s` after the last step (see [`WakeSnapshot`]).
    pub fn wake_snapshot(&self, s: usize) -> Option<WakeSnapshot> {
        let w = self.wakes.get(s)?;
        Some(WakeSnapshot {
            time: self.t_prev.unwrap_or(0.0),
            surface: s,
            ns: w.ns,
            rows: w.rows(),
            nodes: w.grid_with(&w.last_te_line),
            gamma: w.gamma.clone(),
        })
    }

    fn v_inf(&self) -> [f64; 3] {
        [self.settings.speed, 0.0, 0.0]
    }

    fn load_refs(&self) -> LoadRefs {
        LoadRefs {
            density: self.settings.density,
            speed: self.settings.speed,
            area: self.settings.ref_area,
            chord: self.settings.ref_chord,
            moment_ref: self.settings.moment_ref,
            symmetry: self.settings.symmetry,
        }
    }

    fn check_inputs(
        &self,
        t: f64,
        nodes: &[[f64; 3]],
        node_vel: &[[f64; 3]],
    ) -> Result<(), AeroError> {
        if nodes.len() != self.n_nodes {
            return Err(AeroError::WrongLength {
                field: "nodes".into(),
                expected: self.n_nodes,
                found: nodes.len(),
            });
        }
        if node_vel.len() != self.n_nodes {
            return Err(AeroError::WrongLength {
                field: "node_vel".into(),
                expected: self.n_nodes,
                found: node_vel.len(),
            });
        }
        if !t.is_finite() {
            return Err(AeroError::NonFinite {
                field: "t".into(),
                time: t,
            });
        }
        if nodes.iter().flatten().any(|v| !v.is_finite()) {
            return Err(AeroError::NonFinite {
                field: "nodes".into(),
                time: t,
            });
        }
        if node_vel.iter().flatten().any(|v| !v.is_finite()) {
            return Err(AeroError::NonFinite {
                field: "node_vel".into(),
                time: t,
            });
        }
        if self.settings.ground {
            if let Some((index, p)) = nodes.iter().enumerate().find(|(_, p)| p[2] <= 0.0) {
                return Err(AeroError::GroundCrossing {
                    what: "wing",
                    index,
                    z: p[2],
                    time: t,
                });
            }
        }
        Ok(())
    }

    /// Wing segments with circulations: (all, trailing system = chordwise segments and
    /// the trailing ring line).
    fn wing_segments(&self, geom: &PanelGeometry, gamma: &[f64]) -> (Segments, Segments) {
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
    fn wake_segments(&self, geom: &PanelGeometry, from_row: &[usize]) -> Segments {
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

    /// Build and factor the influence matrix (wing rings and their images).
    /// `extra` adds segments attached to rings (the steady solve's far wake).
    fn factor_matrix(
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

    fn geometry_key(&self, nodes: &[[f64; 3]], geom: &PanelGeometry) -> Vec<[f64; 3]> {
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

    fn same_key(a: &[[f64; 3]], b: &[[f64; 3]]) -> bool {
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

    /// Velocities of ring row `row` of surface `s` (unit circulation, with images) at the
    /// evaluation points (collocation, then force points): ring-major (ring j at j * npts + p).
    fn row_influence(&self, geom: &PanelGeometry, s: usize, row: usize) -> Wash {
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
    fn wake_wash(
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
            let v =
                velocity_with_images(self.core, &segs, &geom.eval_points(), &self.mirrors, false);
            let mut direct = Wash::default();
            direct.push_projected(&v, 0, geom);
            out.add(&direct);
        }
        out
    }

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
        let (geom, gamma, loads) = self.solve_at(t, nodes, node_vel)?;
        self.advance_wake(&geom, &gamma, t)?;
        self.gamma_prev2 = self.gamma_prev.take();
        self.gamma_prev = Some(gamma);
        self.t_prev = Some(t);
        self.stats.steps += 1;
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
        self.solve_at(t, nodes, node_vel).map(|(_, _, loads)| loads)
    }

    /// Geometry, circulations and loads at `t` (the state is not advanced; only the
    /// reusable LU and age caches are updated).
    fn solve_at(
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
            let wg = gust_velocity(&self.settings.gust, self.settings.speed, x[0], t);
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
    fn loads(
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
            velocity_with_images(self.core, &wing_all, &geom.colloc, &ground_images, false)
        };
        let fp = Points::from_slice(&geom.force_point);
        let v_tr_wing = velocity_with_images(self.core, &wing_trail, &fp, &self.mirrors, false);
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

    /// Shed the trailing-edge rings and convect the wake from t to t + dt.
    fn advance_wake(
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
                let (mut segs, _) = self.wing_segments(geom, gamma);
                let wake = self.wake_segments(geom, &vec![0; self.dims.len()]);
                for k in 0..wake.len() {
                    segs.push(
                        [wake.ax[k], wake.ay[k], wake.az[k]],
                        [wake.bx[k], wake.by[k], wake.bz[k]],
                        wake.gamma[k],
                    );
                }
                let v = velocity_with_images(self.core, &segs, &pts, &self.mirrors, false);
                for (q, &(s, k)) in map.iter().enumerate() {
                    let wg = gust_velocity(&self.settings.gust, self.settings.speed, pts.x[q], t);
                    vel[s][k] = [v_inf[0] + v.u[q], v_inf[1] + v.v[q], v_inf[2] + wg + v.w[q]];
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
        let v_wake =
            velocity_with_images(self.core, &wake, &geom.eval_points(), &self.mirrors, false);
        let mut wash = Wash::default();
        wash.push_projected(&v_wake, 0, &geom);
        let v_kin = vec![v_inf; np];
        let dgdt = vec![0.0; np];
        Ok(self.loads(&geom, &gamma, &dgdt, &v_kin, &wash, 0.0))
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
        let (mut segs, _) = self.wing_segments(&geom, gamma);
        let wake = self.wake_segments(&geom, &vec![0; self.dims.len()]);
        for k in 0..wake.len() {
            segs.push(
                [wake.ax[k], wake.ay[k], wake.az[k]],
                [wake.bx[k], wake.by[k], wake.bz[k]],
                wake.gamma[k],
            );
        }
        let pts = Points::from_slice(points);
        let v = velocity_with_images(self.core, &segs, &pts, &self.mirrors, false);
        Ok((0..points.len())
            .map(|q| {
                let wg = gust_velocity(&self.settings.gust, self.settings.speed, pts.x[q], t);
                [self.settings.speed + v.u[q], v.v[q], wg + v.w[q]]
            })
            .collect())
    }
}
