//! The augmented system of the accelerations, `[M Phi_q^T; Phi_q 0] [x; lambda] =
//! [b; c]`, by a sparse `L D L^T` without pivoting on the coordinates that the
//! constraints leave free.
//!
//! A constraint row with a single entry (a prescribed slot's coordinate, a drive on
//! one point) fixes its coordinate: `x_i = c_r / Phi_q,ri`. Those coordinates are
//! eliminated first (the ground's are massless, which would put zero pivots on the
//! diagonal), and the rest is
//!
//! ```text
//! [M_FF + Phi_CF^T W Phi_CF   Phi_CF^T] [x_F     ]   [b_F - M_FP x_P + Phi_CF^T W c']
//! [Phi_CF                     0       ] [lambda_C] = [c' = c_C - Phi_CP x_P          ]
//! ```
//!
//! with the fixing rows' multipliers from the fixed coordinates' own equations
//! afterwards. The term in `W` (zero where `M_FF` is positive definite) changes
//! nothing in the solution, since the second row holds `Phi_CF x_F = c'`; where some
//! free coordinates carry no mass (the chordwise vectors of a slender beam's bodies)
//! it makes the leading block positive definite, which it is on the constraints'
//! null space whenever the augmented matrix is regular. With that block positive
//! definite and every multiplier eliminated after the coordinates of its row, each
//! leading block of the order is an augmented matrix of full row rank, so no pivot
//! vanishes and none is searched for: half the work of an LU with partial pivoting,
//! in an order fixed once.
use faer::{Mat, MatMut, Side};
use wingdyn_solver::SparseLdlt;

use crate::model::Model;

/// Marks a fixed coordinate or a fixing row in the reduced indices.
const NONE: usize = usize::MAX;

/// What one entry of [`Model::for_phi_q`] feeds.
#[derive(Clone, Copy)]
enum Entry {
    /// The single entry of the `k`-th fixing row.
    Fixing(usize),
    /// The `k`-th term of a kept row on a free coordinate.
    Term(usize),
    /// A fixed coordinate of a kept row: the `k`-th of [`ReducedKkt::phi_fixed`].
    Coupling(usize),
}

/// An entry of a kept row on a free coordinate: reduced row and coordinate, its
/// position in the factor's values, the row's weight `W_r`.
#[derive(Clone, Copy)]
struct Term {
    row: usize,
    coordinate: usize,
    position: usize,
    weight: f64,
}

/// The reduced system of an augmented matrix and its factorization.
pub(super) struct ReducedKkt {
    n: usize,
    ldlt: SparseLdlt,
    /// Reduced index of each coordinate that is free, of each kept row ([`NONE`]
    /// for the fixed ones and the fixing rows).
    coordinate: Vec<usize>,
    row: Vec<usize>,
    /// `(coordinate, row)` of each fixing row, and its entry at the last factor.
    fixing: Vec<(usize, usize)>,
    fixing_value: Vec<f64>,
    /// Each fixed coordinate's index in `fixing`.
    fixed_index: Vec<usize>,
    /// The kept rows' entries on free coordinates, grouped by row, and their values
    /// at the last factor.
    terms: Vec<Term>,
    term_value: Vec<f64>,
    /// For each pair of terms of a row (`a >= b` in the reduced coordinates), the
    /// position of `(coordinate a, coordinate b)`: where `W_r Phi_ra Phi_rb` goes.
    pairs: Vec<(usize, usize, usize)>,
    /// `(kept row, fixed coordinate, value)` at the last factor.
    phi_fixed: Vec<(usize, usize, f64)>,
    roles: Vec<Entry>,
    /// The mass part of the factor's values, and the entries `M_ij` with `j` fixed
    /// or `i` fixed (for the right-hand side and the fixing rows' multipliers).
    base: Vec<f64>,
    mass_to_fixed: Vec<(usize, usize, f64)>,
    mass_of_fixed: Vec<(usize, usize, f64)>,
    /// The reduced right-hand sides and the fixed coordinates' own ones.
    work: Mat<f64>,
    fixed_rhs: Mat<f64>,
}

/// The mass matrix's entries `(i, j, M_ij)` from its slot blocks, repeats merged.
fn mass_entries(model: &Model) -> Vec<(usize, usize, f64)> {
    let mut entries: Vec<(usize, usize, f64)> = model
        .mass_blocks()
        .iter()
        .flat_map(|&(si, sj, v)| (0..3).map(move |k| (3 * si + k, 3 * sj + k, v)))
        .collect();
    entries.sort_by_key(|e| (e.0, e.1));
    entries.dedup_by(|later, first| {
        let same = later.0 == first.0 && later.1 == first.1;
        if same {
            first.2 += later.2;
        }
        same
    });
    entries
}

/// The distinct columns of each row of `Phi_q` and their values at `q_ref`.
fn rows_of(model: &Model) -> Vec<Vec<(usize, f64)>> {
    let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); model.nc()];
    model.for_phi_q(&model.q_ref, |r, j, v| {
        match rows[r].iter_mut().find(|e| e.0 == j) {
            Some(e) => e.1 += v,
            None => rows[r].push((j, v)),
        }
    });
    rows
}

/// The rows with one column, `(row, column)`, at most one per column (a second
/// would fix a coordinate twice: redundant).
fn fixing_rows(rows: &[Vec<(usize, f64)>], n: usize) -> Vec<(usize, usize)> {
    let mut taken = vec![false; n];
    let mut fixing = Vec::new();
    for (r, cols) in rows.iter().enumerate() {
        if let [(j, _)] = cols[..] {
            if !taken[j] {
                taken[j] = true;
                fixing.push((r, j));
            }
        }
    }
    fixing
}

/// Whether the dense symmetric `entries` (`dim x dim`) are positive definite.
fn positive_definite(dim: usize, entries: &[(usize, usize, f64)]) -> bool {
    let mut a = Mat::<f64>::zeros(dim, dim);
    for &(i, j, v) in entries {
        a[(i, j)] += v;
    }
    dim == 0 || a.llt(Side::Lower).is_ok()
}

/// Reduced indices: `0..` for the entries of `index` that are not [`NONE`], in
/// order, starting at `next`; the next free index.
fn number(index: &mut [usize], mut next: usize) -> usize {
    for c in index.iter_mut().filter(|c| **c != NONE) {
        *c = next;
        next += 1;
    }
    next
}

impl ReducedKkt {
    /// The reduced system of `model`'s augmented matrix with scratch for `max_rhs`
    /// right-hand sides, factored once at `q_ref` to check it; `None` where the
    /// leading block is not positive definite even with `W`, a pivot vanishes or
    /// faer cannot allocate (the LU does it then).
    pub(super) fn new(model: &Model, max_rhs: usize) -> Option<Self> {
        let n = model.nq();
        let rows = rows_of(model);
        let fixing_pairs = fixing_rows(&rows, n);
        let (mut coordinate, mut row) = (vec![0; n], vec![0; rows.len()]);
        for &(r, j) in &fixing_pairs {
            coordinate[j] = NONE;
            row[r] = NONE;
        }
        let free = number(&mut coordinate, 0);
        let dim = number(&mut row, free);
        let masses = mass_entries(model);
        let free_mass: Vec<(usize, usize, f64)> = masses
            .iter()
            .filter(|e| coordinate[e.0] != NONE && coordinate[e.1] != NONE)
            .map(|&(i, j, v)| (coordinate[i], coordinate[j], v))
            .collect();
        let weights = Self::weights(&rows, &row, &coordinate, free, &free_mass)?;
        let (pattern, row_coordinates) =
            Self::pattern(&rows, &row, &coordinate, &weights, &free_mass);
        let coordinates = minimum_degree(free, dim, &pattern)?;
        let order = elimination_order(&coordinates, &row, &row_coordinates)?;
        let ldlt = SparseLdlt::new(dim, &pattern, &order, max_rhs)?;
        let mut base = vec![0.0; ldlt.len()];
        for &(i, j, v) in free_mass.iter().filter(|e| e.0 >= e.1) {
            base[ldlt.position(i, j)?] += v;
        }
        let (terms, pairs) = Self::terms(&rows, &row, &coordinate, &weights, &ldlt)?;
        let roles = Self::roles(model, &row, &coordinate, &fixing_pairs, &terms)?;
        let phi_fixed = roles
            .iter()
            .zip(Self::entries(model))
            .filter(|(e, _)| matches!(e, Entry::Coupling(_)))
            .map(|(_, (r, j))| (r, j, 0.0))
            .collect();
        let mut fixed_index = vec![NONE; n];
        for (k, &(_, j)) in fixing_pairs.iter().enumerate() {
            fixed_index[j] = k;
        }
        let fixed = |i: usize| coordinate[i] == NONE;
        let mut kkt = Self {
            n,
            ldlt,
            fixing: fixing_pairs.iter().map(|&(r, j)| (j, r)).collect(),
            fixing_value: vec![0.0; fixing_pairs.len()],
            fixed_index,
            term_value: vec![0.0; terms.len()],
            terms,
            pairs,
            phi_fixed,
            roles,
            base,
            mass_to_fixed: masses.iter().copied().filter(|e| fixed(e.1)).collect(),
            mass_of_fixed: masses.iter().copied().filter(|e| fixed(e.0)).collect(),
            coordinate,
            row,
            work: Mat::zeros(dim, max_rhs.max(1)),
            fixed_rhs: Mat::zeros(fixing_pairs.len(), max_rhs.max(1)),
        };
        kkt.factor(model, &model.q_ref, None).then_some(kkt)
    }

    /// The reduced matrix's pattern (the mass, the kept rows' entries on free
    /// coordinates and, on weighted rows, their products) and each kept row's free
    /// coordinates in reduced indices.
    #[allow(clippy::type_complexity)]
    fn pattern(
        rows: &[Vec<(usize, f64)>],
        row: &[usize],
        coordinate: &[usize],
        weights: &[f64],
        free_mass: &[(usize, usize, f64)],
    ) -> (Vec<(usize, usize)>, Vec<Vec<usize>>) {
        let mut pattern: Vec<(usize, usize)> = free_mass.iter().map(|e| (e.0, e.1)).collect();
        let mut row_coordinates = vec![Vec::new(); rows.len()];
        for (r, cols) in rows.iter().enumerate().filter(|(r, _)| row[*r] != NONE) {
            let free_cols: Vec<usize> = cols
                .iter()
                .map(|e| coordinate[e.0])
                .filter(|&c| c != NONE)
                .collect();
            for &a in &free_cols {
                pattern.push((row[r], a));
                if weights[r] != 0.0 {
                    pattern.extend(free_cols.iter().map(|&b| (a, b)));
                }
            }
            row_coordinates[r] = free_cols;
        }
        (pattern, row_coordinates)
    }

    /// The `(row, column)` of every entry [`Model::for_phi_q`] gives, in its order.
    fn entries(model: &Model) -> Vec<(usize, usize)> {
        let mut e = Vec::new();
        model.for_phi_q(&model.q_ref, |r, j, _| e.push((r, j)));
        e
    }

    /// Each kept row's weight `W_r`: zero everywhere if `M_FF` is positive definite;
    /// else, on the rows that touch a massless free coordinate (or, if that is not
    /// enough, on all), the largest mass over the row's squared gradient at `q_ref`,
    /// so that each weighted row's term weighs about the mass. Weighting only the
    /// rows that need it keeps the fill: on the 24-body cantilever 72 of 168 rows,
    /// 4 395 values in `L` against 5 300, 0.77 x the time of index-1 + Dopri5. `None`
    /// if `M_FF + Phi_CF^T W Phi_CF` is still not positive definite.
    fn weights(
        rows: &[Vec<(usize, f64)>],
        row: &[usize],
        coordinate: &[usize],
        free: usize,
        free_mass: &[(usize, usize, f64)],
    ) -> Option<Vec<f64>> {
        if positive_definite(free, free_mass) {
            return Some(vec![0.0; rows.len()]);
        }
        let scale = free_mass
            .iter()
            .filter(|e| e.0 == e.1)
            .fold(0.0f64, |a, e| a.max(e.2));
        let mut massless = vec![true; free];
        for e in free_mass.iter().filter(|e| e.0 == e.1 && e.2 > 0.0) {
            massless[e.0] = false;
        }
        let touches_massless = |cols: &[(usize, f64)]| {
            cols.iter()
                .any(|e| coordinate[e.0] != NONE && massless[coordinate[e.0]])
        };
        for all in [false, true] {
            let weights: Vec<f64> = rows
                .iter()
                .zip(row)
                .map(|(cols, &rr)| {
                    let size: f64 = cols.iter().map(|e| e.1 * e.1).sum();
                    let wanted = rr != NONE && size > 0.0 && (all || touches_massless(cols));
                    if wanted {
                        scale / size
                    } else {
                        0.0
                    }
                })
                .collect();
            let mut block = free_mass.to_vec();
            for (cols, &w) in rows.iter().zip(&weights).filter(|e| *e.1 != 0.0) {
                for &(a, va) in cols.iter().filter(|e| coordinate[e.0] != NONE) {
                    for &(b, vb) in cols.iter().filter(|e| coordinate[e.0] != NONE) {
                        block.push((coordinate[a], coordinate[b], w * va * vb));
                    }
                }
            }
            if positive_definite(free, &block) {
                return Some(weights);
            }
        }
        None
    }

    /// The kept rows' terms on free coordinates (grouped by row) and, for rows with a
    /// weight, the positions of their products.
    #[allow(clippy::type_complexity)]
    fn terms(
        rows: &[Vec<(usize, f64)>],
        row: &[usize],
        coordinate: &[usize],
        weights: &[f64],
        ldlt: &SparseLdlt,
    ) -> Option<(Vec<Term>, Vec<(usize, usize, usize)>)> {
        let mut terms = Vec::new();
        let mut pairs = Vec::new();
        for (r, cols) in rows.iter().enumerate().filter(|(r, _)| row[*r] != NONE) {
            let first = terms.len();
            for &(j, _) in cols.iter().filter(|e| coordinate[e.0] != NONE) {
                terms.push(Term {
                    row: row[r],
                    coordinate: coordinate[j],
                    position: ldlt.position(row[r], coordinate[j])?,
                    weight: weights[r],
                });
            }
            if weights[r] != 0.0 {
                for a in first..terms.len() {
                    for b in first..terms.len() {
                        let (ca, cb) = (terms[a].coordinate, terms[b].coordinate);
                        if ca >= cb {
                            pairs.push((a, b, ldlt.position(ca, cb)?));
                        }
                    }
                }
            }
        }
        Some((terms, pairs))
    }

    /// What each entry of [`Model::for_phi_q`] feeds.
    fn roles(
        model: &Model,
        row: &[usize],
        coordinate: &[usize],
        fixing_pairs: &[(usize, usize)],
        terms: &[Term],
    ) -> Option<Vec<Entry>> {
        let mut couplings = 0;
        Self::entries(model)
            .into_iter()
            .map(|(r, j)| {
                if row[r] == NONE {
                    fixing_pairs
                        .iter()
                        .position(|p| p.0 == r)
                        .map(Entry::Fixing)
                } else if coordinate[j] == NONE {
                    couplings += 1;
                    Some(Entry::Coupling(couplings - 1))
                } else {
                    terms
                        .iter()
                        .position(|t| t.row == row[r] && t.coordinate == coordinate[j])
                        .map(Entry::Term)
                }
            })
            .collect()
    }

    /// Refill the values at `q` (and `rate += Phi_q q'` if `qd` is given) and factor;
    /// `false` at a zero pivot.
    pub(super) fn factor(
        &mut self,
        model: &Model,
        q: &[f64],
        mut qd: Option<(&[f64], &mut [f64])>,
    ) -> bool {
        self.fixing_value.fill(0.0);
        self.term_value.fill(0.0);
        self.phi_fixed.iter_mut().for_each(|e| e.2 = 0.0);
        let (roles, fixing_value, term_value, phi_fixed) = (
            &self.roles,
            &mut self.fixing_value,
            &mut self.term_value,
            &mut self.phi_fixed,
        );
        let mut k = 0;
        model.for_phi_q(q, |r, j, v| {
            match roles[k] {
                Entry::Fixing(p) => fixing_value[p] += v,
                Entry::Term(t) => term_value[t] += v,
                Entry::Coupling(c) => phi_fixed[c].2 += v,
            }
            if let Some((qd, rate)) = qd.as_mut() {
                rate[r] += v * qd[j];
            }
            k += 1;
        });
        let values = self.ldlt.values_mut();
        values.copy_from_slice(&self.base);
        for (t, v) in self.terms.iter().zip(&self.term_value) {
            values[t.position] += v;
        }
        for &(a, b, position) in &self.pairs {
            values[position] += self.terms[a].weight * self.term_value[a] * self.term_value[b];
        }
        self.fixing_value.iter().all(|v| *v != 0.0) && self.ldlt.factor()
    }

    /// Solve `[M Phi_q^T; Phi_q 0] [x; lambda] = rhs` in place with the last
    /// factorization (`rhs` with `nq + nc` rows and at most `max_rhs` columns).
    pub(super) fn solve(&mut self, mut rhs: MatMut<'_, f64>) {
        let cols = rhs.ncols();
        for col in 0..cols {
            self.reduce(rhs.as_mut(), col);
        }
        self.ldlt.solve(self.work.as_mut().subcols_mut(0, cols));
        for col in 0..cols {
            self.expand(rhs.as_mut(), col);
        }
    }

    /// The fixed coordinates of column `col` (keeping their own right-hand sides for
    /// the fixing rows' multipliers) and its reduced right-hand side.
    fn reduce(&mut self, mut rhs: MatMut<'_, f64>, col: usize) {
        let n = self.n;
        for (k, (&(i, r), &v)) in self.fixing.iter().zip(&self.fixing_value).enumerate() {
            self.fixed_rhs[(k, col)] = rhs[(i, col)];
            rhs[(i, col)] = rhs[(n + r, col)] / v;
        }
        let mut work = self.work.col_mut(col);
        for (i, &c) in self.coordinate.iter().enumerate().filter(|e| *e.1 != NONE) {
            work[c] = rhs[(i, col)];
        }
        for (r, &rr) in self.row.iter().enumerate().filter(|e| *e.1 != NONE) {
            work[rr] = rhs[(n + r, col)];
        }
        for &(i, j, v) in &self.mass_to_fixed {
            if self.coordinate[i] != NONE {
                work[self.coordinate[i]] -= v * rhs[(j, col)];
            }
        }
        for &(r, j, v) in &self.phi_fixed {
            work[self.row[r]] -= v * rhs[(j, col)];
        }
        for (t, v) in self.terms.iter().zip(&self.term_value) {
            if t.weight != 0.0 {
                let pushed = t.weight * v * work[t.row];
                work[t.coordinate] += pushed;
            }
        }
    }

    /// Column `col` of the solution from the reduced one, with the fixing rows'
    /// multipliers from their coordinates' equations:
    /// `Phi_q,ri lambda_r = b_i - (M x)_i - sum over kept rows c of Phi_q,ci lambda_c`.
    fn expand(&mut self, mut rhs: MatMut<'_, f64>, col: usize) {
        let n = self.n;
        let work = self.work.col(col);
        for (i, &c) in self.coordinate.iter().enumerate().filter(|e| *e.1 != NONE) {
            rhs[(i, col)] = work[c];
        }
        for (r, &rr) in self.row.iter().enumerate().filter(|e| *e.1 != NONE) {
            rhs[(n + r, col)] = work[rr];
        }
        // The fixed coordinates' right-hand sides become their residuals in place.
        let mut residual = self.fixed_rhs.col_mut(col);
        for &(i, j, v) in &self.mass_of_fixed {
            residual[self.fixed_index[i]] -= v * rhs[(j, col)];
        }
        for &(r, i, v) in &self.phi_fixed {
            residual[self.fixed_index[i]] -= v * rhs[(n + r, col)];
        }
        for (k, (&(_, r), &v)) in self.fixing.iter().zip(&self.fixing_value).enumerate() {
            rhs[(n + r, col)] = residual[k] / v;
        }
    }
}

/// The elimination order of the reduced system (`free` coordinates first in the
/// reduced indices, then the kept rows at `row`, with their coordinates in
/// `row_coordinates`): the coordinates in the order `coordinates` (a minimum degree
/// order: 500 values in `L` on the paper wing's 80 x 80 system, 725 in the slot
/// order, 0.9 x the time of index-1 + Dopri5), each kept row right after the last
/// of its coordinates. `None` if a kept row has no free coordinate
/// (its pivot would vanish).
fn elimination_order(
    coordinates: &[usize],
    row: &[usize],
    row_coordinates: &[Vec<usize>],
) -> Option<Vec<usize>> {
    let mut step = vec![0; coordinates.len()];
    for (k, &c) in coordinates.iter().enumerate() {
        step[c] = k;
    }
    let mut after: Vec<Vec<usize>> = vec![Vec::new(); coordinates.len()];
    for (r, &rr) in row.iter().enumerate().filter(|e| *e.1 != NONE) {
        let last = row_coordinates[r].iter().map(|&c| step[c]).max()?;
        after[last].push(rr);
    }
    let mut order = Vec::with_capacity(row.len() + coordinates.len());
    for (&c, rows) in coordinates.iter().zip(after) {
        order.push(c);
        order.extend(rows);
    }
    Some(order)
}

/// The free coordinates in an approximate minimum degree order of the pattern of
/// the reduced matrix (`dim x dim`, entries in either triangle), multipliers left
/// out; `None` if faer cannot allocate.
fn minimum_degree(free: usize, dim: usize, pattern: &[(usize, usize)]) -> Option<Vec<usize>> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::sparse::linalg::amd;
    use faer::sparse::{Pair, SymbolicSparseColMat};
    let upper: Vec<Pair<usize, usize>> = pattern
        .iter()
        .map(|&(i, j)| Pair::new(i.min(j), i.max(j)))
        .collect();
    let (a, _) = SymbolicSparseColMat::try_new_from_indices(dim, dim, &upper).ok()?;
    let (mut perm, mut inverse) = (vec![0usize; dim], vec![0usize; dim]);
    let mut mem = MemBuffer::try_new(amd::order_scratch::<usize>(dim, upper.len())).ok()?;
    amd::order(
        &mut perm,
        &mut inverse,
        a.as_ref(),
        amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .ok()?;
    Some(perm.into_iter().filter(|&i| i < free).collect())
}
