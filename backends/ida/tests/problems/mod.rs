//! Test problems shared by the IDA and diffsol test suites (the diffsol tests include
//! this file by path).
#![allow(dead_code)]
use wingdyn_solver::{DenseMatrix, Form, Problem, ProblemError};

/// Robertson's chemical kinetics in DAE form (Robertson 1966; the `idaRoberts_dns`
/// example of SUNDIALS IDA):
///   y1' = -0.04 y1 + 1e4 y2 y3
///   y2' =  0.04 y1 - 1e4 y2 y3 - 3e7 y2^2
///     0 =  y1 + y2 + y3 - 1
/// stated as `M y' = f` with `M = diag(1, 1, 0)` (index 1) and an analytic Jacobian.
pub struct Robertson {
    mass: DenseMatrix,
}

impl Robertson {
    pub const Y0: [f64; 3] = [1.0, 0.0, 0.0];
    pub fn new() -> Self {
        let mut mass = DenseMatrix::zeros(3, 3);
        mass[(0, 0)] = 1.0;
        mass[(1, 1)] = 1.0;
        Self { mass }
    }
}

impl Problem for Robertson {
    fn dim(&self) -> usize {
        3
    }
    fn form(&self) -> Form {
        Form::Mass { index: 1 }
    }
    fn mass(&self) -> Option<&DenseMatrix> {
        Some(&self.mass)
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        f[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
        f[1] = 0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] * y[1];
        f[2] = y[0] + y[1] + y[2] - 1.0;
        Ok(())
    }
    fn rhs_jacobian(
        &mut self,
        _t: f64,
        y: &[f64],
        j: &mut DenseMatrix,
    ) -> Result<(), ProblemError> {
        j[(0, 0)] = -0.04;
        j[(0, 1)] = 1e4 * y[2];
        j[(0, 2)] = 1e4 * y[1];
        j[(1, 0)] = 0.04;
        j[(1, 1)] = -1e4 * y[2] - 6e7 * y[1];
        j[(1, 2)] = -1e4 * y[1];
        j[(2, 0)] = 1.0;
        j[(2, 1)] = 1.0;
        j[(2, 2)] = 1.0;
        Ok(())
    }
}

/// The same equations as a fully implicit residual `F(t, y, y') = 0` (index 1), with
/// an analytic iteration matrix or (`analytic = false`) the interface's
/// finite-difference default.
pub struct RobertsonImplicit {
    pub analytic: bool,
}

impl Problem for RobertsonImplicit {
    fn dim(&self) -> usize {
        3
    }
    fn form(&self) -> Form {
        Form::Implicit { index: 1 }
    }
    fn residual(
        &mut self,
        _t: f64,
        y: &[f64],
        yp: &[f64],
        r: &mut [f64],
    ) -> Result<(), ProblemError> {
        r[0] = yp[0] + 0.04 * y[0] - 1e4 * y[1] * y[2];
        r[1] = yp[1] - 0.04 * y[0] + 1e4 * y[1] * y[2] + 3e7 * y[1] * y[1];
        r[2] = y[0] + y[1] + y[2] - 1.0;
        Ok(())
    }
    fn residual_jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        c: f64,
        j: &mut DenseMatrix,
    ) -> Result<(), ProblemError> {
        if !self.analytic {
            return wingdyn_solver::fd_residual_jacobian(self, t, y, yp, c, j);
        }
        j[(0, 0)] = c + 0.04;
        j[(0, 1)] = -1e4 * y[2];
        j[(0, 2)] = -1e4 * y[1];
        j[(1, 0)] = -0.04;
        j[(1, 1)] = c + 1e4 * y[2] + 6e7 * y[1];
        j[(1, 2)] = 1e4 * y[1];
        j[(2, 0)] = 1.0;
        j[(2, 1)] = 1.0;
        j[(2, 2)] = 1.0;
        Ok(())
    }
    fn differential(&self) -> Vec<bool> {
        vec![true, true, false]
    }
}

/// SUNDIALS' documented output of `idaRoberts_dns` (examples/ida/serial/
/// idaRoberts_dns.out in the LLNL/sundials repository), computed by IDA with
/// rtol = 1e-4 and atol = (1e-8, 1e-6, 1e-6) and printed to 5 digits:
/// (t, y1, y2, y3).
pub const ROBERTSON_SUNDIALS_OUT: [(f64, [f64; 3]); 12] = [
    (4.0e-1, [9.8517e-01, 3.3864e-05, 1.4794e-02]),
    (4.0e0, [9.0553e-01, 2.2406e-05, 9.4452e-02]),
    (4.0e1, [7.1579e-01, 9.1838e-06, 2.8420e-01]),
    (4.0e2, [4.5044e-01, 3.2218e-06, 5.4956e-01]),
    (4.0e3, [1.8320e-01, 8.9444e-07, 8.1680e-01]),
    (4.0e4, [3.8992e-02, 1.6221e-07, 9.6101e-01]),
    (4.0e5, [4.9369e-03, 1.9842e-08, 9.9506e-01]),
    (4.0e6, [5.1674e-04, 2.0684e-09, 9.9948e-01]),
    (4.0e7, [5.2009e-05, 2.0805e-10, 9.9995e-01]),
    (4.0e8, [5.2012e-06, 2.0805e-11, 9.9999e-01]),
    (4.0e9, [5.1850e-07, 2.0740e-12, 1.0000e+00]),
    (4.0e10, [4.8641e-08, 1.9456e-13, 1.0000e+00]),
];
/// The absolute tolerances that output was computed with.
pub const ROBERTSON_SUNDIALS_ATOL: [f64; 3] = [1e-8, 1e-6, 1e-6];

/// Is `y` within what the SUNDIALS output's own accuracy allows? That output carries
/// IDA's global error at rtol = 1e-4 (a few 1e-4 relative on the large components)
/// and the components below their atol are noise; rounding to 5 digits adds 5e-5
/// relative. The bound 2e-3 relative + 2 x atol is 20 x the reference's rtol.
pub fn matches_sundials_out(y: &[f64], reference: &[f64; 3]) -> bool {
    (0..3).all(|i| {
        (y[i] - reference[i]).abs() <= 2e-3 * reference[i].abs() + 2.0 * ROBERTSON_SUNDIALS_ATOL[i]
    })
}

/// x'' = -w^2 x as a first-order explicit system, y = (x, x').
pub struct Oscillator {
    pub w: f64,
    pub calls: usize,
}

impl Oscillator {
    pub fn new(w: f64) -> Self {
        Self { w, calls: 0 }
    }
    /// The solution from `y0` at `t0`, at time `t`.
    pub fn exact(w: f64, t0: f64, y0: &[f64], t: f64) -> [f64; 2] {
        let (s, c) = (w * (t - t0)).sin_cos();
        [y0[0] * c + y0[1] / w * s, -y0[0] * w * s + y0[1] * c]
    }
}

impl Problem for Oscillator {
    fn dim(&self) -> usize {
        2
    }
    fn form(&self) -> Form {
        Form::Explicit
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        self.calls += 1;
        f[0] = y[1];
        f[1] = -self.w * self.w * y[0];
        Ok(())
    }
    fn rhs_jacobian(
        &mut self,
        _t: f64,
        _y: &[f64],
        j: &mut DenseMatrix,
    ) -> Result<(), ProblemError> {
        j[(0, 0)] = 0.0;
        j[(0, 1)] = 1.0;
        j[(1, 0)] = -self.w * self.w;
        j[(1, 1)] = 0.0;
        Ok(())
    }
}

/// Complete elliptic integral of the first kind K(k) = pi / (2 AGM(1, sqrt(1 - k^2)))
/// (Abramowitz & Stegun 17.6), the arithmetic-geometric mean iterated to round-off.
pub fn elliptic_k(k: f64) -> f64 {
    let (mut a, mut b) = (1.0f64, (1.0 - k * k).sqrt());
    for _ in 0..40 {
        let (an, bn) = (0.5 * (a + b), (a * b).sqrt());
        a = an;
        b = bn;
        if (a - b).abs() <= 1e-16 * a {
            break;
        }
    }
    std::f64::consts::PI / (2.0 * a)
}

/// Period of the pendulum of length `l` released at rest from angle `theta0`:
/// T = 4 sqrt(l / g) K(sin(theta0 / 2)).
pub fn pendulum_period(l: f64, g: f64, theta0: f64) -> f64 {
    4.0 * (l / g).sqrt() * elliptic_k((0.5 * theta0).sin())
}

/// Which formulation of the planar pendulum in Cartesian coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PendulumForm {
    /// (x, y, vx, vy, lambda) with the position constraint: index 3.
    Index3,
    /// Gear-Gupta-Leimkuhler: (x, y, vx, vy, lambda, mu) with position and velocity
    /// constraints: index 2.
    Ggl,
    /// (x, y, vx, vy, lambda) with the acceleration-level constraint: index 1 (drifts).
    Index1,
}

/// Point mass `m` on a massless rod of length `l` under gravity `g`, mass-matrix form
///   x' = vx (- 2 x mu),  y' = vy (- 2 y mu),
///   m vx' = -2 x lambda,  m vy' = -m g - 2 y lambda,
///   0 = constraint(s).
pub struct Pendulum {
    pub form: PendulumForm,
    pub m: f64,
    pub l: f64,
    pub g: f64,
    mass: DenseMatrix,
}

impl Pendulum {
    pub fn new(form: PendulumForm) -> Self {
        let (m, l, g) = (2.0, 1.5, 9.81);
        let n = if form == PendulumForm::Ggl { 6 } else { 5 };
        let mut mass = DenseMatrix::zeros(n, n);
        mass[(0, 0)] = 1.0;
        mass[(1, 1)] = 1.0;
        mass[(2, 2)] = m;
        mass[(3, 3)] = m;
        Self {
            form,
            m,
            l,
            g,
            mass,
        }
    }

    /// Consistent start at rest at angle `theta0` from the downward vertical: on the
    /// circle, zero velocity, and the multiplier of the static tension
    /// lambda = m g cos(theta0) / (2 l).
    pub fn y0(&self, theta0: f64) -> Vec<f64> {
        let mut y = vec![
            self.l * theta0.sin(),
            -self.l * theta0.cos(),
            0.0,
            0.0,
            self.m * self.g * theta0.cos() / (2.0 * self.l),
        ];
        if self.form == PendulumForm::Ggl {
            y.push(0.0);
        }
        y
    }

    pub fn position_drift(&self, y: &[f64]) -> f64 {
        (y[0] * y[0] + y[1] * y[1] - self.l * self.l).abs()
    }

    pub fn velocity_drift(&self, y: &[f64]) -> f64 {
        (2.0 * (y[0] * y[2] + y[1] * y[3])).abs()
    }
}

impl Problem for Pendulum {
    fn dim(&self) -> usize {
        self.mass.nrows()
    }
    fn form(&self) -> Form {
        Form::Mass {
            index: match self.form {
                PendulumForm::Index3 => 3,
                PendulumForm::Ggl => 2,
                PendulumForm::Index1 => 1,
            },
        }
    }
    fn mass(&self) -> Option<&DenseMatrix> {
        Some(&self.mass)
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        let (x, yy, vx, vy, lam) = (y[0], y[1], y[2], y[3], y[4]);
        let (m, l, g) = (self.m, self.l, self.g);
        f[0] = vx;
        f[1] = vy;
        f[2] = -2.0 * x * lam;
        f[3] = -m * g - 2.0 * yy * lam;
        match self.form {
            PendulumForm::Index3 => f[4] = x * x + yy * yy - l * l,
            PendulumForm::Ggl => {
                let mu = y[5];
                f[0] -= 2.0 * x * mu;
                f[1] -= 2.0 * yy * mu;
                f[4] = x * x + yy * yy - l * l;
                f[5] = 2.0 * (x * vx + yy * vy);
            }
            PendulumForm::Index1 => {
                // d2/dt2 (x^2 + y^2) / 2 = x ax + y ay + vx^2 + vy^2 = 0.
                f[4] = -2.0 * lam * (x * x + yy * yy) / m - g * yy + vx * vx + vy * vy;
            }
        }
        Ok(())
    }
}

/// The error [`Failing`] returns.
#[derive(Debug)]
pub struct OutOfRange(pub f64);
impl std::fmt::Display for OutOfRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "load model out of range at t = {}", self.0)
    }
}
impl std::error::Error for OutOfRange {}

/// y' = -y whose right-hand side (and so residual) fails for t > t1 (an error, or a panic).
pub struct Failing {
    /// Time after which the right-hand side fails.
    pub t1: f64,
    /// Panic instead of returning an error.
    pub panic: bool,
}
impl Problem for Failing {
    fn dim(&self) -> usize {
        1
    }
    fn form(&self) -> Form {
        Form::Explicit
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        if t > self.t1 {
            if self.panic {
                panic!("deliberate panic in the model at t = {t}");
            }
            return Err(ProblemError::new(OutOfRange(t)));
        }
        f[0] = -y[0];
        Ok(())
    }
}

/// The heat equation `u_t = u_xx` on (0, 1) with `u = 0` at both ends, by central
/// differences on `n` interior points: `y' = L y`, `L` tridiagonal, so IDA's
/// iteration matrix `c I - L` has 3 / n nonzeros per entry.
pub struct Heat {
    pub n: usize,
}

impl Heat {
    /// `(n + 1)^2`, the inverse square of the grid spacing.
    fn scale(&self) -> f64 {
        ((self.n + 1) * (self.n + 1)) as f64
    }
    /// Grid values of the k-th sine mode, an eigenvector of `L`.
    pub fn mode(&self, k: usize) -> Vec<f64> {
        let h = 1.0 / (self.n + 1) as f64;
        (1..=self.n)
            .map(|i| (k as f64 * std::f64::consts::PI * i as f64 * h).sin())
            .collect()
    }
    /// The mode's eigenvalue `-4 (n + 1)^2 sin^2(k pi / (2 (n + 1)))`.
    pub fn eigenvalue(&self, k: usize) -> f64 {
        let s = (k as f64 * std::f64::consts::PI / (2.0 * (self.n + 1) as f64)).sin();
        -4.0 * self.scale() * s * s
    }
}

impl Problem for Heat {
    fn dim(&self) -> usize {
        self.n
    }
    fn form(&self) -> Form {
        Form::Explicit
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        let s = self.scale();
        for i in 0..self.n {
            let left = if i > 0 { y[i - 1] } else { 0.0 };
            let right = if i + 1 < self.n { y[i + 1] } else { 0.0 };
            f[i] = s * (left - 2.0 * y[i] + right);
        }
        Ok(())
    }
    fn rhs_jacobian(
        &mut self,
        _t: f64,
        _y: &[f64],
        j: &mut DenseMatrix,
    ) -> Result<(), ProblemError> {
        let s = self.scale();
        j.fill(0.0);
        for i in 0..self.n {
            j[(i, i)] = -2.0 * s;
            if i > 0 {
                j[(i, i - 1)] = s;
                j[(i - 1, i)] = s;
            }
        }
        Ok(())
    }
}
