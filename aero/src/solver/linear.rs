//! The linearized UVLM: a discrete-time state space about a steady reference, built
//! from the time-marching solver's own stages (its solve, its wake rows, its loads),
//! so that the two agree to first order in the motion by construction.
//!
//! Reference: the lattice at rest at the given nodes, the straight prescribed wake of
//! R rows per surface that the time marching sheds in R steps at rest, and the
//! discrete steady circulations (every wake row carrying the trailing-edge ring's).
//! Inputs u = (a, a'): amplitudes and rates of given node displacement shapes. States
//! x = (Gw, G1, G2): the wake ring circulations and the bound circulations of the two
//! previous steps. Per step n, all quantities deviations from the reference:
//!
//! ```text
//! G(n)    = Kw Gw(n) + Ku u(n)                              the solve
//! D(n)    = (3 G(n) - 4 G1(n) + G2(n)) / (2 dt)             the solver's dGamma/dt
//! f(n)    = Fb G(n) + Fd D(n) + Fw Gw(n) + Fu u(n)          panel forces
//! Gw(n+1) = rows aged by one, row 0 = trailing-edge row of G(n); G1 <- G, G2 <- G1
//! ```
//!
//! `Kw` is exact (the LU of the influence matrix on the wake rows' normal wash);
//! `Fb`, `Fd` and the wash part of `Fw` are differences of the load stage, which is
//! quadratic in the circulations and linear in dGamma/dt and the wash, so central
//! differences are exact to round-off; `Ku` and `Fu` are central differences of the
//! whole solve in each input (truncation error of order h^2 with h = 1e-6 of the
//! reference chord or speed). The wake's geometry stays frozen (its perturbation is
//! of second order about a reference without circulation, and is left out about one
//! with lift, as in Maraniello & Palacios, AIAA J. 57(10), 2019).
//!
//! With the aero step dt = L / U for a fixed length L, the discrete equations are
//! invariant in reduced time, so a model built at one speed and density serves every
//! other one by scaling ([`ModalAero::transfer`]).

use crate::summation::Summation;
use faer::linalg::solvers::Solve;
use faer::{c64, Mat};

use crate::config::{GustConfig, WakeConfig};
use crate::error::AeroError;
use crate::lattice::{build_geometry, dot, SurfaceDims, FORCE_WEIGHTS};
use crate::loads::panel_corners;

use super::caches::Wash;
use super::state::UvlmSolver;

/// The linearized UVLM about a steady reference (see the module docs).
#[derive(Debug, Clone)]
pub struct LinearUvlm {
    /// Aero step of the model, s.
    pub dt: f64,
    /// Free-stream speed of the model, m/s.
    pub speed: f64,
    /// Density of the model, kg/m^3.
    pub density: f64,
    /// Number of displacement shapes (the model has twice as many inputs).
    pub shapes: usize,
    /// Reference bound circulations, m^2/s.
    pub gamma0: Vec<f64>,
    /// Reference panel forces, 3 per panel, N.
    pub forces0: Vec<f64>,
    /// Lattice nodes at the corners of each panel.
    pub corners: Vec<[usize; 4]>,
    n_nodes: usize,
    /// Per wake ring: the panel whose circulation it was shed from, and its row (age).
    wake_source: Vec<usize>,
    wake_row: Vec<usize>,
    /// Trailing-edge panels, in the order of the shed rows' columns.
    te_panels: Vec<usize>,
    /// Per wake ring: its column in `te_panels`.
    wake_column: Vec<usize>,
    /// Per wake ring: the ring one row younger in its column (none in row 0).
    wake_younger: Vec<Option<usize>>,
    kw: Mat<f64>,
    ku: Mat<f64>,
    fb: Mat<f64>,
    fd: Mat<f64>,
    fw: Mat<f64>,
    fu: Mat<f64>,
}

/// The state of a [`LinearUvlm`]: deviations of the wake and of the two previous
/// bound circulations from the reference.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearState {
    /// Wake ring circulations, m^2/s.
    pub wake: Vec<f64>,
    /// Bound circulations of the previous step.
    pub g1: Vec<f64>,
    /// Bound circulations two steps back.
    pub g2: Vec<f64>,
}

impl UvlmSolver {
    /// The linearized model about the lattice at rest at `nodes`, with a frozen
    /// prescribed wake of `rows` rows per surface, for the displacement `shapes`
    /// (node displacements per unit amplitude; inputs are their amplitudes, then their
    /// rates). The solver's own state is not touched; its wake model and gust are
    /// replaced by the frozen wake in still air.
    pub fn linearize(
        &self,
        nodes: &[[f64; 3]],
        shapes: &[Vec<[f64; 3]>],
        rows: usize,
    ) -> Result<LinearUvlm, AeroError> {
        if rows == 0 {
            return Err(AeroError::invalid("wake rows", rows, ">= 1"));
        }
        let zero = vec![[0.0; 3]; self.n_nodes];
        self.check_inputs(0.0, nodes, &zero)?;
        if let Some(k) = shapes.iter().position(|s| s.len() != self.n_nodes) {
            return Err(AeroError::WrongLength {
                field: format!("shapes[{k}]"),
                expected: self.n_nodes,
                found: shapes[k].len(),
            });
        }
        let Reference {
            mut r,
            geom,
            t_ref,
            wash_rows,
            layout,
            lu,
            gamma0,
            forces0,
            ..
        } = self.reference(nodes, rows)?;
        let np = r.n_panels;
        let nw = layout.source.len();
        let mut kw = Mat::from_fn(np, nw, |p, w| -wash_rows.n[w * np + p]);
        lu.solve_in_place(kw.as_mut());
        let dt = r.settings.dt;
        let v_inf = r.v_inf();
        let zero = vec![[0.0; 3]; self.n_nodes];

        // Inputs: central differences of the whole solve.
        let ni = shapes.len();
        let (mut ku, mut fu_total) = (Mat::zeros(np, 2 * ni), Mat::zeros(3 * np, 2 * ni));
        for (k, shape) in shapes.iter().enumerate() {
            let size = shape
                .iter()
                .flatten()
                .fold(0.0f64, |m, v| m.max(v.abs()))
                .max(f64::MIN_POSITIVE);
            let hx = 1e-6 * r.settings.ref_chord / size;
            let hv = 1e-6 * r.settings.speed / size;
            for (col, h, moving) in [(k, hx, false), (ni + k, hv, true)] {
                let at = |sign: f64| -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
                    let d: Vec<[f64; 3]> = shape
                        .iter()
                        .map(|v| [sign * h * v[0], sign * h * v[1], sign * h * v[2]])
                        .collect();
                    if moving {
                        (nodes.to_vec(), d)
                    } else {
                        (
                            nodes.iter().zip(&d).map(|(a, b)| add3(*a, *b)).collect(),
                            zero.clone(),
                        )
                    }
                };
                let (xp, vp) = at(1.0);
                let (_, gp, lp) = r.solve_at(t_ref, &xp, &vp)?;
                let (xm, vm) = at(-1.0);
                let (_, gm, lm) = r.solve_at(t_ref, &xm, &vm)?;
                let (fp, fm) = (flatten(&lp.panel_forces), flatten(&lm.panel_forces));
                for p in 0..np {
                    ku[(p, col)] = (gp[p] - gm[p]) / (2.0 * h);
                }
                for i in 0..3 * np {
                    fu_total[(i, col)] = (fp[i] - fm[i]) / (2.0 * h);
                }
            }
        }

        // The load stage at the reference geometry.
        let wash0 = r.wake_wash(nodes, &zero, &geom);
        let v_kin = vec![v_inf; np];
        let still = vec![0.0; np];
        let loads_of = |gamma: &[f64], dgdt: &[f64], wash: &Wash| -> Vec<f64> {
            flatten(
                &r.loads(&geom, gamma, dgdt, &v_kin, wash, t_ref)
                    .panel_forces,
            )
        };
        let hg = 1e-3 * r.settings.speed * r.settings.ref_chord;
        let mut fb = Mat::zeros(3 * np, np);
        let mut g = gamma0.clone();
        for p in 0..np {
            g[p] = gamma0[p] + hg;
            let fp = loads_of(&g, &still, &wash0);
            g[p] = gamma0[p] - hg;
            let fm = loads_of(&g, &still, &wash0);
            g[p] = gamma0[p];
            for i in 0..3 * np {
                fb[(i, p)] = (fp[i] - fm[i]) / (2.0 * hg);
            }
        }
        // Each panel's force depends on its own dGamma/dt and wash only (linearly):
        // one difference for all panels at once.
        let base = loads_of(&gamma0, &still, &wash0);
        let per_panel = |f: &[f64], h: f64| -> Vec<[f64; 3]> {
            (0..np)
                .map(|p| std::array::from_fn(|k| (f[3 * p + k] - base[3 * p + k]) / h))
                .collect()
        };
        let hd = hg * r.settings.speed / r.settings.ref_chord;
        let d_dgdt = per_panel(&loads_of(&gamma0, &vec![hd; np], &wash0), hd);
        let hw = 1e-3 * r.settings.speed;
        let mut w_tc = wash0.clone();
        w_tc.tc.iter_mut().for_each(|v| *v += hw);
        let d_tc = per_panel(&loads_of(&gamma0, &still, &w_tc), hw);
        let mut w_ts = wash0.clone();
        w_ts.ts.iter_mut().for_each(|v| *v += hw);
        let d_ts = per_panel(&loads_of(&gamma0, &still, &w_ts), hw);
        let fd = Mat::from_fn(
            3 * np,
            np,
            |i, p| if i / 3 == p { d_dgdt[p][i % 3] } else { 0.0 },
        );
        let fw = Mat::from_fn(3 * np, nw, |i, w| {
            let (p, k) = (i / 3, i % 3);
            d_tc[p][k] * wash_rows.tc[w * np + p] + d_ts[p][k] * wash_rows.ts[w * np + p]
        });
        // The direct share of the inputs: the total less what passes through G and D.
        let fbd = &fb + &fd * (1.5 / dt);
        let fu = &fu_total - &fbd * &ku;

        Ok(LinearUvlm {
            dt,
            speed: r.settings.speed,
            density: r.settings.density,
            shapes: ni,
            gamma0,
            forces0,
            corners: panel_corners(&r.dims),
            n_nodes: r.n_nodes,
            wake_source: layout.source,
            wake_row: layout.row,
            te_panels: layout.te_panels,
            wake_column: layout.column,
            wake_younger: layout.younger,
            kw,
            ku,
            fb,
            fd,
            fw,
            fu,
        })
    }

    /// The loads of the discrete steady state at rest at `nodes` with a frozen
    /// prescribed wake of `rows` rows (where the time marching at rest settles; the
    /// reference of [`linearize`](Self::linearize)).
    pub fn steady_loads(
        &self,
        nodes: &[[f64; 3]],
        rows: usize,
    ) -> Result<crate::loads::StepLoads, AeroError> {
        if rows == 0 {
            return Err(AeroError::invalid("wake rows", rows, ">= 1"));
        }
        let zero = vec![[0.0; 3]; self.n_nodes];
        self.check_inputs(0.0, nodes, &zero)?;
        Ok(self.reference(nodes, rows)?.loads)
    }

    /// The steady reference (see the module docs), with the solver left at it:
    /// wake and previous circulations steady, the next step at `t_ref`.
    fn reference(&self, nodes: &[[f64; 3]], rows: usize) -> Result<Reference, AeroError> {
        let zero = vec![[0.0; 3]; self.n_nodes];
        let mut settings = self.settings.clone();
        settings.wake = WakeConfig::Prescribed {
            max_rows: Some(rows),
            shed_fraction: settings.wake.shed_fraction(),
        };
        settings.gust = GustConfig::None;
        settings.age_cache = false;
        let mut r = UvlmSolver::new(settings, self.dims.clone())?;
        // Central differences below.
        r.set_summation(Summation::Direct, Summation::Direct);
        let dt = r.settings.dt;
        let t_ref = rows as f64 * dt;
        let geom = build_geometry(
            &r.dims,
            nodes,
            &zero,
            r.v_inf(),
            dt,
            r.settings.wake.shed_fraction(),
            t_ref,
        )?;
        // The wake geometry the time marching sheds at rest: its shedding and
        // convection, without the solves (the circulations are set below).
        let none = vec![0.0; r.n_panels];
        for n in 0..rows {
            r.advance_wake(&geom, &none, n as f64 * dt)?;
            r.stats.steps += 1;
        }
        r.t_prev = Some(t_ref - dt);
        let wash_rows = r.wake_rows_wash(&geom);
        let layout = WakeLayout::new(&r.dims, rows);
        let lu = r.factor_matrix(&geom, &[], t_ref)?;
        let np = r.n_panels;
        // K1 = Kw P(1): the solve's response to every row of a column at once (all
        // the steady state needs).
        let mut k1 = Mat::<f64>::zeros(np, layout.te_panels.len());
        for (w, &c) in layout.column.iter().enumerate() {
            for p in 0..np {
                k1[(p, c)] -= wash_rows.n[w * np + p];
            }
        }
        lu.solve_in_place(k1.as_mut());

        // The discrete steady state: G0 = Gk + Kw P(1) E G0 with Gk the kinematic solve.
        let v_inf = r.v_inf();
        let mut gk = Mat::from_fn(np, 1, |p, _| {
            let n = [geom.normals.x[p], geom.normals.y[p], geom.normals.z[p]];
            -dot(v_inf, n)
        });
        lu.solve_in_place(gk.as_mut());
        let gamma0 = layout.steady(&k1, &gk);
        for (s, w) in r.wakes.iter_mut().enumerate() {
            let cols = &layout.te_panels[layout.surface_columns[s]..layout.surface_columns[s + 1]];
            w.gamma = (0..rows)
                .flat_map(|_| cols.iter().map(|&p| gamma0[p]))
                .collect();
        }
        r.gamma_prev = Some(gamma0.clone());
        r.gamma_prev2 = Some(gamma0.clone());
        r.last_trial = None;

        let (_, g_ref, loads_ref) = r.solve_at(t_ref, nodes, &zero)?;
        let scale = gamma0
            .iter()
            .fold(r.settings.speed * r.settings.ref_chord * 1e-12, |m, g| {
                m.max(g.abs())
            });
        if let Some(p) = (0..np).find(|&p| (g_ref[p] - gamma0[p]).abs() > 1e-8 * scale) {
            return Err(AeroError::NotSteady {
                panel: p,
                found: g_ref[p],
                expected: gamma0[p],
            });
        }
        let forces0 = flatten(&loads_ref.panel_forces);

        Ok(Reference {
            r,
            geom,
            t_ref,
            wash_rows,
            layout,
            lu,
            gamma0,
            forces0,
            loads: loads_ref,
        })
    }

    /// The wash of every wake ring (unit circulation) on the wing, ring-major
    /// (ring w at w * np + p), surfaces and rows in the wakes' own order.
    fn wake_rows_wash(&self, geom: &crate::lattice::PanelGeometry) -> Wash {
        let mut out = Wash::default();
        for s in 0..self.dims.len() {
            for row in 0..self.wakes[s].rows() {
                let w = self.row_influence(geom, s, row);
                out.n.extend(w.n);
                out.tc.extend(w.tc);
                out.ts.extend(w.ts);
                out.nf.extend(w.nf);
            }
        }
        out
    }
}

/// The steady reference: the solver at it, its geometry, the wake rows' wash, the
/// influence matrix's LU and the steady circulations and loads.
struct Reference {
    r: UvlmSolver,
    geom: crate::lattice::PanelGeometry,
    t_ref: f64,
    wash_rows: Wash,
    layout: WakeLayout,
    lu: faer::linalg::solvers::PartialPivLu<f64>,
    gamma0: Vec<f64>,
    forces0: Vec<f64>,
    loads: crate::loads::StepLoads,
}

/// Where each wake ring comes from: its trailing-edge panel, its row and its column.
struct WakeLayout {
    source: Vec<usize>,
    row: Vec<usize>,
    column: Vec<usize>,
    younger: Vec<Option<usize>>,
    te_panels: Vec<usize>,
    /// Start of each surface's columns in `te_panels` (one past the end last).
    surface_columns: Vec<usize>,
}

impl WakeLayout {
    fn new(dims: &[SurfaceDims], rows: usize) -> Self {
        let mut out = WakeLayout {
            source: vec![],
            row: vec![],
            column: vec![],
            younger: vec![],
            te_panels: vec![],
            surface_columns: vec![0],
        };
        let mut poff = 0;
        for d in dims {
            let c0 = out.te_panels.len();
            let te0 = poff + (d.nc - 1) * d.ns;
            out.te_panels.extend(te0..te0 + d.ns);
            for k in 0..rows {
                for j in 0..d.ns {
                    out.source.push(te0 + j);
                    out.row.push(k);
                    out.column.push(c0 + j);
                    let w = out.source.len() - 1;
                    out.younger.push((k > 0).then(|| w - d.ns));
                }
            }
            out.surface_columns.push(out.te_panels.len());
            poff += d.panels();
        }
        out
    }

    /// The steady circulations G0 = Gk + K1 E G0 (K1 = Kw P(1)), reduced to the
    /// trailing edge.
    fn steady(&self, k1: &Mat<f64>, gk: &Mat<f64>) -> Vec<f64> {
        let (np, nt) = (k1.nrows(), self.te_panels.len());
        let a = Mat::from_fn(nt, nt, |i, j| {
            f64::from(u8::from(i == j)) - k1[(self.te_panels[i], j)]
        });
        let b = Mat::from_fn(nt, 1, |i, _| gk[(self.te_panels[i], 0)]);
        let te = a.partial_piv_lu().solve(&b);
        (0..np)
            .map(|p| gk[(p, 0)] + (0..nt).map(|c| k1[(p, c)] * te[(c, 0)]).sum::<f64>())
            .collect()
    }
}

fn flatten(v: &[[f64; 3]]) -> Vec<f64> {
    v.iter().flatten().copied().collect()
}

fn add3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn matvec(a: &Mat<f64>, x: &[f64], y: &mut [f64]) {
    for j in 0..a.ncols() {
        let xj = x[j];
        if xj != 0.0 {
            for i in 0..a.nrows() {
                y[i] += a[(i, j)] * xj;
            }
        }
    }
}

impl LinearUvlm {
    /// Number of panels.
    pub fn panels(&self) -> usize {
        self.gamma0.len()
    }
    /// Number of wake rings (states besides the two bound-circulation histories).
    pub fn wake_rings(&self) -> usize {
        self.wake_source.len()
    }
    /// Number of states.
    pub fn states(&self) -> usize {
        self.wake_rings() + 2 * self.panels()
    }

    /// The reference state (all deviations zero).
    pub fn rest(&self) -> LinearState {
        LinearState {
            wake: vec![0.0; self.wake_rings()],
            g1: vec![0.0; self.panels()],
            g2: vec![0.0; self.panels()],
        }
    }

    /// Set state component `k` (wake rings, then G1, then G2) of `x` to `v`.
    pub fn set_state(&self, x: &mut LinearState, k: usize, v: f64) {
        let (nw, np) = (self.wake_rings(), self.panels());
        if k < nw {
            x.wake[k] = v;
        } else if k < nw + np {
            x.g1[k - nw] = v;
        } else {
            x.g2[k - nw - np] = v;
        }
    }

    /// The state as one vector: wake rings, then G1, then G2.
    pub fn state_vector(&self, x: &LinearState) -> Vec<f64> {
        x.wake.iter().chain(&x.g1).chain(&x.g2).copied().collect()
    }

    /// One step: the panel force deviations (3 per panel) for inputs `u` (amplitudes,
    /// then rates, of the shapes), advancing `x` to the next step.
    pub fn step(&self, x: &mut LinearState, u: &[f64]) -> Vec<f64> {
        let np = self.panels();
        let mut g = vec![0.0; np];
        matvec(&self.kw, &x.wake, &mut g);
        matvec(&self.ku, u, &mut g);
        let d: Vec<f64> = (0..np)
            .map(|p| (3.0 * g[p] - 4.0 * x.g1[p] + x.g2[p]) / (2.0 * self.dt))
            .collect();
        let mut f = vec![0.0; 3 * np];
        matvec(&self.fb, &g, &mut f);
        matvec(&self.fd, &d, &mut f);
        matvec(&self.fw, &x.wake, &mut f);
        matvec(&self.fu, u, &mut f);
        // Rings age by one row; the youngest row takes the trailing-edge circulations.
        let aged: Vec<f64> = (0..self.wake_rings())
            .map(|w| match self.wake_younger[w] {
                Some(y) => x.wake[y],
                None => g[self.wake_source[w]],
            })
            .collect();
        x.wake = aged;
        x.g2 = std::mem::replace(&mut x.g1, g);
        f
    }

    /// Node forces of panel forces `f` (3 per panel), distributed as the solver does.
    pub fn node_forces(&self, f: &[f64]) -> Vec<[f64; 3]> {
        let mut out = vec![[0.0; 3]; self.n_nodes];
        for (p, corners) in self.corners.iter().enumerate() {
            for (c, w) in corners.iter().zip(FORCE_WEIGHTS) {
                for k in 0..3 {
                    out[*c][k] += w * f[3 * p + k];
                }
            }
        }
        out
    }

    /// The generalized forces of these node displacement shapes per panel force:
    /// row k, column 3p + c is the displacement of panel p's force point along c
    /// for unit amplitude of shape k (the virtual work of the distributed forces).
    pub fn panel_projection(&self, shapes: &[Vec<[f64; 3]>]) -> Mat<f64> {
        let np = self.panels();
        Mat::from_fn(shapes.len(), 3 * np, |k, i| {
            let (p, c) = (i / 3, i % 3);
            self.corners[p]
                .iter()
                .zip(FORCE_WEIGHTS)
                .map(|(n, w)| w * shapes[k][*n][c])
                .sum()
        })
    }

    /// The model reduced to generalized forces of the shapes `outputs` (usually the
    /// input shapes), ready for transfer functions at any complex z.
    pub fn project(&self, outputs: &[Vec<[f64; 3]>]) -> ModalAero {
        let phi = self.panel_projection(outputs);
        let pb = &phi * &self.fb;
        let pd = &phi * &self.fd;
        let te = |m: &Mat<f64>| {
            Mat::from_fn(self.te_panels.len(), m.ncols(), |i, j| {
                m[(self.te_panels[i], j)]
            })
        };
        ModalAero {
            dt: self.dt,
            speed: self.speed,
            density: self.density,
            shapes: self.shapes,
            direct_b: &pb * &self.ku,
            direct_d: &pd * &self.ku,
            direct_u: &phi * &self.fu,
            wake_b: &pb * &self.kw + &phi * &self.fw,
            wake_d: &pd * &self.kw,
            te_kw: te(&self.kw),
            te_ku: te(&self.ku),
            wake_row: self.wake_row.clone(),
            wake_column: self.wake_column.clone(),
        }
    }
}

/// A [`LinearUvlm`] reduced to the generalized forces of chosen shapes: the
/// discrete transfer function H(z) from (amplitudes, rates) to generalized forces,
/// with the wake eliminated exactly (a geometric series over its rows).
#[derive(Debug, Clone)]
pub struct ModalAero {
    /// Aero step of the model, s.
    pub dt: f64,
    /// Speed of the model, m/s.
    pub speed: f64,
    /// Density of the model, kg/m^3.
    pub density: f64,
    /// Number of input shapes.
    pub shapes: usize,
    direct_b: Mat<f64>,
    direct_d: Mat<f64>,
    direct_u: Mat<f64>,
    wake_b: Mat<f64>,
    wake_d: Mat<f64>,
    te_kw: Mat<f64>,
    te_ku: Mat<f64>,
    wake_row: Vec<usize>,
    wake_column: Vec<usize>,
}

impl ModalAero {
    /// H(z): generalized forces (rows: output shapes) per input (columns: amplitudes,
    /// then rates) for motions ~ z^n, at `speed` and `density`, the aero step scaled
    /// to keep the wake panels' length (dt = dt_model U_model / U).
    pub fn transfer(&self, z: c64, speed: f64, density: f64) -> Mat<c64> {
        let s = speed / self.speed;
        let rho = density / self.density;
        let dt = self.dt / s;
        let zi = z.inv();
        let cz = (c64::new(3.0, 0.0) - zi * 4.0 + zi * zi) / (2.0 * dt);
        let rows = self.wake_row.iter().copied().max().map_or(0, |m| m + 1);
        let mut pow = Vec::with_capacity(rows);
        let mut zk = zi;
        for _ in 0..rows {
            pow.push(zk);
            zk *= zi;
        }
        let nt = self.te_kw.nrows();
        let ni = self.shapes;
        // Input scaling of the reduced-time invariance: amplitude columns carry U.
        let cu = |j: usize| if j < ni { s } else { 1.0 };
        let aged = |m: &Mat<f64>| -> Mat<c64> {
            let mut out = Mat::<c64>::zeros(m.nrows(), nt);
            for (w, (&k, &c)) in self.wake_row.iter().zip(&self.wake_column).enumerate() {
                let f = pow[k];
                for i in 0..m.nrows() {
                    out[(i, c)] += f * m[(i, w)];
                }
            }
            out
        };
        let ekp = aged(&self.te_kw);
        let a = Mat::<c64>::from_fn(nt, nt, |i, j| {
            let e = if i == j {
                c64::new(1.0, 0.0)
            } else {
                c64::new(0.0, 0.0)
            };
            e - ekp[(i, j)]
        });
        let b = Mat::<c64>::from_fn(nt, 2 * ni, |i, j| c64::new(self.te_ku[(i, j)] * cu(j), 0.0));
        let g = a.partial_piv_lu().solve(&b);
        let wb = aged(&self.wake_b);
        let wd = aged(&self.wake_d);
        let nm = self.direct_b.nrows();
        let wake = Mat::<c64>::from_fn(nm, nt, |i, c| wb[(i, c)] * s + wd[(i, c)] * cz);
        let through_wake = &wake * &g;
        Mat::<c64>::from_fn(nm, 2 * ni, |i, j| {
            let fu = if j < ni { s * s } else { s };
            let direct = (self.direct_b[(i, j)] * s + self.direct_d[(i, j)] * cz) * cu(j)
                + self.direct_u[(i, j)] * fu;
            (direct + through_wake[(i, j)]) * rho
        })
    }
}
