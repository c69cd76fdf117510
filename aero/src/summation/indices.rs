//! Multi-indices k = (kx, ky, kz) of the Cartesian Taylor expansions, in graded order
//! (|k| = 0, 1, 2, ...), with the links the recurrences follow.

/// Highest expansion order of the treecode (the velocity needs one order more).
pub const MAX_ORDER: usize = 8;

/// Number of multi-indices with |k| <= n: (n + 1)(n + 2)(n + 3) / 6.
pub(super) const fn count_up_to(n: usize) -> usize {
    (n + 1) * (n + 2) * (n + 3) / 6
}

/// Coefficient slots of the 1/r expansion up to order MAX_ORDER + 1 (the velocity
/// needs one order more than the moments), plus one slot that stays zero (the target
/// of links to indices that do not exist).
pub(super) const SLOTS: usize = count_up_to(MAX_ORDER + 1) + 1;

/// The multi-indices up to one order: their links for the 1/r recurrence, the
/// monomials, the gradient and the moment shift.
#[derive(Debug, Clone)]
pub(super) struct MultiIndices {
    /// Highest |k| held.
    pub(super) order: usize,
    /// Multi-indices in graded order.
    pub(super) k: Vec<[usize; 3]>,
    /// |k| of each.
    pub(super) degree: Vec<usize>,
    /// Index of k - e_i for each axis i (the zero slot where k_i = 0).
    pub(super) minus1: Vec<[usize; 3]>,
    /// Index of k - 2 e_i for each axis i (the zero slot where k_i < 2).
    pub(super) minus2: Vec<[usize; 3]>,
    /// Index of k + e_i for |k| below the top order (the zero slot at the top).
    pub(super) plus: Vec<[usize; 3]>,
    /// A parent k - e_i and its axis i, for building monomials y^k (k != 0).
    pub(super) parent: Vec<(usize, usize)>,
}

impl MultiIndices {
    /// All multi-indices with |k| <= `order`.
    pub(super) fn new(order: usize) -> Self {
        let mut k = Vec::new();
        for n in 0..=order {
            for kx in (0..=n).rev() {
                for ky in (0..=n - kx).rev() {
                    k.push([kx, ky, n - kx - ky]);
                }
            }
        }
        let zero = SLOTS - 1;
        let index = |q: [usize; 3]| index_in(order, q);
        let step = |q: [usize; 3], i: usize, by: usize| -> usize {
            if q[i] < by {
                return zero;
            }
            let mut r = q;
            r[i] -= by;
            index(r)
        };
        let degree = k.iter().map(|q| q[0] + q[1] + q[2]).collect();
        let minus1 = k
            .iter()
            .map(|&q| [0, 1, 2].map(|i| step(q, i, 1)))
            .collect();
        let minus2 = k
            .iter()
            .map(|&q| [0, 1, 2].map(|i| step(q, i, 2)))
            .collect();
        let plus = k
            .iter()
            .map(|&q| {
                [0, 1, 2].map(|i| {
                    let mut r = q;
                    r[i] += 1;
                    index(r)
                })
            })
            .collect();
        let parent = k
            .iter()
            .map(|&q| match (0..3).find(|&i| q[i] > 0) {
                Some(i) => (step(q, i, 1), i),
                None => (zero, 0),
            })
            .collect();
        let out = MultiIndices {
            order,
            k,
            degree,
            minus1,
            minus2,
            plus,
            parent,
        };
        debug_assert!(out.k.iter().enumerate().all(|(m, &q)| index(q) == m));
        out
    }

    /// Index of multi-index `q` (the zero slot beyond the order held).
    pub(super) fn index(&self, q: [usize; 3]) -> usize {
        index_in(self.order, q)
    }

    /// Number of multi-indices held.
    pub(super) fn len(&self) -> usize {
        self.k.len()
    }
}

/// Position of `q` in the graded order (degree by degree; within a degree kx
/// descending, then ky descending); the zero slot when |q| > `order`.
fn index_in(order: usize, q: [usize; 3]) -> usize {
    let n = q[0] + q[1] + q[2];
    if n > order {
        return SLOTS - 1;
    }
    let before = if n == 0 { 0 } else { count_up_to(n - 1) };
    let kx_offset: usize = ((q[0] + 1)..=n).map(|x| n - x + 1).sum();
    before + kx_offset + (n - q[0] - q[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_point_at_the_right_indices() {
        let mi = MultiIndices::new(5);
        assert_eq!(mi.len(), count_up_to(5));
        for (m, q) in mi.k.iter().enumerate() {
            for i in 0..3 {
                if q[i] >= 1 {
                    let mut r = *q;
                    r[i] -= 1;
                    assert_eq!(mi.k[mi.minus1[m][i]], r);
                } else {
                    assert_eq!(mi.minus1[m][i], SLOTS - 1);
                }
                if mi.degree[m] < 5 {
                    let mut r = *q;
                    r[i] += 1;
                    assert_eq!(mi.k[mi.plus[m][i]], r);
                }
            }
        }
    }
}
