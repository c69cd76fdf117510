//! Vortex-ring lattice of the lifting surfaces: rings, collocation points, normals,
//! unique segments with their ring incidences, and mirror images.
//!
//! Rings (Katz & Plotkin 12.3, 13.12): ring node (i, j) lies on the quarter chord of
//! lattice panel (i, j), r_ij = P_ij + 0.25 (P_i+1,j - P_ij), for i < nc; the trailing
//! ring line (i = nc) lies behind the trailing edge at `shed_fraction` of the trailing
//! edge's travel relative to the air in one step, r_nc,j = P_nc,j + f (V_inf - v_nc,j) dt.
//! Collocation point: three-quarter chord, mid-span of the lattice panel (bilinear point
//! xi = 0.75, eta = 0.5). Normal: cross product of the panel diagonals.
//! Ring (i, j) runs (i, j) -> (i, j+1) -> (i+1, j+1) -> (i+1, j); positive circulation
//! gives positive lift for a wing whose chord runs along +x and span along +y.

use crate::error::AeroError;
use crate::kernels::{Points, Segments, Velocities};

/// Size of one surface's lattice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SurfaceDims {
    /// Chordwise panels.
    pub nc: usize,
    /// Spanwise panels.
    pub ns: usize,
}

impl SurfaceDims {
    /// Number of lattice nodes, (nc + 1)(ns + 1).
    pub fn nodes(&self) -> usize {
        (self.nc + 1) * (self.ns + 1)
    }
    /// Number of panels, nc ns.
    pub fn panels(&self) -> usize {
        self.nc * self.ns
    }
}

/// Geometry of all panels of all surfaces at one step (global panel order: surfaces in
/// sequence, panels `i * ns + j` within each).
#[derive(Debug, Clone, Default)]
pub struct PanelGeometry {
    /// Ring nodes of every surface, (nc + 1)(ns + 1) per surface, same order as the
    /// lattice nodes.
    pub ring_nodes: Vec<[f64; 3]>,
    /// Collocation points.
    pub colloc: Points,
    /// Unit normals (SoA, one per collocation point).
    pub normals: Points,
    /// Lattice velocity at the collocation points, m/s.
    pub colloc_vel: Vec<[f64; 3]>,
    /// Panel areas, m^2.
    pub area: Vec<f64>,
    /// Chordwise unit tangents (leading- to trailing-edge mid points).
    pub tau_c: Vec<[f64; 3]>,
    /// Chordwise panel lengths, m.
    pub dc: Vec<f64>,
    /// Spanwise unit tangents (along the ring's leading segment).
    pub tau_s: Vec<[f64; 3]>,
    /// Spanwise panel widths (ring leading segment length), m.
    pub ds: Vec<f64>,
    /// Force application points: bilinear point xi = 0.25, eta = 0.5 of the panel (the
    /// midpoint of the ring's leading, bound segment for a plane panel).
    pub force_point: Vec<[f64; 3]>,
}

impl PanelGeometry {
    /// Collocation points followed by the force points (2 x panels), where induced
    /// velocities are evaluated.
    pub fn eval_points(&self) -> Points {
        let mut p = self.colloc.clone();
        for q in &self.force_point {
            p.push(*q);
        }
        p
    }
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub(crate) fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Bilinear point of the quadrilateral (p00, p01, p11, p10) at chordwise xi, spanwise eta.
pub(crate) fn bilinear(p: [[f64; 3]; 4], xi: f64, eta: f64) -> [f64; 3] {
    // p = [(i,j), (i,j+1), (i+1,j+1), (i+1,j)]
    let w = [
        (1.0 - xi) * (1.0 - eta),
        (1.0 - xi) * eta,
        xi * eta,
        xi * (1.0 - eta),
    ];
    let mut out = [0.0; 3];
    for k in 0..4 {
        for d in 0..3 {
            out[d] += w[k] * p[k][d];
        }
    }
    out
}

/// Bilinear weights of the four corners [(i,j), (i,j+1), (i+1,j+1), (i+1,j)] at the
/// force point (xi = 0.25, eta = 0.5).
pub const FORCE_WEIGHTS: [f64; 4] = [0.375, 0.375, 0.125, 0.125];

/// Build the panel geometry from lattice nodes and velocities.
#[allow(clippy::too_many_arguments)]
pub fn build_geometry(
    dims: &[SurfaceDims],
    nodes: &[[f64; 3]],
    node_vel: &[[f64; 3]],
    v_inf: [f64; 3],
    dt: f64,
    shed_fraction: f64,
    time: f64,
) -> Result<PanelGeometry, AeroError> {
    let mut g = PanelGeometry::default();
    let mut off = 0;
    let mut panel = 0;
    for d in dims {
        let nn = d.ns + 1;
        let node = |i: usize, j: usize| nodes[off + i * nn + j];
        let vel = |i: usize, j: usize| node_vel[off + i * nn + j];
        for i in 0..=d.nc {
            for j in 0..nn {
                let r = if i < d.nc {
                    add(node(i, j), scale(sub(node(i + 1, j), node(i, j)), 0.25))
                } else {
                    let rel = sub(v_inf, vel(i, j));
                    add(node(i, j), scale(rel, shed_fraction * dt))
                };
                g.ring_nodes.push(r);
            }
        }
        for i in 0..d.nc {
            for j in 0..d.ns {
                let p = [
                    node(i, j),
                    node(i, j + 1),
                    node(i + 1, j + 1),
                    node(i + 1, j),
                ];
                let v = [vel(i, j), vel(i, j + 1), vel(i + 1, j + 1), vel(i + 1, j)];
                let d1 = sub(p[2], p[0]);
                let d2 = sub(p[1], p[3]);
                let nvec = cross(d1, d2);
                let nlen = norm(nvec);
                let area = 0.5 * nlen;
                let le_mid = scale(add(p[0], p[1]), 0.5);
                let te_mid = scale(add(p[2], p[3]), 0.5);
                let chord = sub(te_mid, le_mid);
                let dc = norm(chord);
                let ra = g.ring_nodes[off + i * nn + j];
                let rb = g.ring_nodes[off + i * nn + j + 1];
                let span = sub(rb, ra);
                let ds = norm(span);
                let ok = area.is_finite() && area > 0.0 && dc > 0.0 && ds > 0.0;
                if !ok {
                    return Err(AeroError::DegeneratePanel { panel, area, time });
                }
                let n = scale(nvec, 1.0 / nlen);
                g.colloc.push(bilinear(p, 0.75, 0.5));
                g.normals.push(n);
                g.colloc_vel.push(bilinear(v, 0.75, 0.5));
                g.area.push(area);
                g.tau_c.push(scale(chord, 1.0 / dc));
                g.dc.push(dc);
                g.tau_s.push(scale(span, 1.0 / ds));
                g.ds.push(ds);
                g.force_point.push(bilinear(p, 0.25, 0.5));
                panel += 1;
            }
        }
        off += d.nodes();
    }
    Ok(g)
}

/// Segment incidence: segment `seg` enters ring `ring` with sign `sign`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Incidence {
    /// Ring index (caller's numbering).
    pub ring: usize,
    /// +1 or -1.
    pub sign: f64,
}

/// Unique segments of a grid of rings (rows x cols rings on a (rows+1) x (cols+1) node
/// grid, ring (i, j) = (i,j) -> (i,j+1) -> (i+1,j+1) -> (i+1,j)), calling
/// `emit(a, b, incidences)` once per segment. Ring numbers are `i * cols + j`.
pub fn grid_segments(
    grid: &[[f64; 3]],
    rows: usize,
    cols: usize,
    mut emit: impl FnMut([f64; 3], [f64; 3], &[Incidence]),
) {
    let nn = cols + 1;
    let mut inc: Vec<Incidence> = Vec::with_capacity(2);
    // Spanwise segments on node row i: (i, j) -> (i, j+1).
    for i in 0..=rows {
        for j in 0..cols {
            inc.clear();
            if i < rows {
                inc.push(Incidence {
                    ring: i * cols + j,
                    sign: 1.0,
                });
            }
            if i >= 1 {
                inc.push(Incidence {
                    ring: (i - 1) * cols + j,
                    sign: -1.0,
                });
            }
            emit(grid[i * nn + j], grid[i * nn + j + 1], &inc);
        }
    }
    // Chordwise segments on node column j: (i, j) -> (i+1, j).
    for i in 0..rows {
        for j in 0..=cols {
            inc.clear();
            if j >= 1 {
                inc.push(Incidence {
                    ring: i * cols + j - 1,
                    sign: 1.0,
                });
            }
            if j < cols {
                inc.push(Incidence {
                    ring: i * cols + j,
                    sign: -1.0,
                });
            }
            emit(grid[i * nn + j], grid[(i + 1) * nn + j], &inc);
        }
    }
}

/// Mirror images: component-wise sign vectors M (the identity first). The velocity of
/// the mirrored system at x is M v(M x) (a reflected segment carries -Gamma, so the
/// normal velocity on each mirror plane vanishes).
#[derive(Debug, Clone, PartialEq)]
pub struct Mirrors(pub Vec<[f64; 3]>);

impl Mirrors {
    /// Mirrors for a ground plane z = 0 and/or a symmetry plane y = 0.
    pub fn new(ground: bool, symmetry: bool) -> Self {
        let mut m = vec![[1.0, 1.0, 1.0]];
        if ground {
            m.push([1.0, 1.0, -1.0]);
        }
        if symmetry {
            m.push([1.0, -1.0, 1.0]);
        }
        if ground && symmetry {
            m.push([1.0, -1.0, -1.0]);
        }
        Mirrors(m)
    }

    /// Points repeated once per mirror (mirrored).
    pub fn extend_points(&self, p: &Points) -> Points {
        let mut out = Points::default();
        for m in &self.0 {
            out.x.extend(p.x.iter().map(|v| v * m[0]));
            out.y.extend(p.y.iter().map(|v| v * m[1]));
            out.z.extend(p.z.iter().map(|v| v * m[2]));
        }
        out
    }

    /// Fold velocities at extended points back: v(x) = sum_m M v_ext(M x).
    /// `skip_identity` leaves out the real system (images only).
    pub fn fold(&self, ext: &Velocities, n: usize, skip_identity: bool) -> Velocities {
        let mut out = Velocities::zeros(n);
        for (k, m) in self.0.iter().enumerate() {
            if skip_identity && k == 0 {
                continue;
            }
            let b = k * n;
            for p in 0..n {
                out.u[p] += m[0] * ext.u[b + p];
                out.v[p] += m[1] * ext.v[b + p];
                out.w[p] += m[2] * ext.w[b + p];
            }
        }
        out
    }
}

/// Velocity induced at `pts` by `seg` and its images, summed as `summation` says.
/// With `images_only` the real segments' own contribution is left out.
pub fn velocity_with_images(
    summation: crate::summation::Summation,
    core: crate::kernels::Core,
    seg: &Segments,
    pts: &Points,
    mirrors: &Mirrors,
    images_only: bool,
) -> Velocities {
    let n = pts.len();
    if images_only && mirrors.0.len() == 1 {
        return Velocities::zeros(n);
    }
    let used = if images_only {
        Mirrors(mirrors.0[1..].to_vec())
    } else {
        mirrors.clone()
    };
    let ext = used.extend_points(pts);
    let mut v = Velocities::zeros(ext.len());
    crate::summation::velocity_sum_mirrored(summation, core, seg, &ext, used.0.len(), &mut v);
    used.fold(&v, n, false)
}
