//! The factorized Newton matrix of a generalized-alpha step: sparse LU (faer, COLAMD
//! ordering, partial pivoting) where the matrix is sparse, dense LU otherwise. The
//! pattern is read from the assembled matrix's nonzeros; its symbolic factorization
//! is kept and reused by every refactorization whose nonzeros it covers, so a
//! Jacobian refresh costs one numeric factorization. On the index-3 Newton matrix of
//! a wing chain (about 100 unknowns, 10 % nonzeros) a sparse solve costs a fraction
//! of the dense one's 2 N^2 flops, and the solves are most of a step.
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::solvers::{PartialPivLu, Solve};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, NumericLu, SymbolicLu};
use faer::sparse::{Pair, SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Mat, MatMut, Par};

/// Below this order, or above this share of nonzeros, the dense LU is the cheaper.
const SPARSE_FROM_ORDER: usize = 24;
const SPARSE_BELOW_DENSITY: f64 = 0.3;

/// A factorized Newton matrix.
pub(super) enum NewtonLu {
    Dense(PartialPivLu<f64>),
    Sparse(Box<SparseLu>),
}

/// A sparse LU with its pattern and symbolic factorization.
pub(super) struct SparseLu {
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    values: Vec<f64>,
    mem: MemBuffer,
}

impl NewtonLu {
    /// Factor `a`, reusing the symbolic factorization of `previous` when its
    /// pattern covers `a`'s nonzeros.
    pub(super) fn factor(a: &Mat<f64>, previous: Option<NewtonLu>) -> NewtonLu {
        let n = a.nrows();
        let nonzeros = (0..n)
            .flat_map(|j| (0..n).map(move |i| (i, j)))
            .filter(|&(i, j)| a[(i, j)] != 0.0)
            .count();
        if n < SPARSE_FROM_ORDER || nonzeros as f64 > SPARSE_BELOW_DENSITY * (n * n) as f64 {
            return NewtonLu::Dense(a.partial_piv_lu());
        }
        let reused = match previous {
            Some(NewtonLu::Sparse(s)) if s.covers(a) => Some(s),
            _ => SparseLu::new(a).map(Box::new),
        };
        match reused {
            Some(mut s) => {
                if s.refactor(a) {
                    NewtonLu::Sparse(s)
                } else {
                    NewtonLu::Dense(a.partial_piv_lu())
                }
            }
            None => NewtonLu::Dense(a.partial_piv_lu()),
        }
    }

    /// Solve in place.
    pub(super) fn solve(&mut self, rhs: MatMut<'_, f64>) {
        match self {
            NewtonLu::Dense(lu) => lu.solve_in_place(rhs),
            NewtonLu::Sparse(s) => s.solve(rhs),
        }
    }
}

impl SparseLu {
    /// The pattern of `a`'s nonzeros and its symbolic factorization, or `None` if
    /// faer cannot allocate them.
    fn new(a: &Mat<f64>) -> Option<Self> {
        let n = a.nrows();
        let idx: Vec<Pair<usize, usize>> = (0..n)
            .flat_map(|j| (0..n).map(move |i| (i, j)))
            .filter(|&(i, j)| a[(i, j)] != 0.0)
            .map(|(i, j)| Pair::new(i, j))
            .collect();
        let (pattern, _) = SymbolicSparseColMat::try_new_from_indices(n, n, &idx).ok()?;
        let symbolic = factorize_symbolic_lu(pattern.as_ref(), Default::default()).ok()?;
        let par = Par::Seq;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<f64>(par, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, par),
        ]);
        let mem = MemBuffer::try_new(req).ok()?;
        Some(Self {
            values: vec![0.0; pattern.row_idx().len()],
            pattern,
            symbolic,
            numeric: NumericLu::new(),
            mem,
        })
    }

    /// Whether every nonzero of `a` lies in the pattern.
    fn covers(&self, a: &Mat<f64>) -> bool {
        let n = a.nrows();
        if n != self.pattern.nrows() {
            return false;
        }
        let count: usize = (0..n)
            .map(|j| {
                let rows = &self.pattern.row_idx()[self.pattern.col_range(j)];
                (0..n).filter(|&i| a[(i, j)] != 0.0).count()
                    - rows.iter().filter(|&&i| a[(i, j)] != 0.0).count()
            })
            .sum();
        count == 0
    }

    /// Refill the values from `a` and factor numerically; `false` if singular.
    fn refactor(&mut self, a: &Mat<f64>) -> bool {
        for j in 0..a.ncols() {
            let range = self.pattern.col_range(j);
            for (k, &i) in self.pattern.row_idx()[range.clone()].iter().enumerate() {
                self.values[range.start + k] = a[(i, j)];
            }
        }
        let matrix = SparseColMatRef::new(self.pattern.as_ref(), &self.values);
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                matrix,
                Par::Seq,
                MemStack::new(&mut self.mem),
                Default::default(),
            )
            .is_ok()
    }

    fn solve(&mut self, rhs: MatMut<'_, f64>) {
        LuRef::new_unchecked(&self.symbolic, &self.numeric).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(&mut self.mem),
        );
    }
}
