//! The factorized Newton matrix of a generalized-alpha step: sparse LU
//! ([`SparseLu`]) where the matrix is sparse, dense LU otherwise. The pattern is read
//! from the assembled matrix's nonzeros; its symbolic factorization is kept and
//! reused by every refactorization whose nonzeros it covers, so a Jacobian refresh
//! costs one numeric factorization, and a change of step alone refills only the
//! pattern's entries ([`NewtonLu::refill`]). On the index-3 Newton matrix of a wing
//! chain (about 100 unknowns, 10 % nonzeros) a sparse solve costs a fraction of the
//! dense one's 2 N^2 flops, and the solves are most of a step.
use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::{Mat, MatMut};
use wingdyn_solver::SparseLu;

/// Below this order, or above this share of nonzeros, the dense LU is the cheaper.
const SPARSE_FROM_ORDER: usize = 24;
const SPARSE_BELOW_DENSITY: f64 = 0.3;

/// A factorized Newton matrix.
pub(super) enum NewtonLu {
    Dense(PartialPivLu<f64>),
    Sparse(Box<SparseLu>),
}

/// The nonzeros of `a`, column by column.
fn nonzeros(a: &Mat<f64>) -> Vec<(usize, usize)> {
    let n = a.nrows();
    (0..n)
        .flat_map(|j| (0..n).map(move |i| (i, j)))
        .filter(|&(i, j)| a[(i, j)] != 0.0)
        .collect()
}

/// Whether every nonzero of `a` lies in the pattern of `lu`.
fn covers(lu: &SparseLu, a: &Mat<f64>, nonzeros: &[(usize, usize)]) -> bool {
    lu.dim() == a.nrows() && nonzeros.iter().all(|&(i, j)| lu.position(i, j).is_some())
}

impl NewtonLu {
    /// Factor `a`, reusing the symbolic factorization of `previous` when its
    /// pattern covers `a`'s nonzeros.
    pub(super) fn factor(a: &Mat<f64>, previous: Option<NewtonLu>) -> NewtonLu {
        let n = a.nrows();
        let nz = nonzeros(a);
        if n < SPARSE_FROM_ORDER || nz.len() as f64 > SPARSE_BELOW_DENSITY * (n * n) as f64 {
            return NewtonLu::Dense(a.partial_piv_lu());
        }
        let sparse = match previous {
            Some(NewtonLu::Sparse(lu)) if covers(&lu, a, &nz) => Some(lu),
            _ => SparseLu::new(n, &nz, 1).map(Box::new),
        };
        if let Some(lu) = sparse {
            let mut s = NewtonLu::Sparse(lu);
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
    pub(super) fn refill(&mut self, entry: impl Fn(usize, usize) -> f64) -> bool {
        let NewtonLu::Sparse(lu) = self else {
            return false;
        };
        let values: Vec<f64> = lu.entries().map(|(i, j)| entry(i, j)).collect();
        lu.values_mut().copy_from_slice(&values);
        lu.factor()
    }

    /// Solve in place.
    pub(super) fn solve(&mut self, rhs: MatMut<'_, f64>) {
        match self {
            NewtonLu::Dense(lu) => lu.solve_in_place(rhs),
            NewtonLu::Sparse(lu) => lu.solve(rhs),
        }
    }
}
