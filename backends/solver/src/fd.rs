//! Finite-difference Jacobians, the default where a problem supplies none.
use crate::{DenseMatrix, Problem, ProblemError};

/// Perturbation for a forward difference in component value `y` (square root of
/// machine epsilon, scaled by the magnitude).
fn increment(y: f64) -> f64 {
    f64::EPSILON.sqrt() * y.abs().max(1.0)
}

/// Forward-difference Jacobian `df/dy` of [`Problem::rhs`].
pub fn fd_jacobian<P: Problem + ?Sized>(
    p: &mut P,
    t: f64,
    y: &[f64],
    jac: &mut DenseMatrix,
) -> Result<(), ProblemError> {
    let n = p.dim();
    let mut f0 = vec![0.0; n];
    let mut f1 = vec![0.0; n];
    let mut yy = y.to_vec();
    p.rhs(t, y, &mut f0)?;
    for j in 0..n {
        let h = increment(y[j]);
        yy[j] = y[j] + h;
        p.rhs(t, &yy, &mut f1)?;
        yy[j] = y[j];
        for i in 0..n {
            jac[(i, j)] = (f1[i] - f0[i]) / h;
        }
    }
    Ok(())
}

/// Forward-difference iteration matrix `dF/dy + c dF/dy'` of [`Problem::residual`].
pub fn fd_residual_jacobian<P: Problem + ?Sized>(
    p: &mut P,
    t: f64,
    y: &[f64],
    yp: &[f64],
    c: f64,
    jac: &mut DenseMatrix,
) -> Result<(), ProblemError> {
    let n = p.dim();
    let mut r0 = vec![0.0; n];
    let mut r1 = vec![0.0; n];
    let mut yy = y.to_vec();
    let mut yyp = yp.to_vec();
    p.residual(t, y, yp, &mut r0)?;
    for j in 0..n {
        // Perturb y_j by h and y'_j by c h together: the difference is then
        // (dF/dy + c dF/dy') e_j h.
        let h = increment(y[j])
            .max(increment(yp[j]) / c.abs().max(1e-300))
            .min(1e-3);
        yy[j] = y[j] + h;
        yyp[j] = yp[j] + c * h;
        p.residual(t, &yy, &yyp, &mut r1)?;
        yy[j] = y[j];
        yyp[j] = yp[j];
        for i in 0..n {
            jac[(i, j)] = (r1[i] - r0[i]) / h;
        }
    }
    Ok(())
}
