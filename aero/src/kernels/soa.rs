//! Structure-of-arrays containers of the kernels: segments, points and velocities.

/// Straight vortex segments A -> B with circulations, structure of arrays.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Segments {
    /// A, x components, m.
    pub ax: Vec<f64>,
    /// A, y.
    pub ay: Vec<f64>,
    /// A, z.
    pub az: Vec<f64>,
    /// B, x.
    pub bx: Vec<f64>,
    /// B, y.
    pub by: Vec<f64>,
    /// B, z.
    pub bz: Vec<f64>,
    /// Circulation, m^2/s (ignored by the matrix forms, which use 1).
    pub gamma: Vec<f64>,
}

impl Segments {
    /// Number of segments.
    pub fn len(&self) -> usize {
        self.ax.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.ax.is_empty()
    }
    /// Append a segment.
    pub fn push(&mut self, a: [f64; 3], b: [f64; 3], gamma: f64) {
        self.ax.push(a[0]);
        self.ay.push(a[1]);
        self.az.push(a[2]);
        self.bx.push(b[0]);
        self.by.push(b[1]);
        self.bz.push(b[2]);
        self.gamma.push(gamma);
    }
    /// Remove all segments, keeping capacity.
    pub fn clear(&mut self) {
        for v in [
            &mut self.ax,
            &mut self.ay,
            &mut self.az,
            &mut self.bx,
            &mut self.by,
            &mut self.bz,
            &mut self.gamma,
        ] {
            v.clear();
        }
    }
}

/// Points (structure of arrays), m.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Points {
    /// x.
    pub x: Vec<f64>,
    /// y.
    pub y: Vec<f64>,
    /// z.
    pub z: Vec<f64>,
}

impl Points {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// Append a point.
    pub fn push(&mut self, p: [f64; 3]) {
        self.x.push(p[0]);
        self.y.push(p[1]);
        self.z.push(p[2]);
    }
    /// Build from an array of points.
    pub fn from_slice(p: &[[f64; 3]]) -> Self {
        let mut out = Points::default();
        for q in p {
            out.push(*q);
        }
        out
    }
}

/// Velocities (structure of arrays), m/s.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Velocities {
    /// u (x component).
    pub u: Vec<f64>,
    /// v (y).
    pub v: Vec<f64>,
    /// w (z).
    pub w: Vec<f64>,
}

impl Velocities {
    /// Zeroed velocities for n points.
    pub fn zeros(n: usize) -> Self {
        Velocities {
            u: vec![0.0; n],
            v: vec![0.0; n],
            w: vec![0.0; n],
        }
    }
    /// Velocity of point i as an array.
    pub fn get(&self, i: usize) -> [f64; 3] {
        [self.u[i], self.v[i], self.w[i]]
    }
}

/// Mutable u, v, w output slices of one block.
pub(crate) type Out<'a> = (&'a mut [f64], &'a mut [f64], &'a mut [f64]);

/// End points A and B of segment `s`.
pub(super) fn seg_of(seg: &Segments, s: usize) -> ([f64; 3], [f64; 3]) {
    (
        [seg.ax[s], seg.ay[s], seg.az[s]],
        [seg.bx[s], seg.by[s], seg.bz[s]],
    )
}
