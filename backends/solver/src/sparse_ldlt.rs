//! A sparse symmetric `L D L^T` factorization with a fixed pattern and a fixed
//! elimination order (faer, no pivoting), for symmetric indefinite matrices whose
//! order keeps every pivot away from zero by construction: the augmented matrix
//! `[M Phi_q^T; Phi_q 0]` with `M` positive definite, each multiplier eliminated
//! after the coordinates of its constraint. Half the work of an LU with partial
//! pivoting and no search for pivots; the symbolic factorization is done once, each
//! [`SparseLdlt::factor`] refactors the values in place.
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{Pair, SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Mat, MatMut, Par, Side};

/// The backward error above which a solve is refined: a few units of round-off,
/// what a backward-stable solve gives.
const BACKWARD_ERROR: f64 = 8.0 * f64::EPSILON;

/// A symmetric sparse matrix of fixed pattern (its upper triangle in the
/// elimination order) with its `L D L^T` factorization.
pub struct SparseLdlt {
    /// The elimination order's inverse: `inverse[i]` the step that eliminates `i`.
    /// The pattern is stored in that order, so that faer factors it as it stands
    /// (a permutation inside faer would copy and sort the values at every factor).
    inverse: Vec<usize>,
    /// Right-hand sides in the elimination order, and their residuals.
    permuted: Mat<f64>,
    residual: Mat<f64>,
    /// Scratch for the backward error's denominator `|A| |x| + |b|`.
    scale: Vec<f64>,
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    factor: Vec<f64>,
    mem: MemBuffer,
}

impl SparseLdlt {
    /// The `dim x dim` symmetric pattern of `entries` (`(row, column)` in either
    /// triangle, repeats merged), eliminated in the order `order` (`order[k]` the
    /// index eliminated `k`-th, a permutation of `0..dim`), with scratch for solves
    /// of up to `max_rhs` columns; `None` if `order` is not a permutation or faer
    /// cannot allocate. The values start at zero.
    pub fn new(
        dim: usize,
        entries: &[(usize, usize)],
        order: &[usize],
        max_rhs: usize,
    ) -> Option<Self> {
        let mut inverse = vec![usize::MAX; dim];
        for (k, &i) in order.iter().enumerate() {
            if i >= dim || inverse[i] != usize::MAX {
                return None;
            }
            inverse[i] = k;
        }
        if order.len() != dim {
            return None;
        }
        let upper: Vec<Pair<usize, usize>> = entries
            .iter()
            .map(|&(i, j)| {
                let (a, b) = (*inverse.get(i)?, *inverse.get(j)?);
                Some(Pair::new(a.min(b), a.max(b)))
            })
            .collect::<Option<_>>()?;
        let (pattern, _) = SymbolicSparseColMat::try_new_from_indices(dim, dim, &upper).ok()?;
        // The supernodal variant's dense blocks cost 2.5 x the whole run on the
        // paper wing's 80 x 80 system (0.74 s against 0.29 s, index-1 + Dopri5).
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_ref(),
            Side::Upper,
            SymmetricOrdering::Identity,
            params,
        )
        .ok()?;
        let par = Par::Seq;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_ldlt_scratch::<f64>(par, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(max_rhs.max(1), par),
        ]);
        let mem = MemBuffer::try_new(req).ok()?;
        Some(Self {
            inverse,
            permuted: Mat::zeros(dim, max_rhs.max(1)),
            residual: Mat::zeros(dim, max_rhs.max(1)),
            scale: vec![0.0; dim],
            values: vec![0.0; pattern.row_idx().len()],
            factor: vec![0.0; symbolic.len_val()],
            pattern,
            symbolic,
            mem,
        })
    }

    /// The index in [`SparseLdlt::values_mut`] of entry `(row, column)` or of its
    /// mirror, if the pattern has it.
    pub fn position(&self, row: usize, column: usize) -> Option<usize> {
        let (a, b) = (*self.inverse.get(row)?, *self.inverse.get(column)?);
        let (row, column) = (a.min(b), a.max(b));
        let range = self.pattern.col_range(column);
        let rows = &self.pattern.row_idx()[range.clone()];
        rows.binary_search(&row).ok().map(|k| range.start + k)
    }

    /// The number of stored values (one triangle's).
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether the pattern is empty.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The values of one triangle, in the order of [`SparseLdlt::position`].
    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.values
    }

    /// Factor the current values; `false` at a zero pivot.
    pub fn factor(&mut self) -> bool {
        let matrix = SparseColMatRef::new(self.pattern.as_ref(), &self.values);
        self.symbolic
            .factorize_numeric_ldlt(
                &mut self.factor,
                matrix,
                Side::Upper,
                LdltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut self.mem),
                Default::default(),
            )
            .is_ok()
    }

    /// Solve in place with the last factorization (`rhs` with at most the `max_rhs`
    /// columns given at construction), refined once where the solution's backward
    /// error `max |b - A x| / max (|A| |x| + |b|)` is above [`BACKWARD_ERROR`]. Without pivoting the factors can grow on badly scaled
    /// matrices (Andrews' squeezer, masses from 0.0047 to 0.36 kg against
    /// constraint rows of order 1: unrefined, GGL with IDA at rtol 1e-12 kept 8.9
    /// digits instead of 9.8), and one correction from the residual in working
    /// precision brings the backward error back to round-off (Higham, Accuracy and
    /// Stability of Numerical Algorithms, 2nd ed., section 12.2). Measured: on the
    /// paper wing at most 3.2e-16 (no solve refined), on the squeezer up to 1.4e-11.
    pub fn solve(&mut self, mut rhs: MatMut<'_, f64>) {
        let cols = rhs.ncols();
        for c in 0..cols {
            for (i, &k) in self.inverse.iter().enumerate() {
                self.permuted[(k, c)] = rhs[(i, c)];
                self.residual[(k, c)] = rhs[(i, c)];
            }
        }
        self.solve_permuted(cols);
        if self.residuals(cols) > BACKWARD_ERROR {
            std::mem::swap(&mut self.permuted, &mut self.residual);
            self.solve_permuted(cols);
            std::mem::swap(&mut self.permuted, &mut self.residual);
            for c in 0..cols {
                for k in 0..self.inverse.len() {
                    self.permuted[(k, c)] += self.residual[(k, c)];
                }
            }
        }
        for c in 0..cols {
            for (i, &k) in self.inverse.iter().enumerate() {
                rhs[(i, c)] = self.permuted[(k, c)];
            }
        }
    }

    /// `residual = b - A x` (it holds `b` on entry, `permuted` holds `x`) for the
    /// first `cols` columns, with the stored triangle; the largest backward error.
    fn residuals(&mut self, cols: usize) -> f64 {
        let (col_ptr, row_idx) = (self.pattern.col_ptr(), self.pattern.row_idx());
        let dim = self.inverse.len();
        let mut worst = 0.0f64;
        for c in 0..cols {
            // Columns of an owned `Mat` are contiguous.
            let (Some(x), Some(r)) = (
                self.permuted.col(c).try_as_col_major(),
                self.residual.col_mut(c).try_as_col_major_mut(),
            ) else {
                return f64::INFINITY;
            };
            let (x, r, scale) = (x.as_slice(), r.as_slice_mut(), &mut self.scale);
            for (s, ri) in scale.iter_mut().zip(r.iter()) {
                *s = ri.abs();
            }
            for j in 0..dim {
                let range = col_ptr[j]..col_ptr[j + 1];
                for (&i, &v) in row_idx[range.clone()].iter().zip(&self.values[range]) {
                    let (xi, xj) = (x[i], x[j]);
                    r[i] -= v * xj;
                    scale[i] += (v * xj).abs();
                    if i != j {
                        r[j] -= v * xi;
                        scale[j] += (v * xi).abs();
                    }
                }
            }
            let size = scale.iter().fold(0.0f64, |a, s| a.max(*s));
            let misfit = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if size > 0.0 {
                worst = worst.max(misfit / size);
            }
        }
        worst
    }

    /// Solve the first `cols` columns of `permuted` in place.
    fn solve_permuted(&mut self, cols: usize) {
        LdltRef::new(&self.symbolic, &self.factor).solve_in_place_with_conj(
            Conj::No,
            self.permuted.as_mut().subcols_mut(0, cols),
            Par::Seq,
            MemStack::new(&mut self.mem),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `[[2, 0, 0], [0, 1, 1], [0, 1, 0]]` has a zero diagonal at index 2: the order
    /// `[1, 2, 0]` eliminates 1 first (pivot 1, leaving -1 at index 2), so it
    /// factors; an order that starts at 2 meets the zero pivot. So the test also
    /// pins down how `order` is read.
    #[test]
    fn the_order_given_is_the_order_of_elimination() {
        let entries = [(0, 0), (1, 1), (2, 1)];
        let values = [(0, 0, 2.0), (1, 1, 1.0), (2, 1, 1.0)];
        let build = |order: &[usize]| {
            let mut f = SparseLdlt::new(3, &entries, order, 1).expect("pattern");
            for &(i, j, v) in &values {
                let p = f.position(i, j).expect("entry");
                f.values_mut()[p] = v;
            }
            f
        };
        let mut good = build(&[1, 2, 0]);
        assert!(good.factor());
        let mut x = Mat::from_fn(3, 1, |i, _| [2.0, 3.0, 1.0][i]);
        good.solve(x.as_mut());
        // 2 x0 = 2, x1 + x2 = 3, x1 = 1.
        let expected = [1.0, 1.0, 2.0];
        for i in 0..3 {
            assert!((x[(i, 0)] - expected[i]).abs() < 1e-14, "{:?}", x);
        }
        assert!(!build(&[2, 0, 1]).factor());
        assert!(SparseLdlt::new(3, &entries, &[0, 0, 1], 1).is_none());
    }
}
