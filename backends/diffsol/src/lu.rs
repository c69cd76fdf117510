//! [`PartialPivotLu`]: diffsol's linear solver interface over faer's blocked LU with
//! partial (row) pivoting.
//!
//! diffsol's own dense faer solver factors with full pivoting, unblocked: on the
//! 24-body cantilever's index-1 form (456 unknowns) that factorization took 57 % of
//! a diffsol BDF run. Partial pivoting is what LAPACK's `dgetrf` and SUNDIALS' dense
//! solver use for Newton matrices; it is backward stable in practice, and faer
//! blocks it for the cache.
use diffsol::{FaerContext, FaerMat, FaerVec, LaError, LaLinearOp, Matrix, MatrixCommon, Vector};
use diffsol_la::LinearSolver;
use faer::linalg::solvers::{PartialPivLu, SolveCore};

/// A dense LU with partial pivoting of diffsol's Newton matrix (one batch).
#[derive(Default)]
pub struct PartialPivotLu {
    matrix: Option<FaerMat<f64>>,
    lu: Option<PartialPivLu<f64>>,
}

impl LinearSolver<FaerMat<f64>> for PartialPivotLu {
    fn set_linearisation<
        C: LaLinearOp<T = f64, V = FaerVec<f64>, M = FaerMat<f64>, C = FaerContext>,
    >(
        &mut self,
        op: &C,
    ) {
        let matrix = self.matrix.get_or_insert_with(|| zeros_of(op));
        op.matrix_inplace(matrix);
        self.lu = Some(matrix.inner().partial_piv_lu());
    }

    fn set_sparsity<C: LaLinearOp<T = f64, V = FaerVec<f64>, M = FaerMat<f64>, C = FaerContext>>(
        &mut self,
        op: &C,
    ) {
        self.matrix = Some(zeros_of(op));
        self.lu = None;
    }

    fn solve_in_place(&self, x: &mut FaerVec<f64>) -> Result<(), LaError> {
        let lu = self.factors()?;
        lu.solve_in_place_with_conj(faer::Conj::No, x.inner_mut().as_mut());
        Ok(())
    }

    fn solve_transpose_in_place(&self, x: &mut FaerVec<f64>) -> Result<(), LaError> {
        let lu = self.factors()?;
        lu.solve_transpose_in_place_with_conj(faer::Conj::No, x.inner_mut().as_mut());
        Ok(())
    }
}

/// A zero matrix of `op`'s shape, for its values.
fn zeros_of<C: LaLinearOp<T = f64, V = FaerVec<f64>, M = FaerMat<f64>, C = FaerContext>>(
    op: &C,
) -> FaerMat<f64> {
    FaerMat::new_from_sparsity(op.nrows(), op.ncols(), op.sparsity(), *op.context())
}

impl PartialPivotLu {
    fn factors(&self) -> Result<&PartialPivLu<f64>, LaError> {
        self.lu
            .as_ref()
            .ok_or_else(|| LaError::Other("solve before the first factorization".into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use diffsol::DenseMatrix;

    /// The operator of a fixed matrix.
    struct Fixed(FaerMat<f64>);

    impl LaLinearOp for Fixed {
        type T = f64;
        type V = FaerVec<f64>;
        type M = FaerMat<f64>;
        type C = FaerContext;
        fn nrows(&self) -> usize {
            self.0.nrows()
        }
        fn ncols(&self) -> usize {
            self.0.ncols()
        }
        fn context(&self) -> &FaerContext {
            Matrix::context(&self.0)
        }
        fn matrix_inplace(&self, y: &mut FaerMat<f64>) {
            y.copy_from(&self.0);
        }
    }

    /// `A = [[0, 2, 1], [1, 1, 0], [3, 0, 1]]` has a zero leading entry, so the solve
    /// needs its row exchanges; `A x = b` and `A^T x = b` against the products of
    /// known solutions, to round-off (the entries are small integers: 1e-14).
    #[test]
    fn solves_with_row_exchanges_and_transposed() {
        let ctx = FaerContext::default();
        let rows = [[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 1.0]];
        let mut a = FaerMat::zeros(3, 3, ctx);
        for (i, row) in rows.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                a.set_index(i, j, v);
            }
        }
        let op = Fixed(a);
        let mut lu = PartialPivotLu::default();
        let mut before = FaerVec::from_vec(vec![1.0, 0.0, 0.0], ctx);
        assert!(
            lu.solve_in_place(&mut before).is_err(),
            "a solve before factoring"
        );
        lu.set_sparsity(&op);
        lu.set_linearisation(&op);
        let x = [1.0, -2.0, 0.5];
        let product = |transposed: bool| -> Vec<f64> {
            (0..3)
                .map(|i| {
                    (0..3)
                        .map(|j| if transposed { rows[j][i] } else { rows[i][j] } * x[j])
                        .sum()
                })
                .collect()
        };
        for transposed in [false, true] {
            let mut b = FaerVec::from_vec(product(transposed), ctx);
            if transposed {
                lu.solve_transpose_in_place(&mut b).expect("factored");
            } else {
                lu.solve_in_place(&mut b).expect("factored");
            }
            for (got, want) in b.clone_as_vec().iter().zip(x) {
                assert!(
                    (got - want).abs() < 1e-14,
                    "{got} against {want} ({transposed})"
                );
            }
        }
    }
}
