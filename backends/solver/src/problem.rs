//! The mathematics of an initial value problem: its [`Form`] and the [`Problem`]
//! trait with default residuals, iteration matrices and differential masks.
use crate::{fd_jacobian, fd_residual_jacobian, DenseMatrix, ProblemError};

/// The form in which a problem states its equations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Form {
    /// Explicit ODE `y' = f(t, y)`.
    Explicit,
    /// Linearly implicit `M y' = f(t, y)` with the constant matrix of
    /// [`Problem::mass`]; rows of `M` that are zero mark algebraic equations, so a
    /// singular `M` states a DAE. `index` is its differentiation index (0 for a
    /// regular `M`), which decides which methods can integrate it.
    Mass {
        /// Differentiation index (0: ODE with a regular mass matrix).
        index: u8,
    },
    /// Fully implicit `F(t, y, y') = 0`, with [`Problem::differential`] telling the
    /// differential components from the algebraic ones.
    Implicit {
        /// Differentiation index.
        index: u8,
    },
}

impl Form {
    /// The differentiation index: 0 for an ODE.
    pub fn index(self) -> u8 {
        match self {
            Form::Explicit => 0,
            Form::Mass { index } | Form::Implicit { index } => index,
        }
    }

    /// A short description for error messages.
    pub fn describe(self) -> String {
        match self {
            Form::Explicit => "an explicit ODE".into(),
            Form::Mass { index: 0 } => "an ODE with a mass matrix".into(),
            Form::Mass { index } => format!("an index-{index} DAE in mass-matrix form"),
            Form::Implicit { index } => format!("an index-{index} implicit DAE F(t, y, y') = 0"),
        }
    }
}

/// The mathematics of an initial value problem, without tolerances or method.
///
/// Implement [`Problem::rhs`] for the explicit and mass-matrix forms, and
/// [`Problem::residual`] for the implicit form. Jacobians default to finite
/// differences; override them with analytic ones where available. Sizes are checked
/// by the backends against [`Problem::dim`].
pub trait Problem {
    /// Number of unknowns.
    fn dim(&self) -> usize;

    /// The form of the equations.
    fn form(&self) -> Form;

    /// Right-hand side `f(t, y)` of `y' = f` or `M y' = f`.
    ///
    /// The default is for implicit problems, which have no right-hand side.
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        let _ = (t, y, f);
        Err(ProblemError::msg(
            "this problem is stated as an implicit residual and has no right-hand side",
        ))
    }

    /// Jacobian `df/dy` of the right-hand side (dense, `dim x dim`).
    fn rhs_jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        jac: &mut DenseMatrix,
    ) -> Result<(), ProblemError> {
        fd_jacobian(self, t, y, jac)
    }

    /// The constant mass matrix of the [`Form::Mass`] form; `None` means identity.
    fn mass(&self) -> Option<&DenseMatrix> {
        None
    }

    /// Residual `F(t, y, y')`. The default states `F = M y' - f(t, y)`.
    fn residual(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        res: &mut [f64],
    ) -> Result<(), ProblemError> {
        self.rhs(t, y, res)?;
        match self.mass() {
            Some(m) => {
                for i in 0..res.len() {
                    let mut s = 0.0;
                    for (j, ypj) in yp.iter().enumerate() {
                        s += m[(i, j)] * ypj;
                    }
                    res[i] = s - res[i];
                }
            }
            None => {
                for (r, ypi) in res.iter_mut().zip(yp) {
                    *r = ypi - *r;
                }
            }
        }
        Ok(())
    }

    /// Iteration matrix `dF/dy + c dF/dy'`. The default uses the mass matrix and
    /// [`Problem::rhs_jacobian`] for the explicit and mass forms, and finite
    /// differences of [`Problem::residual`] for the implicit form.
    fn residual_jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        c: f64,
        jac: &mut DenseMatrix,
    ) -> Result<(), ProblemError> {
        if let Form::Implicit { .. } = self.form() {
            return fd_residual_jacobian(self, t, y, yp, c, jac);
        }
        self.rhs_jacobian(t, y, jac)?;
        let n = self.dim();
        match self.mass() {
            Some(m) => {
                for j in 0..n {
                    for i in 0..n {
                        jac[(i, j)] = c * m[(i, j)] - jac[(i, j)];
                    }
                }
            }
            None => {
                for j in 0..n {
                    for i in 0..n {
                        jac[(i, j)] = -jac[(i, j)];
                    }
                    jac[(j, j)] += c;
                }
            }
        }
        Ok(())
    }

    /// For a mass-form DAE of a mechanical system in second-order form, `y = [q, v,
    /// lambda]` with `q' = v` (mass matrix `diag(I, M, 0)`), the number of
    /// coordinates `q`: methods for such systems (generalized-alpha) read the blocks
    /// from it. `None` (the default) leaves them to be read from the mass matrix,
    /// which a mass `M` with zero rows (massless coordinates) makes ambiguous.
    fn second_order_coordinates(&self) -> Option<usize> {
        None
    }

    /// For a second-order index-3 form `y = [q, v, lambda]`
    /// ([`Problem::second_order_coordinates`]), the velocity constraints
    /// `Phi_q(q, t) v + Phi_t(q, t)` at `(t, y)` into `rates` (one row per
    /// constraint) and the nonzeros of their gradient `Phi_q` into `phi_q` as
    /// `(constraint, coordinate, value)`, in the same order at every call (entries
    /// at the same position add up), which a method projecting its velocities onto
    /// the constraints needs. `Ok(false)` (the default): the problem does not give
    /// them.
    fn velocity_constraints(
        &mut self,
        t: f64,
        y: &[f64],
        rates: &mut [f64],
        phi_q: &mut Vec<(usize, usize, f64)>,
    ) -> Result<bool, ProblemError> {
        let _ = (t, y, rates, phi_q);
        Ok(false)
    }

    /// For a second-order index-3 form, the acceleration constraints' violation
    /// `Phi_q a - gamma` at `(t, y)` for the accelerations `acc` into `out` (one row
    /// per constraint, `gamma` the part of the constraints' second derivative
    /// without `a`). `Ok(false)` (the default): the problem does not give it, and a
    /// method needing it differentiates [`Problem::velocity_constraints`].
    fn acceleration_constraints(
        &mut self,
        t: f64,
        y: &[f64],
        acc: &[f64],
        out: &mut [f64],
    ) -> Result<bool, ProblemError> {
        let _ = (t, y, acc, out);
        Ok(false)
    }

    /// For an index-2/3 form, the power `p` of the step size that scales each
    /// component's error weight in the implicit backends (IDA weighs component `i`
    /// by `h^p_i / (rtol |y_i| + atol)`), for components whose Newton corrections
    /// carry round-off that grows like `h^-p_i`. `None` (the default) leaves the
    /// powers to the backend, which reads them from the form's index and the
    /// structure of the Jacobian.
    fn error_weight_powers(&self) -> Option<Vec<u8>> {
        None
    }

    /// Which components are differential (`true`) and which algebraic (`false`).
    /// The default marks as algebraic the components whose column of the mass
    /// matrix is zero.
    fn differential(&self) -> Vec<bool> {
        let n = self.dim();
        match self.mass() {
            Some(m) => (0..n).map(|j| (0..n).any(|i| m[(i, j)] != 0.0)).collect(),
            None => vec![true; n],
        }
    }
}

impl<P: Problem + ?Sized> Problem for Box<P> {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn form(&self) -> Form {
        (**self).form()
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        (**self).rhs(t, y, f)
    }
    fn rhs_jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        jac: &mut DenseMatrix,
    ) -> Result<(), ProblemError> {
        (**self).rhs_jacobian(t, y, jac)
    }
    fn mass(&self) -> Option<&DenseMatrix> {
        (**self).mass()
    }
    fn residual(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        res: &mut [f64],
    ) -> Result<(), ProblemError> {
        (**self).residual(t, y, yp, res)
    }
    fn residual_jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        yp: &[f64],
        c: f64,
        jac: &mut DenseMatrix,
    ) -> Result<(), ProblemError> {
        (**self).residual_jacobian(t, y, yp, c, jac)
    }
    fn differential(&self) -> Vec<bool> {
        (**self).differential()
    }
    fn second_order_coordinates(&self) -> Option<usize> {
        (**self).second_order_coordinates()
    }
    fn error_weight_powers(&self) -> Option<Vec<u8>> {
        (**self).error_weight_powers()
    }
    fn velocity_constraints(
        &mut self,
        t: f64,
        y: &[f64],
        rates: &mut [f64],
        phi_q: &mut Vec<(usize, usize, f64)>,
    ) -> Result<bool, ProblemError> {
        (**self).velocity_constraints(t, y, rates, phi_q)
    }
    fn acceleration_constraints(
        &mut self,
        t: f64,
        y: &[f64],
        acc: &[f64],
        out: &mut [f64],
    ) -> Result<bool, ProblemError> {
        (**self).acceleration_constraints(t, y, acc, out)
    }
}
