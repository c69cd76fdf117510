//! Data the solver keeps between or within steps: the LU of the influence matrix with
//! its geometry key, the per-age cache of prescribed-wake rows, and the wash (projected
//! induced velocities on the wing).

use faer::linalg::solvers::PartialPivLu;

use crate::kernels::Velocities;
use crate::lattice::{dot, PanelGeometry};

/// LU factors of the influence matrix and the geometry key they were built for.
#[derive(Debug, Clone)]
pub(super) struct LuCache {
    pub(super) key: Vec<[f64; 3]>,
    pub(super) lu: PartialPivLu<f64>,
}

/// Projections of an induced velocity field that the solver needs: normal (n),
/// chordwise (tc) and spanwise (ts) components at the collocation points, and the normal
/// component at the force points (nf). One entry per panel (or, in the age cache, per
/// ring and panel, ring-major).
#[derive(Debug, Clone, Default)]
pub(super) struct Wash {
    pub(super) n: Vec<f64>,
    pub(super) tc: Vec<f64>,
    pub(super) ts: Vec<f64>,
    pub(super) nf: Vec<f64>,
}

impl Wash {
    pub(super) fn zeros(n: usize) -> Self {
        Wash {
            n: vec![0.0; n],
            tc: vec![0.0; n],
            ts: vec![0.0; n],
            nf: vec![0.0; n],
        }
    }

    /// Append the projections of `v`, given at the collocation points followed by the
    /// force points (2 np entries from `offset`).
    pub(super) fn push_projected(&mut self, v: &Velocities, offset: usize, geom: &PanelGeometry) {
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

    pub(super) fn add(&mut self, other: &Wash) {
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

/// Per-age influence of prescribed-wake rows on the collocation points, valid while the
/// lattice (nodes and velocities) stays exactly the same.
#[derive(Debug, Clone, Default)]
pub(super) struct AgeCache {
    pub(super) key: Vec<[f64; 3]>,
    pub(super) epoch_start: usize,
    /// [surface][row] -> ring washes, ring-major (ring j at j * np + p).
    pub(super) rows: Vec<Vec<Wash>>,
}
