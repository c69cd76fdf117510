//! Panel loads from the unsteady Bernoulli equation (Katz & Plotkin 13.12, eq. 13.150-13.153).
//!
//! Per panel (i, j):
//!
//! ```text
//! dp = rho [ (V . tau_c)(G_ij - G_i-1,j)/dc + (V . tau_s)(G_i,j+1 - G_i,j-1)/(2 ds) + dG_ij/dt ]
//! F  = dp dS n                                 (panel force, N)
//! D  = rho [ -(w_tr . n)(G_ij - G_i-1,j) ds + dG_ij/dt dS n_x ]   (induced drag, N)
//! ```
//!
//! V is the local velocity relative to the panel excluding the wing's own bound rings:
//! free stream + gust - lattice velocity + wake-induced + image-induced (Katz & Plotkin use
//! the kinematic and wake-induced velocity; the images of the wing belong to the same
//! "external" field and are added here). The spanwise term uses a central difference
//! (zero circulation beyond the tips; the mirror value at a symmetry plane).
//! Induced drag follows Katz & Plotkin's induced-downwash approach (their eq. 13.153), with
//! the downwash w_tr taken where the Kutta-Joukowski force acts — at the midpoint of the
//! panel's bound (leading ring) segment — and induced by the trailing system only: the
//! wake, the wing's chordwise segments and trailing ring line, and their images. (At the
//! three-quarter-chord collocation points, as in the book, the drag depends strongly on
//! nc: span efficiency 0.64 at nc = 1 to 0.97 at nc = 16 for A = 4.) The pressure-force
//! x component is reported separately.

use crate::lattice::{cross, sub, PanelGeometry, SurfaceDims, FORCE_WEIGHTS};

/// Loads of one spanwise strip (one column of panels), N and N m.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StripLoads {
    /// Surface index.
    pub surface: usize,
    /// Spanwise column j.
    pub column: usize,
    /// Mean y of the strip's force points, m.
    pub y: f64,
    /// Strip area, m^2.
    pub area: f64,
    /// Lift (z force), N.
    pub lift: f64,
    /// Induced drag (Katz & Plotkin), N.
    pub induced_drag: f64,
    /// Side force (y), N.
    pub side_force: f64,
    /// Pitching moment about the reference point (y component), N m.
    pub pitching_moment: f64,
    /// Sectional lift coefficient lift / (q area).
    pub cl: f64,
    /// Sectional induced-drag coefficient.
    pub cd: f64,
}

/// Everything the solver returns for one step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepLoads {
    /// Time of the step, s.
    pub time: f64,
    /// Ring circulations, global panel order, m^2/s.
    pub gamma: Vec<f64>,
    /// Pressure jump per panel (positive: force along +n), Pa.
    pub delta_p: Vec<f64>,
    /// Panel force vectors, N, inertial frame.
    pub panel_forces: Vec<[f64; 3]>,
    /// Application points of the panel forces (quarter chord, mid span of the panel), m.
    pub panel_points: Vec<[f64; 3]>,
    /// Panel forces distributed to the lattice nodes with bilinear weights at the
    /// application point (0.375, 0.375 to the leading corners, 0.125, 0.125 to the
    /// trailing ones): total force and moment are preserved exactly. Node order as the
    /// input nodes.
    pub node_forces: Vec<[f64; 3]>,
    /// The share of `node_forces` from the unsteady term rho dGamma/dt of the
    /// pressure jump (the added-mass and circulation-rate part), distributed alike.
    pub node_forces_unsteady: Vec<[f64; 3]>,
    /// Total force of the modelled surfaces (doubled, side force zeroed, under symmetry), N.
    pub force: [f64; 3],
    /// Total moment about the reference point, N m (symmetry as for `force`).
    pub moment: [f64; 3],
    /// Lift (z component of `force`), N.
    pub lift: f64,
    /// Induced drag (Katz & Plotkin induced-downwash approach), N.
    pub induced_drag: f64,
    /// x component of the summed panel pressure forces, N (includes the missing
    /// leading-edge suction, so it is not the induced drag).
    pub pressure_drag: f64,
    /// Side force (y component), N.
    pub side_force: f64,
    /// Pitching moment (y component of `moment`, nose up positive), N m.
    pub pitching_moment: f64,
    /// Lift coefficient.
    pub cl: f64,
    /// Induced-drag coefficient.
    pub cdi: f64,
    /// Side-force coefficient.
    pub cy: f64,
    /// Pitching-moment coefficient about the reference point.
    pub cm: f64,
    /// Per-strip loads.
    pub strips: Vec<StripLoads>,
}

/// Reference data for the loads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadRefs {
    /// Density, kg/m^3.
    pub density: f64,
    /// Free-stream speed, m/s.
    pub speed: f64,
    /// Reference area, m^2.
    pub area: f64,
    /// Reference chord, m.
    pub chord: f64,
    /// Moment reference point, m.
    pub moment_ref: [f64; 3],
    /// Symmetry plane y = 0 (totals doubled).
    pub symmetry: bool,
}

/// The lattice nodes at the corners of panel (i, j) of a surface whose nodes start at
/// `noff` with `nn` nodes per chordwise line: [(i,j), (i,j+1), (i+1,j+1), (i+1,j)], the
/// order of [`FORCE_WEIGHTS`].
pub fn ring_corners(noff: usize, nn: usize, i: usize, j: usize) -> [usize; 4] {
    [
        noff + i * nn + j,
        noff + i * nn + j + 1,
        noff + (i + 1) * nn + j + 1,
        noff + (i + 1) * nn + j,
    ]
}

/// The corner nodes of every panel, global panel order (see [`ring_corners`]).
pub fn panel_corners(dims: &[SurfaceDims]) -> Vec<[usize; 4]> {
    let mut out = Vec::new();
    let mut noff = 0;
    for d in dims {
        for i in 0..d.nc {
            for j in 0..d.ns {
                out.push(ring_corners(noff, d.ns + 1, i, j));
            }
        }
        noff += d.nodes();
    }
    out
}

/// Loads from circulations and local velocities (see module docs): `v_tc`, `v_ts` are the
/// local velocity's components along tau_c and tau_s at the collocation points, `w_tr`
/// the trailing-system velocity normal to the panel at the force points.
#[allow(clippy::too_many_arguments)]
pub fn compute_loads(
    refs: &LoadRefs,
    dims: &[SurfaceDims],
    geom: &PanelGeometry,
    gamma: &[f64],
    dgamma_dt: &[f64],
    v_tc: &[f64],
    v_ts: &[f64],
    w_tr: &[f64],
    time: f64,
) -> StepLoads {
    let np = gamma.len();
    let rho = refs.density;
    let q = 0.5 * rho * refs.speed * refs.speed;
    let nnodes: usize = dims.iter().map(|d| d.nodes()).sum();
    let mut out = StepLoads {
        time,
        gamma: gamma.to_vec(),
        delta_p: vec![0.0; np],
        panel_forces: vec![[0.0; 3]; np],
        panel_points: geom.force_point.clone(),
        node_forces: vec![[0.0; 3]; nnodes],
        node_forces_unsteady: vec![[0.0; 3]; nnodes],
        ..Default::default()
    };
    let mut poff = 0;
    let mut noff = 0;
    let mut drag_total = 0.0;
    let mut fsum = [0.0; 3];
    let mut msum = [0.0; 3];
    for (si, d) in dims.iter().enumerate() {
        let nn = d.ns + 1;
        let g = |i: usize, j: isize| -> f64 {
            if j < 0 {
                if refs.symmetry {
                    gamma[poff + i * d.ns]
                } else {
                    0.0
                }
            } else if j as usize >= d.ns {
                0.0
            } else {
                gamma[poff + i * d.ns + j as usize]
            }
        };
        let mut strips: Vec<StripLoads> = (0..d.ns)
            .map(|j| StripLoads {
                surface: si,
                column: j,
                ..Default::default()
            })
            .collect();
        for i in 0..d.nc {
            for j in 0..d.ns {
                let p = poff + i * d.ns + j;
                let gij = gamma[p];
                let dgc = if i == 0 { gij } else { gij - gamma[p - d.ns] };
                let dgs = 0.5 * (g(i, j as isize + 1) - g(i, j as isize - 1));
                let n = [geom.normals.x[p], geom.normals.y[p], geom.normals.z[p]];
                let dp =
                    rho * (v_tc[p] * dgc / geom.dc[p] + v_ts[p] * dgs / geom.ds[p] + dgamma_dt[p]);
                let f = [
                    dp * geom.area[p] * n[0],
                    dp * geom.area[p] * n[1],
                    dp * geom.area[p] * n[2],
                ];
                let w_tr = w_tr[p];
                let drag = rho * (-w_tr * dgc * geom.ds[p] + dgamma_dt[p] * geom.area[p] * n[0]);
                let r = sub(geom.force_point[p], refs.moment_ref);
                let m = cross(r, f);
                out.delta_p[p] = dp;
                out.panel_forces[p] = f;
                for k in 0..3 {
                    fsum[k] += f[k];
                    msum[k] += m[k];
                }
                drag_total += drag;
                let st = &mut strips[j];
                st.area += geom.area[p];
                st.lift += f[2];
                st.side_force += f[1];
                st.induced_drag += drag;
                st.pitching_moment += m[1];
                st.y += geom.force_point[p][1] / d.nc as f64;
                let corners = ring_corners(noff, nn, i, j);
                let du = rho * dgamma_dt[p] * geom.area[p];
                for (c, w) in corners.iter().zip(FORCE_WEIGHTS) {
                    for k in 0..3 {
                        out.node_forces[*c][k] += w * f[k];
                        out.node_forces_unsteady[*c][k] += w * du * n[k];
                    }
                }
            }
        }
        for st in &mut strips {
            st.cl = st.lift / (q * st.area);
            st.cd = st.induced_drag / (q * st.area);
        }
        out.strips.extend(strips);
        poff += d.panels();
        noff += d.nodes();
    }
    out.pressure_drag = fsum[0];
    if refs.symmetry {
        fsum = [2.0 * fsum[0], 0.0, 2.0 * fsum[2]];
        msum = [0.0, 2.0 * msum[1], 0.0];
        drag_total *= 2.0;
        out.pressure_drag *= 2.0;
    }
    out.force = fsum;
    out.moment = msum;
    out.lift = fsum[2];
    out.side_force = fsum[1];
    out.induced_drag = drag_total;
    out.pitching_moment = msum[1];
    out.cl = fsum[2] / (q * refs.area);
    out.cy = fsum[1] / (q * refs.area);
    out.cdi = drag_total / (q * refs.area);
    out.cm = msum[1] / (q * refs.area * refs.chord);
    out
}
