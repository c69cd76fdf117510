//! The suite's problems: [`Linear`], one linear problem with a closed-form
//! solution per form, and [`BlowUp`], whose solution has a singularity.
use crate::{DenseMatrix, Form, Problem, ProblemError};

/// The linear test problem of a form, with its closed-form solution.
pub struct Linear {
    form: Form,
    a: DenseMatrix,
    mass: Option<DenseMatrix>,
    /// Calls of [`Problem::rhs`] (and so of the default residual) so far.
    pub calls: usize,
    /// Times after which the right-hand side fails with a [`ProblemError`].
    pub fail_after: Option<f64>,
}

fn diag(d: &[f64]) -> DenseMatrix {
    DenseMatrix::from_fn(d.len(), d.len(), |i, j| if i == j { d[i] } else { 0.0 })
}

/// `w^2` of the constrained oscillators.
const W2: f64 = 2.5;

impl Linear {
    /// The problem of `form` (index 4 borrows the index-3 equations: it only serves
    /// to be refused).
    pub fn new(form: Form) -> Self {
        let index = form.index();
        let (a, mass) = if index == 0 {
            // y = (p, q, u, v): p' = u, q' = v, m_u u' = -m_u p, m_v v' = -4 m_v q.
            let m = match form {
                Form::Explicit => [1.0, 1.0, 1.0, 1.0],
                _ => [1.0, 1.0, 2.0, 3.0],
            };
            let mut a = DenseMatrix::zeros(4, 4);
            a[(0, 2)] = 1.0;
            a[(1, 3)] = 1.0;
            a[(2, 0)] = -m[2];
            a[(3, 1)] = -4.0 * m[3];
            (a, (form != Form::Explicit).then(|| diag(&m)))
        } else {
            // y = (p, q, u, v, lambda).
            let mut a = DenseMatrix::zeros(5, 5);
            a[(0, 2)] = 1.0;
            a[(1, 3)] = 1.0;
            a[(2, 0)] = -1.0;
            a[(2, 4)] = 1.0;
            a[(3, 1)] = -4.0;
            a[(3, 4)] = -1.0;
            match index {
                1 => {
                    a[(4, 0)] = -1.0;
                    a[(4, 1)] = 4.0;
                    a[(4, 4)] = 2.0;
                }
                2 => {
                    a[(4, 2)] = 1.0;
                    a[(4, 3)] = -1.0;
                }
                _ => {
                    a[(4, 0)] = 1.0;
                    a[(4, 1)] = -1.0;
                }
            }
            (a, Some(diag(&[1.0, 1.0, 1.0, 1.0, 0.0])))
        };
        Self {
            form,
            a,
            mass,
            calls: 0,
            fail_after: None,
        }
    }

    /// A consistent initial state.
    pub fn y0(&self) -> Vec<f64> {
        if self.form.index() == 0 {
            vec![1.0, 0.5, 0.3, -1.0]
        } else {
            vec![1.0, 1.0, 0.5, 0.5, -1.5]
        }
    }

    /// The exact solution `dt` after the consistent state `y0` (the problem is
    /// autonomous).
    pub fn exact(&self, y0: &[f64], dt: f64) -> Vec<f64> {
        let osc = |x0: f64, v0: f64, w: f64| {
            let (s, c) = (w * dt).sin_cos();
            (x0 * c + v0 / w * s, -x0 * w * s + v0 * c)
        };
        if self.form.index() == 0 {
            let (p, u) = osc(y0[0], y0[2], 1.0);
            let (q, v) = osc(y0[1], y0[3], 2.0);
            vec![p, q, u, v]
        } else {
            let (p, u) = osc(y0[0], y0[2], W2.sqrt());
            vec![p, p, u, u, -1.5 * p]
        }
    }

    /// The components whose error the accuracy checks measure: all for index 0 and
    /// 1; without the multiplier for index 2 and also without the velocities for
    /// index 3 (the components that BDF codes leave out of their error test for
    /// higher-index forms).
    pub fn checked(&self) -> Vec<usize> {
        match self.form.index() {
            0 => vec![0, 1, 2, 3],
            1 => vec![0, 1, 2, 3, 4],
            2 => vec![0, 1, 2, 3],
            _ => vec![0, 1],
        }
    }

    /// Largest error of `y` against `exact` over [`Linear::checked`].
    pub fn error(&self, y: &[f64], exact: &[f64]) -> f64 {
        self.checked()
            .into_iter()
            .map(|i| (y[i] - exact[i]).abs())
            .fold(0.0, f64::max)
    }
}

impl Problem for Linear {
    fn dim(&self) -> usize {
        self.a.nrows()
    }
    fn form(&self) -> Form {
        self.form
    }
    /// `y = [p, q, u, v, ...]` in every form.
    fn second_order_coordinates(&self) -> Option<usize> {
        Some(2)
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        self.calls += 1;
        if self.fail_after.is_some_and(|t1| t > t1) {
            return Err(ProblemError::msg(format!("conformance: failed at t = {t}")));
        }
        let n = self.dim();
        for (i, fi) in f.iter_mut().enumerate().take(n) {
            *fi = (0..n).map(|j| self.a[(i, j)] * y[j]).sum();
        }
        Ok(())
    }
    fn rhs_jacobian(
        &mut self,
        _t: f64,
        _y: &[f64],
        jac: &mut DenseMatrix,
    ) -> Result<(), ProblemError> {
        jac.copy_from(&self.a);
        Ok(())
    }
    fn mass(&self) -> Option<&DenseMatrix> {
        self.mass.as_ref()
    }
    /// The index-3 form's constraint p - q = 0 differentiated: u - v, Phi_q = [1, -1].
    fn velocity_constraints(
        &mut self,
        _t: f64,
        y: &[f64],
        rates: &mut [f64],
        phi_q: &mut Vec<(usize, usize, f64)>,
    ) -> Result<bool, ProblemError> {
        if self.form.index() != 3 {
            return Ok(false);
        }
        rates[0] = y[2] - y[3];
        phi_q.clear();
        phi_q.extend([(0, 0, 1.0), (0, 1, -1.0)]);
        Ok(true)
    }
    fn residual_jacobian(
        &mut self,
        _t: f64,
        _y: &[f64],
        _yp: &[f64],
        c: f64,
        jac: &mut DenseMatrix,
    ) -> Result<(), ProblemError> {
        let n = self.dim();
        for j in 0..n {
            for i in 0..n {
                let m = match &self.mass {
                    Some(m) => m[(i, j)],
                    None => f64::from(u8::from(i == j)),
                };
                jac[(i, j)] = c * m - self.a[(i, j)];
            }
        }
        Ok(())
    }
}

/// `y' = y^2` from `y(0) = 1`: `y = 1 / (1 - t)` blows up at `t = 1`.
pub struct BlowUp;

impl Problem for BlowUp {
    fn dim(&self) -> usize {
        1
    }
    fn form(&self) -> Form {
        Form::Explicit
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        f[0] = y[0] * y[0];
        Ok(())
    }
}
