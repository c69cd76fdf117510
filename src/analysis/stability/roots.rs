//! The coupled discrete-time eigenproblem at one speed and density, solved branch by
//! branch.
//!
//! Over an aero step the structure (x = (eta, eta'), modal) feels the strongly
//! coupled time marching's load, the trapezoidal hold (Q_n + Q_n+1) / 2, so exactly
//!
//! ```text
//! x_n+1 = Phi x_n + Gamma (Q_n + Q_n+1) / 2,   Phi = exp(A dt),   Gamma = int_0^dt exp(A s) ds B
//! ```
//!
//! and the aerodynamics give Q = H(z) x for motions ~ z^n (the linearized UVLM with
//! its wake eliminated). A root z of the coupled system solves
//! T(z) x = [z I - Phi - (1 + z) / 2 Gamma H(z)] x = 0: at each iterate the problem
//! with H frozen is a linear eigenproblem, whose eigenvalue nearest the iterate is the
//! next one, accelerated by the secant method on z -> sigma(z) - z (the p-k
//! iteration in discrete time). The roots equal the eigenvalues of the full coupled
//! state space (structure, wake and bound circulations) that lie on the branches.
use faer::linalg::solvers::Solve;
use faer::{c64, Mat};

use super::model::AeroelasticModel;

/// The structure's discrete map over one aero step.
pub struct Discrete {
    /// Aero step, s.
    pub dt: f64,
    /// Speed, m/s.
    pub speed: f64,
    /// Density, kg/m^3.
    pub density: f64,
    /// exp(A dt), 2m x 2m.
    phi: Mat<c64>,
    /// Half the hold's input map, int_0^dt exp(A s) ds B / 2, 2m x m.
    half_gamma: Mat<c64>,
    /// The structure's own continuous eigenvalues (one per mode, Im >= 0).
    pub in_vacuo: Vec<c64>,
}

/// A root of the coupled system on one branch.
#[derive(Debug, Clone)]
pub struct Root {
    /// Discrete eigenvalue z.
    pub z: c64,
    /// Continuous equivalent ln(z) / dt, 1/s.
    pub lambda: c64,
    /// Eigenvector in modal coordinates (amplitudes then rates), unit norm.
    pub vector: Vec<c64>,
    /// Whether the iteration converged.
    pub converged: bool,
    /// Iterations taken.
    pub iterations: usize,
}

impl Root {
    /// Damping ratio -Re(lambda) / |lambda|.
    pub fn damping_ratio(&self) -> f64 {
        -self.lambda.re / self.lambda.norm().max(f64::MIN_POSITIVE)
    }
    /// Frequency Im(lambda) / 2 pi, Hz.
    pub fn frequency_hz(&self) -> f64 {
        self.lambda.im / (2.0 * std::f64::consts::PI)
    }
}

const MAX_ITERATIONS: usize = 60;
/// Convergence of |sigma(z) - z| (the eigenvalues' round-off is about 1e-11 on
/// lattices of a few hundred panels; 1e-10 in z is 1e-10 / dt in lambda).
const TOLERANCE: f64 = 1e-10;

fn czero() -> c64 {
    c64::new(0.0, 0.0)
}

/// (e^x - 1) / x, with its series near 0.
fn expm1_over(x: c64) -> c64 {
    if x.norm() < 1e-4 {
        c64::new(1.0, 0.0) + x / 2.0 + x * x / 6.0
    } else {
        (x.exp() - c64::new(1.0, 0.0)) / x
    }
}

impl Discrete {
    /// The structure of `model` over the aero step at `speed` (the model's step
    /// scaled to keep the wake panels' length).
    pub fn new(model: &AeroelasticModel, speed: f64, density: f64) -> Result<Self, String> {
        let m = model.modes();
        let omega2: Vec<f64> = model
            .frequencies_hz
            .iter()
            .map(|f| (2.0 * std::f64::consts::PI * f).powi(2))
            .collect();
        let a = Mat::<f64>::from_fn(2 * m, 2 * m, |i, j| match (i < m, j < m) {
            (true, false) => f64::from(u8::from(j - m == i)),
            (false, true) => -f64::from(u8::from(j == i - m)) * omega2[j],
            (false, false) => -model.damping[(i - m, j - m)],
            (true, true) => 0.0,
        });
        let evd = a
            .eigen()
            .map_err(|e| format!("the structure's eigenproblem failed: {e:?}"))?;
        let (v, s) = (evd.U().to_owned(), evd.S().column_vector().to_owned());
        let lu = v.partial_piv_lu();
        let dt = model.aero.dt * model.aero.speed / speed;
        let ident = Mat::<c64>::identity(2 * m, 2 * m);
        let vinv = lu.solve(&ident);
        let scaled = |f: &dyn Fn(c64) -> c64| -> Mat<c64> {
            let d =
                Mat::<c64>::from_fn(2 * m, 2 * m, |i, j| if i == j { f(s[i]) } else { czero() });
            &v * &d * &vinv
        };
        let phi = scaled(&|l| (l * dt).exp());
        let integral = scaled(&|l| expm1_over(l * dt) * dt);
        let half_gamma = Mat::<c64>::from_fn(2 * m, m, |i, j| integral[(i, m + j)] * 0.5);
        let conditioned = (0..2 * m).all(|i| (0..2 * m).all(|j| vinv[(i, j)].norm().is_finite()));
        if !conditioned || s.iter().any(|l| l.norm() < 1e-9) {
            return Err("the structure has a rigid-body mode (a zero frequency): \
                        restrain it to analyse its stability"
                .into());
        }
        // One branch per mode: the upper root of each oscillating pair (by
        // frequency), then the real roots of overdamped modes (least damped first).
        let mut in_vacuo: Vec<c64> = s
            .iter()
            .copied()
            .filter(|l| l.im > 1e-9 * l.norm())
            .collect();
        in_vacuo.sort_by(|a, b| a.im.total_cmp(&b.im));
        let mut real: Vec<c64> = s
            .iter()
            .copied()
            .filter(|l| l.im.abs() <= 1e-9 * l.norm())
            .collect();
        real.sort_by(|a, b| b.re.total_cmp(&a.re));
        in_vacuo.extend(real);
        in_vacuo.truncate(m);
        Ok(Self {
            dt,
            speed,
            density,
            phi,
            half_gamma,
            in_vacuo,
        })
    }

    /// The frozen problem's matrix at iterate z: (I - G)^-1 (Phi + G), G = Gamma H / 2.
    fn frozen(&self, model: &AeroelasticModel, z: c64) -> Mat<c64> {
        let h = model.aero.transfer(z, self.speed, self.density);
        let g = &self.half_gamma * &h;
        let n = g.nrows();
        let lhs = &Mat::<c64>::identity(n, n) - &g;
        lhs.partial_piv_lu().solve(&(&self.phi + &g))
    }

    /// Every eigenvalue z of the full coupled state space (modal structure, wake and
    /// bound circulations), dense: the check of the branch roots on small models
    /// (the states number 2 m + wake rings + 2 panels).
    pub fn dense_eigenvalues(&self, model: &AeroelasticModel) -> Result<Vec<c64>, String> {
        let lin = &model.linear;
        let (m2, na) = (self.phi.nrows(), lin.states());
        let proj = lin.panel_projection(&model.shapes);
        let s = self.speed / lin.speed;
        if (s - 1.0).abs() > 1e-12 || (self.density / lin.density - 1.0).abs() > 1e-12 {
            return Err("the dense check runs at the model's own speed and density".into());
        }
        // The aero state space column by column: one step from each unit state/input.
        let (mut a, mut b) = (Mat::<f64>::zeros(na, na), Mat::<f64>::zeros(na, m2));
        let (mut cq, mut dq) = (Mat::<f64>::zeros(m2 / 2, na), Mat::<f64>::zeros(m2 / 2, m2));
        for j in 0..na + m2 {
            let mut x = lin.rest();
            let mut u = vec![0.0; m2];
            if j < na {
                lin.set_state(&mut x, j, 1.0);
            } else {
                u[j - na] = 1.0;
            }
            let f = lin.step(&mut x, &u);
            let next = lin.state_vector(&x);
            let q: Vec<f64> = (0..m2 / 2)
                .map(|k| (0..f.len()).map(|i| proj[(k, i)] * f[i]).sum())
                .collect();
            for i in 0..na {
                if j < na {
                    a[(i, j)] = next[i];
                } else {
                    b[(i, j - na)] = next[i];
                }
            }
            for (k, v) in q.iter().enumerate() {
                if j < na {
                    cq[(k, j)] = *v;
                } else {
                    dq[(k, j - na)] = *v;
                }
            }
        }
        let cplx = |m: &Mat<f64>| {
            Mat::<c64>::from_fn(m.nrows(), m.ncols(), |i, j| c64::new(m[(i, j)], 0.0))
        };
        let (a, b, cq, dq) = (cplx(&a), cplx(&b), cplx(&cq), cplx(&dq));
        let h = &self.half_gamma;
        // (I - H Dq) x_s' = (Phi + H Dq + H Cq B) x_s + H Cq (I + A) x_a.
        let lhs = &Mat::<c64>::identity(m2, m2) - h * &dq;
        let lu = lhs.partial_piv_lu();
        let top_s = lu.solve(&(&self.phi + h * &dq + h * &cq * &b));
        let top_a = lu.solve(&(h * &cq * &(&Mat::<c64>::identity(na, na) + &a)));
        let n = m2 + na;
        let full = Mat::<c64>::from_fn(n, n, |i, j| match (i < m2, j < m2) {
            (true, true) => top_s[(i, j)],
            (true, false) => top_a[(i, j - m2)],
            (false, true) => b[(i - m2, j)],
            (false, false) => a[(i - m2, j - m2)],
        });
        full.eigenvalues()
            .map_err(|e| format!("dense eigenproblem: {e:?}"))
    }

    /// The continuous eigenvalue of z on the branch nearest `near`: ln(z) / dt plus
    /// the multiple of 2 pi i / dt that brings it nearest (a mode above the aero
    /// step's Nyquist frequency aliases in z; continuation keeps its frequency).
    fn unwrap(&self, z: c64, near: c64) -> c64 {
        let l = z.ln() / self.dt;
        let period = 2.0 * std::f64::consts::PI / self.dt;
        let k = ((near.im - l.im) / period).round();
        l + c64::new(0.0, k * period)
    }

    /// The eigenpair of the frozen problem at z nearest (in lambda) to `target`, with
    /// its continuous eigenvalue, in the upper half plane (a root and its conjugate
    /// are one mode; real roots belong to either).
    fn nearest(
        &self,
        model: &AeroelasticModel,
        z: c64,
        target: c64,
    ) -> Option<(c64, c64, Vec<c64>)> {
        let m = self.frozen(model, z);
        let evd = m.eigen().ok()?;
        let s = evd.S().column_vector();
        let u = evd.U();
        let (k, lam) = (0..s.nrows())
            .filter(|&k| s[k].norm() > 0.0)
            .map(|k| (k, self.unwrap(s[k], target)))
            .filter(|(_, l)| l.im >= -1e-9 * l.norm())
            .min_by(|a, b| (a.1 - target).norm().total_cmp(&(b.1 - target).norm()))?;
        let mut vec: Vec<c64> = (0..u.nrows()).map(|i| u[(i, k)]).collect();
        let norm = vec.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
        vec.iter_mut().for_each(|v| *v /= norm);
        Some((s[k], lam, vec))
    }

    /// The root on the branch through `start` (a continuous eigenvalue, 1/s).
    pub fn root(&self, model: &AeroelasticModel, start: c64) -> Root {
        let mut lam = start;
        let mut z = (start * self.dt).exp();
        let mut prev: Option<(c64, c64)> = None;
        let mut vector = Vec::new();
        for it in 1..=MAX_ITERATIONS {
            let Some((sigma, sigma_lam, vec)) = self.nearest(model, z, lam) else {
                break;
            };
            vector = vec;
            let f = sigma - z;
            if f.norm() <= TOLERANCE * z.norm().max(1.0) {
                return Root {
                    z: sigma,
                    lambda: sigma_lam,
                    vector,
                    converged: true,
                    iterations: it,
                };
            }
            let next = match prev {
                Some((zp, fp)) if (f - fp).norm() > 0.0 => z - f * (z - zp) / (f - fp),
                _ => sigma,
            };
            prev = Some((z, f));
            z = next;
            lam = self.unwrap(z, sigma_lam);
        }
        Root {
            z,
            lambda: lam,
            vector,
            converged: false,
            iterations: MAX_ITERATIONS,
        }
    }
}
