//! Planform meshing: lattice nodes of a lifting surface.
//!
//! Node ordering (used everywhere, including [`crate::UvlmSolver::step`]):
//! node (i, j) with i = 0..=nc chordwise (leading edge to trailing edge) and
//! j = 0..=ns spanwise (increasing y, left tip to right tip) is at index
//! `i * (ns + 1) + j`. Panel (i, j), i < nc, j < ns, has index `i * ns + j` and the
//! corners (i, j), (i, j+1), (i+1, j+1), (i+1, j).

pub use crate::config::chord_at;
use crate::config::{AeroConfig, CamberConfig, Spacing};
use crate::error::AeroError;

/// Lattice of one surface: (nc + 1) x (ns + 1) nodes, chordwise-major (see module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Chordwise panels.
    pub nc: usize,
    /// Spanwise panels.
    pub ns: usize,
    /// Node positions, m, index `i * (ns + 1) + j`.
    pub nodes: Vec<[f64; 3]>,
}

impl Mesh {
    /// Index of node (i, j).
    pub fn node_index(&self, i: usize, j: usize) -> usize {
        i * (self.ns + 1) + j
    }

    /// The shortest panel edge, m: the length scale of the lattice.
    pub fn smallest_edge(&self) -> f64 {
        let len = |a: usize, b: usize| {
            let (p, q) = (self.nodes[a], self.nodes[b]);
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        };
        let mut shortest = f64::INFINITY;
        for i in 0..=self.nc {
            for j in 0..=self.ns {
                if i < self.nc {
                    shortest = shortest.min(len(self.node_index(i, j), self.node_index(i + 1, j)));
                }
                if j < self.ns {
                    shortest = shortest.min(len(self.node_index(i, j), self.node_index(i, j + 1)));
                }
            }
        }
        shortest
    }
}

/// NACA 4-digit mean line z_c / c at xi = x / c (Abbott & von Doenhoff, sec. 6.4).
pub fn naca4_camber(m: f64, p: f64, xi: f64) -> f64 {
    if m == 0.0 {
        return 0.0;
    }
    if xi < p {
        m / (p * p) * (2.0 * p * xi - xi * xi)
    } else {
        m / ((1.0 - p) * (1.0 - p)) * ((1.0 - 2.0 * p) + 2.0 * p * xi - xi * xi)
    }
}

fn spacing(n: usize, kind: Spacing) -> Vec<f64> {
    (0..=n)
        .map(|i| {
            let t = i as f64 / n as f64;
            match kind {
                Spacing::Uniform => t,
                Spacing::Cosine => 0.5 * (1.0 - (std::f64::consts::PI * t).cos()),
            }
        })
        .collect()
}

/// The root pitch-axis point (incidence and pitch-motion pivot, default moment
/// reference), m, including the ground height offset.
pub fn root_pitch_point(cfg: &AeroConfig) -> [f64; 3] {
    let s = &cfg.surface;
    let c0 = chord_at(&s.chord, 0.0);
    let zoff = cfg.ground.as_ref().map_or(0.0, |g| g.height);
    [
        s.origin[0] + s.pitch_axis * c0,
        s.origin[1],
        s.origin[2] + zoff,
    ]
}

/// Build the lattice of the configured surface at t = 0 (incidence applied, ground
/// height added).
pub fn build_mesh(cfg: &AeroConfig) -> Result<Mesh, AeroError> {
    let s = &cfg.surface;
    if s.nc < 1 {
        return Err(AeroError::invalid("surface.nc", s.nc, ">= 1"));
    }
    if s.ns < 1 {
        return Err(AeroError::invalid("surface.ns", s.ns, ">= 1"));
    }
    let half = 0.5 * s.span;
    let xi = spacing(s.nc, s.chord_spacing);
    // Spanwise stations in y.
    let ys: Vec<f64> = if s.symmetry {
        // Right half only; cosine clusters at the tip (half-cosine).
        (0..=s.ns)
            .map(|j| {
                let t = j as f64 / s.ns as f64;
                match s.span_spacing {
                    Spacing::Uniform => half * t,
                    Spacing::Cosine => half * (0.5 * std::f64::consts::PI * t).sin(),
                }
            })
            .collect()
    } else {
        spacing(s.ns, s.span_spacing)
            .into_iter()
            .map(|t| -half + s.span * t)
            .collect()
    };
    let zoff = cfg.ground.as_ref().map_or(0.0, |g| g.height);
    let tan_sweep = s.sweep_deg.to_radians().tan();
    let tan_dih = s.dihedral_deg.to_radians().tan();
    let mut nodes = Vec::with_capacity((s.nc + 1) * (s.ns + 1));
    for &x_frac in &xi {
        for &y in &ys {
            let eta = (y.abs() / half).min(1.0);
            let c = chord_at(&s.chord, eta);
            let x_le = y.abs() * tan_sweep;
            let zc = match s.camber {
                CamberConfig::Flat => 0.0,
                CamberConfig::Naca4 {
                    max_camber,
                    position,
                } => naca4_camber(max_camber, position, x_frac) * c,
            };
            let theta = (s.incidence_deg + s.twist_tip_deg * eta).to_radians();
            let pivot_x = x_le + s.pitch_axis * c;
            let dx = x_le + x_frac * c - pivot_x;
            let dz = zc;
            // Nose-up rotation about +y: x' = dx cos + dz sin, z' = -dx sin + dz cos.
            let (sn, cs) = theta.sin_cos();
            let x = pivot_x + dx * cs + dz * sn;
            let z = -dx * sn + dz * cs + y.abs() * tan_dih;
            nodes.push([s.origin[0] + x, s.origin[1] + y, s.origin[2] + z + zoff]);
        }
    }
    Ok(Mesh {
        nc: s.nc,
        ns: s.ns,
        nodes,
    })
}

/// Automatic time step: the length of the trailing-edge chordwise panel at the root
/// divided by U, so that the newest wake panel matches it (Katz & Plotkin 13.12).
pub fn auto_dt(cfg: &AeroConfig) -> f64 {
    let s = &cfg.surface;
    let n = s.nc.max(1);
    let xi = spacing(n, s.chord_spacing);
    let c0 = chord_at(&s.chord, 0.0);
    (xi[n] - xi[n - 1]) * c0 / cfg.flow.speed
}
