//! A factorized Newton (iteration) matrix: sparse LU ([`SparseLu`]) where the matrix
//! is sparse, dense LU otherwise. The pattern is read from the assembled matrix's
//! nonzeros and only grows: a refactorization whose nonzeros the kept pattern covers
//! reuses its symbolic factorization, so a Jacobian refresh costs one numeric
//! factorization, and a change of step alone refills only the pattern's entries
//! ([`NewtonLu::refill`]). The sparse path scales each row to a largest entry of
//! one before it factors: the column order that limits fill-in is chosen without
//! the values, and on an index-3 iteration matrix at a small step, whose rows differ
//! by powers of `1 / h`, partial pivoting on the unscaled rows picks pivots that
//! lose the solution's digits (on Andrews' squeezer at rtol 1e-12 the solutions
//! differed from the dense LU's by up to 5e10 times their largest component and
//! IDA failed at t = 0.021 s; with the rows scaled they agree to 1e-12 in 91 % of
//! the solves and IDA completes: `index3_ida_keeps_six_digits` in
//! tests/squeezer.rs is the case that fails without the scaling).
//! On the Newton matrices of a natural-coordinate wing chain
//! (100 to 400 unknowns, a few per cent nonzeros) a sparse solve costs a fraction of
//! the dense one's `2 N^2` flops, and the solves are most of an implicit step.
use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::{MatMut, MatRef};

use crate::SparseLu;

/// Below this order, or above this share of nonzeros, the dense LU is the cheaper.
const SPARSE_FROM_ORDER: usize = 24;
const SPARSE_BELOW_DENSITY: f64 = 0.3;

/// A factorized square matrix.
pub enum NewtonLu {
    /// Dense LU with partial pivoting.
    Dense(PartialPivLu<f64>),
    /// Sparse LU on a kept pattern, of the matrix with its rows scaled by
    /// `row_scale` to a largest entry of one.
    Sparse {
        /// The factorization of the row-scaled matrix.
        lu: Box<SparseLu>,
        /// The inverse of each row's largest entry.
        row_scale: Vec<f64>,
    },
}

/// The nonzeros of `a`, column by column.
fn nonzeros(a: MatRef<'_, f64>) -> Vec<(usize, usize)> {
    let n = a.nrows();
    (0..n)
        .flat_map(|j| (0..n).map(move |i| (i, j)))
        .filter(|&(i, j)| a[(i, j)] != 0.0)
        .collect()
}

impl NewtonLu {
    /// Factor the square matrix `a`, reusing the symbolic factorization of
    /// `previous` when its pattern covers `a`'s nonzeros, and otherwise analysing
    /// the union of the two patterns (an entry that is zero at one evaluation, such
    /// as a velocity term at rest, is often nonzero at the next).
    pub fn factor(a: MatRef<'_, f64>, previous: Option<NewtonLu>) -> NewtonLu {
        // On the kept pattern one pass fills the values and checks the coverage.
        let previous = match previous {
            Some(NewtonLu::Sparse { mut lu, row_scale }) if lu.dim() == a.nrows() => {
                if lu.fill_within(a) {
                    let mut kept = NewtonLu::Sparse { lu, row_scale };
                    return if kept.scale_and_factor() {
                        kept
                    } else {
                        // Singular under the sparse pivoting: the dense LU's decide.
                        NewtonLu::Dense(a.partial_piv_lu())
                    };
                }
                Some(NewtonLu::Sparse { lu, row_scale })
            }
            other => other,
        };
        NewtonLu::factor_new(a, previous)
    }

    /// [`NewtonLu::factor`] where no kept pattern covers `a`: a new pattern, the
    /// union with `previous`'s, or the dense LU.
    fn factor_new(a: MatRef<'_, f64>, previous: Option<NewtonLu>) -> NewtonLu {
        let n = a.nrows();
        let mut nz = nonzeros(a);
        if n < SPARSE_FROM_ORDER || nz.len() as f64 > SPARSE_BELOW_DENSITY * (n * n) as f64 {
            return NewtonLu::Dense(a.partial_piv_lu());
        }
        let sparse = match previous {
            Some(NewtonLu::Sparse { lu, .. }) if lu.dim() == n => {
                nz.extend(lu.entries());
                SparseLu::new(n, &nz, 1).map(Box::new)
            }
            _ => SparseLu::new(n, &nz, 1).map(Box::new),
        };
        if let Some(lu) = sparse {
            let mut s = NewtonLu::Sparse {
                lu,
                row_scale: vec![1.0; n],
            };
            if s.refill(|i, j| a[(i, j)]) {
                return s;
            }
        }
        // No memory for the sparse factorization, or singular under its pivoting:
        // the dense LU's pivots decide.
        NewtonLu::Dense(a.partial_piv_lu())
    }

    /// Refactor a sparse matrix with the values `entry(row, column)` on its pattern
    /// (entries outside it must be zero); `false` for a dense one, or a singular
    /// matrix.
    pub fn refill(&mut self, entry: impl Fn(usize, usize) -> f64) -> bool {
        let NewtonLu::Sparse { lu, .. } = self else {
            return false;
        };
        lu.fill(entry);
        self.scale_and_factor()
    }

    /// Scale the rows of the sparse matrix's values to a largest entry of one and
    /// factor it; `false` for a dense one, or a singular matrix.
    fn scale_and_factor(&mut self) -> bool {
        let NewtonLu::Sparse { lu, row_scale } = self else {
            return false;
        };
        lu.scale_rows(row_scale);
        lu.factor()
    }

    /// Solve in place (one or more right-hand sides for the dense LU, one for the
    /// sparse).
    pub fn solve(&mut self, mut rhs: MatMut<'_, f64>) {
        match self {
            NewtonLu::Dense(lu) => lu.solve_in_place(rhs),
            NewtonLu::Sparse { lu, row_scale } => {
                for j in 0..rhs.ncols() {
                    for (i, &s) in row_scale.iter().enumerate() {
                        rhs[(i, j)] *= s;
                    }
                }
                lu.solve(rhs);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    //! The sparse path against faer's dense LU of the same matrices, and the kept
    //! pattern through a change of nonzeros.
    use super::*;
    use faer::Mat;

    /// A diagonally dominant matrix of order `n` with the diagonal, the first
    /// off-diagonals and, if `corner`, an entry at `(n - 1, 0)`: 3 % nonzeros for
    /// n = 100, so it takes the sparse path.
    fn banded(n: usize, corner: bool) -> Mat<f64> {
        Mat::from_fn(n, n, |i, j| match i.abs_diff(j) {
            0 => 4.0 + i as f64 / n as f64,
            1 => -1.0 - 0.01 * j as f64,
            _ if corner && (i, j) == (n - 1, 0) => 0.5,
            _ => 0.0,
        })
    }

    /// Solve `a x = b` with `lu` and return the largest residual `|a x - b|`.
    fn residual(lu: &mut NewtonLu, a: &Mat<f64>) -> f64 {
        let n = a.nrows();
        let b = Mat::from_fn(n, 1, |i, _| (i as f64).sin() + 1.0);
        let mut x = b.clone();
        lu.solve(x.as_mut());
        let r = a * &x - &b;
        (0..n).map(|i| r[(i, 0)].abs()).fold(0.0, f64::max)
    }

    #[test]
    fn sparse_matrices_take_the_sparse_path_and_solve_to_round_off() {
        let a = banded(100, false);
        let mut lu = NewtonLu::factor(a.as_ref(), None);
        assert!(matches!(lu, NewtonLu::Sparse { .. }));
        // Condition number about 3: residuals within a few ulps of the entries.
        assert!(residual(&mut lu, &a) < 1e-13);
    }

    #[test]
    fn small_or_full_matrices_take_the_dense_path() {
        let small = banded(SPARSE_FROM_ORDER - 1, false);
        assert!(matches!(
            NewtonLu::factor(small.as_ref(), None),
            NewtonLu::Dense(_)
        ));
        let full = Mat::from_fn(40, 40, |i, j| if i == j { 50.0 } else { 1.0 });
        let mut lu = NewtonLu::factor(full.as_ref(), None);
        assert!(matches!(lu, NewtonLu::Dense(_)));
        assert!(residual(&mut lu, &full) < 1e-12);
    }

    /// A new nonzero outside the kept pattern widens it to the union, which then
    /// serves the earlier matrix too.
    #[test]
    fn the_pattern_grows_to_the_union_and_is_kept() {
        let (a, b) = (banded(100, false), banded(100, true));
        let lu = NewtonLu::factor(a.as_ref(), None);
        let mut lu = NewtonLu::factor(b.as_ref(), Some(lu));
        let NewtonLu::Sparse { lu: s, .. } = &lu else {
            panic!("the wider matrix left the sparse path")
        };
        assert!(s.position(99, 0).is_some() && s.position(0, 0).is_some());
        assert!(residual(&mut lu, &b) < 1e-13);
        let mut lu = NewtonLu::factor(a.as_ref(), Some(lu));
        let NewtonLu::Sparse { lu: s, .. } = &lu else {
            panic!("the narrower matrix left the sparse path")
        };
        assert!(s.position(99, 0).is_some(), "the union was not kept");
        assert!(residual(&mut lu, &a) < 1e-13);
    }

    /// A matrix viewed with non-unit row stride (a transpose) refills the kept
    /// pattern as a contiguous one does, and the values are the new ones.
    #[test]
    fn a_strided_view_refills_the_kept_pattern() {
        let a = banded(100, true);
        let at = a.transpose().to_owned();
        let lu = NewtonLu::factor(at.as_ref(), None);
        // a's transpose has a's pattern transposed: the union covers a^T and a.
        let lu = NewtonLu::factor(a.as_ref(), Some(lu));
        let mut lu = NewtonLu::factor(at.as_ref(), Some(lu));
        assert!(residual(&mut lu, &at) < 1e-13);
        let mut lu = NewtonLu::factor(at.transpose(), Some(lu));
        let NewtonLu::Sparse { lu: s, .. } = &lu else {
            panic!("a covered matrix left the sparse path")
        };
        assert!(s.position(0, 99).is_some() && s.position(99, 0).is_some());
        assert!(residual(&mut lu, &a) < 1e-13);
    }
}
