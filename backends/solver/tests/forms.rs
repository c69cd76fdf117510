//! The default residual and iteration matrix derived from the mass-matrix form.
use approx::assert_relative_eq;
use wingdyn_solver::{fd_residual_jacobian, DenseMatrix, Form, Problem, ProblemError, SolverError};

/// Robertson's kinetics as an index-1 DAE in mass form (Hairer & Wanner, Solving
/// ODEs II, IV.10): y1' = -0.04 y1 + 1e4 y2 y3, y2' = 0.04 y1 - 1e4 y2 y3 - 3e7 y2^2,
/// 0 = y1 + y2 + y3 - 1, with the exact Jacobian.
struct Robertson {
    mass: DenseMatrix,
}
impl Robertson {
    fn new() -> Self {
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
        let rows = [
            [-0.04, 1e4 * y[2], 1e4 * y[1]],
            [0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]],
            [1.0, 1.0, 1.0],
        ];
        for (i, r) in rows.iter().enumerate() {
            for (k, v) in r.iter().enumerate() {
                j[(i, k)] = *v;
            }
        }
        Ok(())
    }
    fn mass(&self) -> Option<&DenseMatrix> {
        Some(&self.mass)
    }
}

#[test]
fn mass_form_gives_residual_mask_and_iteration_matrix() {
    let mut p = Robertson::new();
    assert_eq!(p.differential(), vec![true, true, false]);
    let (y, yp) = ([0.9, 1e-5, 0.1 - 1e-5], [0.3, -0.2, 0.7]);
    let mut r = [0.0; 3];
    let mut f = [0.0; 3];
    p.residual(0.0, &y, &yp, &mut r).unwrap();
    p.rhs(0.0, &y, &mut f).unwrap();
    assert_eq!(r, [yp[0] - f[0], yp[1] - f[1], -f[2]]);
    // The analytic iteration matrix c M - df/dy against finite differences of the
    // residual. Forward differences with h ~ sqrt(eps) err by f'' h / 2: for the
    // stiff y2 entry, 6e7 * 1.5e-8 / 2 = 0.45 out of 1637, hence 1e-3 relative.
    let c = 37.0;
    let mut ja = DenseMatrix::zeros(3, 3);
    let mut jf = DenseMatrix::zeros(3, 3);
    p.residual_jacobian(0.0, &y, &yp, c, &mut ja).unwrap();
    fd_residual_jacobian(&mut p, 0.0, &y, &yp, c, &mut jf).unwrap();
    for i in 0..3 {
        for k in 0..3 {
            assert_relative_eq!(ja[(i, k)], jf[(i, k)], epsilon = 1e-3, max_relative = 1e-3);
        }
    }
    assert_eq!(p.form().index(), 1);
    assert!(p.form().describe().contains("index-1"));
}

#[test]
fn errors_report_their_time() {
    let e = SolverError::StepSizeUnderflow { t: 1.5, h: 1e-16 };
    assert_eq!(e.time(), Some(1.5));
    let e = SolverError::invalid("rtol", -1.0, "> 0");
    assert_eq!(e.time(), None);
    assert_eq!(e.to_string(), "invalid rtol = -1: > 0");
}
