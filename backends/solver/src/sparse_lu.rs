//! A sparse LU with a fixed pattern (faer: COLAMD column order, partial pivoting on
//! rows), for the Newton and augmented matrices of natural coordinates, whose
//! pattern does not change over a run while their values do. The symbolic
//! factorization is done once; each [`SparseLu::factor`] refactors the values in
//! place, and the scratch memory of the factorization and the solves is kept.
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, NumericLu, SymbolicLu};
use faer::sparse::{Pair, SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, MatRef, Par};

/// A square sparse matrix of fixed pattern with its LU factorization.
pub struct SparseLu {
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    values: Vec<f64>,
    mem: MemBuffer,
}

impl SparseLu {
    /// The `dim x dim` pattern of `entries` (`(row, column)`, repeats merged) and its
    /// symbolic factorization, with scratch for solves of up to `max_rhs` columns;
    /// `None` if faer cannot allocate them. The values start at zero.
    pub fn new(dim: usize, entries: &[(usize, usize)], max_rhs: usize) -> Option<Self> {
        let idx: Vec<Pair<usize, usize>> = entries.iter().map(|&(i, j)| Pair::new(i, j)).collect();
        let (pattern, _) = SymbolicSparseColMat::try_new_from_indices(dim, dim, &idx).ok()?;
        let symbolic = factorize_symbolic_lu(pattern.as_ref(), Default::default()).ok()?;
        let par = Par::Seq;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<f64>(par, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(max_rhs.max(1), par),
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

    /// The order of the matrix.
    pub fn dim(&self) -> usize {
        self.pattern.nrows()
    }

    /// The index in [`SparseLu::values_mut`] of entry `(row, column)`, if the pattern
    /// has it.
    pub fn position(&self, row: usize, column: usize) -> Option<usize> {
        let range = self.pattern.col_range(column);
        let rows = &self.pattern.row_idx()[range.clone()];
        rows.binary_search(&row).ok().map(|k| range.start + k)
    }

    /// `(row, column)` of every value, in the order of [`SparseLu::values_mut`].
    pub fn entries(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.pattern.ncols()).flat_map(move |j| {
            self.pattern.row_idx()[self.pattern.col_range(j)]
                .iter()
                .map(move |&i| (i, j))
        })
    }

    /// The values, column by column, rows ascending within a column.
    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.values
    }

    /// Set the values to those of the square matrix `a` of the same order, in one
    /// pass that also checks that every nonzero of `a` lies in the pattern: `false`
    /// (the values then partly set) if one does not.
    pub fn fill_within(&mut self, a: MatRef<'_, f64>) -> bool {
        for j in 0..self.dim() {
            let range = self.pattern.col_range(j);
            let (rows, values) = (
                &self.pattern.row_idx()[range.clone()],
                &mut self.values[range],
            );
            let column = a.col(j);
            let mut k = 0;
            let mut take = |i: usize, v: f64| {
                if rows.get(k) == Some(&i) {
                    values[k] = v;
                    k += 1;
                    true
                } else {
                    v == 0.0
                }
            };
            let covered = match column.try_as_col_major() {
                Some(c) => c.as_slice().iter().enumerate().all(|(i, &v)| take(i, v)),
                None => (0..column.nrows()).all(|i| take(i, column[i])),
            };
            if !covered {
                return false;
            }
        }
        true
    }

    /// Set the values to `entry(row, column)` on the pattern.
    pub fn fill(&mut self, entry: impl Fn(usize, usize) -> f64) {
        for j in 0..self.dim() {
            let range = self.pattern.col_range(j);
            let rows = &self.pattern.row_idx()[range.clone()];
            for (v, &i) in self.values[range].iter_mut().zip(rows) {
                *v = entry(i, j);
            }
        }
    }

    /// Scale each row of the values to a largest magnitude of one; `row_scale`
    /// gets each row's factor (one for a row of zeros).
    pub fn scale_rows(&mut self, row_scale: &mut [f64]) {
        let rows = self.pattern.row_idx();
        row_scale.fill(0.0);
        for (&i, v) in rows.iter().zip(&self.values) {
            row_scale[i] = row_scale[i].max(v.abs());
        }
        for s in row_scale.iter_mut() {
            *s = if *s > 0.0 { 1.0 / *s } else { 1.0 };
        }
        for (&i, v) in rows.iter().zip(self.values.iter_mut()) {
            *v *= row_scale[i];
        }
    }

    /// Factor the current values; `false` if the matrix is singular.
    pub fn factor(&mut self) -> bool {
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

    /// Solve in place with the last factorization (`rhs` with at most the `max_rhs`
    /// columns given at construction).
    pub fn solve(&mut self, rhs: MatMut<'_, f64>) {
        LuRef::new_unchecked(&self.symbolic, &self.numeric).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(&mut self.mem),
        );
    }
}
