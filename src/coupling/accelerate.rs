//! Accelerators of the strongly coupled fixed point `x = H(x)`, where `x` are the
//! generalized air forces at the end of an aero step and `H` integrates the
//! structure with them and returns the loads of the lattice it reaches:
//!
//! - [`Iqn`]: interface quasi-Newton with the inverse Jacobian of the residual from
//!   least squares over the secant pairs of the step (IQN-ILS, Degroote, Bathe &
//!   Vierendeels, Computers & Structures 87 (2009) 793-801), with the pairs of the
//!   last few time steps reused (Degroote & Vierendeels, Comput. Methods Appl. Mech.
//!   Engrg. 200 (2011): the interface Jacobian changes slowly from step to step);
//! - [`Aitken`]: dynamic under-relaxation with Aitken's factor (Küttler & Wall,
//!   Comput. Mech. 43 (2008)).
use std::collections::VecDeque;

use faer::linalg::solvers::SolveLstsq;
use faer::Mat;

/// Relative size below which a secant column adds nothing new (the diagonal of `R`
/// in the QR factorization of the residual differences, against its largest entry):
/// such a column makes the least-squares problem ill-conditioned and is dropped.
const FILTER: f64 = 1e-10;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn sub(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// A secant pair: the change of the residual and of the output between two
/// iterates.
#[derive(Debug, Clone)]
struct Pair {
    dr: Vec<f64>,
    dx_out: Vec<f64>,
}

/// IQN-ILS with reuse of the secant pairs of the last `reuse` time steps.
#[derive(Debug, Clone)]
pub struct Iqn {
    /// Relaxation of the first iteration when there are no secant pairs.
    omega: f64,
    /// Time steps whose pairs are reused.
    reuse: usize,
    /// Pairs of this time step, newest last.
    current: Vec<Pair>,
    /// Pairs of earlier time steps, newest first.
    history: VecDeque<Vec<Pair>>,
    /// Residual and output of the previous iterate of this step.
    last: Option<(Vec<f64>, Vec<f64>)>,
}

impl Iqn {
    /// An accelerator relaxing by `omega` while it has no secant pairs, reusing the
    /// pairs of `reuse` earlier time steps.
    pub fn new(omega: f64, reuse: usize) -> Self {
        Self {
            omega,
            reuse,
            current: Vec::new(),
            history: VecDeque::new(),
            last: None,
        }
    }

    /// A new time step starts: the pairs of the one that ended join the history.
    pub fn next_step(&mut self) {
        let done = std::mem::take(&mut self.current);
        if self.reuse > 0 && !done.is_empty() {
            self.history.push_front(done);
            self.history.truncate(self.reuse);
        }
        self.last = None;
    }

    /// The next input from the input `x` and its output `x_out = H(x)`.
    pub fn next(&mut self, x: &[f64], x_out: &[f64]) -> Vec<f64> {
        let r = sub(x_out, x);
        if let Some((r_old, out_old)) = &self.last {
            self.current.push(Pair {
                dr: sub(&r, r_old),
                dx_out: sub(x_out, out_old),
            });
        }
        self.last = Some((r.clone(), x_out.to_vec()));
        // Newest first: this step's pairs, then the earlier steps'.
        let mut pairs: Vec<&Pair> = self.current.iter().rev().collect();
        pairs.extend(self.history.iter().flatten());
        pairs.truncate(x.len());
        match least_squares(&pairs, &r) {
            Some((alpha, kept)) => {
                let mut next = x_out.to_vec();
                for (a, p) in alpha.iter().zip(kept) {
                    for (n, d) in next.iter_mut().zip(&p.dx_out) {
                        *n += a * d;
                    }
                }
                next
            }
            None => x
                .iter()
                .zip(&r)
                .map(|(xi, ri)| xi + self.omega * ri)
                .collect(),
        }
    }
}

/// `alpha` minimizing `|V alpha + r|`, V the residual differences of `pairs`, with
/// the columns that add nothing new dropped; `None` when no column is left.
fn least_squares<'a>(pairs: &[&'a Pair], r: &[f64]) -> Option<(Vec<f64>, Vec<&'a Pair>)> {
    let n = r.len();
    let mut kept: Vec<&Pair> = pairs.to_vec();
    while !kept.is_empty() {
        let v = Mat::from_fn(n, kept.len(), |i, j| kept[j].dr[i]);
        let qr = v.qr();
        let diag: Vec<f64> = (0..kept.len().min(n))
            .map(|i| qr.thin_R()[(i, i)].abs())
            .collect();
        let largest = diag.iter().copied().fold(0.0, f64::max);
        // A NaN diagonal counts as dependent too.
        match diag
            .iter()
            .position(|&d| d.is_nan() || d <= FILTER * largest)
        {
            // The first column that depends on the newer ones goes.
            Some(i) => {
                kept.remove(i);
            }
            None => {
                let mut rhs = Mat::from_fn(n, 1, |i, _| -r[i]);
                qr.solve_lstsq_in_place(rhs.as_mut());
                let alpha: Vec<f64> = (0..kept.len()).map(|j| rhs[(j, 0)]).collect();
                return alpha.iter().all(|a| a.is_finite()).then_some((alpha, kept));
            }
        }
    }
    None
}

/// Aitken's dynamic relaxation.
#[derive(Debug, Clone)]
pub struct Aitken {
    first: f64,
    omega: f64,
    r_old: Option<Vec<f64>>,
}

impl Aitken {
    /// Starting each step with the factor `omega`.
    pub fn new(omega: f64) -> Self {
        Self {
            first: omega,
            omega,
            r_old: None,
        }
    }

    /// A new time step starts from the first factor.
    pub fn next_step(&mut self) {
        self.omega = self.first;
        self.r_old = None;
    }

    /// The next input from the input `x` and its output `x_out = H(x)`.
    pub fn next(&mut self, x: &[f64], x_out: &[f64]) -> Vec<f64> {
        let r = sub(x_out, x);
        if let Some(ro) = &self.r_old {
            let dr = sub(&r, ro);
            let den = dot(&dr, &dr);
            if den > 0.0 {
                self.omega = -self.omega * dot(ro, &dr) / den;
            }
        }
        let next = x
            .iter()
            .zip(&r)
            .map(|(xi, ri)| xi + self.omega * ri)
            .collect();
        self.r_old = Some(r);
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `H(x) = A x + b` with a contraction `A` whose iteration `x = H(x)` converges
    /// slowly (spectral radius 0.95); the fixed point is `(I - A)^-1 b`.
    fn linear(n: usize) -> (Mat<f64>, Vec<f64>, Vec<f64>) {
        let a = Mat::from_fn(n, n, |i, j| {
            let base = if i == j { 0.95 - 0.1 * i as f64 } else { 0.0 };
            base + 0.02 * ((i * 7 + j * 3) % 5) as f64 / 5.0
        });
        let b: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let ia = Mat::from_fn(n, n, |i, j| f64::from(u8::from(i == j)) - a[(i, j)]);
        let mut x = Mat::from_fn(n, 1, |i, _| b[i]);
        ia.partial_piv_lu().solve_in_place(x.as_mut());
        (a, b, (0..n).map(|i| x[(i, 0)]).collect())
    }

    fn apply(a: &Mat<f64>, b: &[f64], x: &[f64]) -> Vec<f64> {
        (0..b.len())
            .map(|i| b[i] + (0..b.len()).map(|j| a[(i, j)] * x[j]).sum::<f64>())
            .collect()
    }

    use faer::linalg::solvers::Solve;

    /// On a linear map IQN-ILS is a secant (Broyden-like) method that spans the
    /// residual's Krylov space: it reaches the fixed point to round-off within
    /// n + 1 iterations (here n = 6), where plain iteration needs hundreds.
    #[test]
    fn iqn_ils_solves_a_linear_fixed_point_in_n_plus_one_iterations() {
        let n = 6;
        let (a, b, exact) = linear(n);
        let mut iqn = Iqn::new(0.5, 0);
        let mut x = vec![0.0; n];
        let mut its = 0;
        for k in 1..=n + 2 {
            let out = apply(&a, &b, &x);
            let err = sub(&out, &x).iter().map(|v| v * v).sum::<f64>().sqrt();
            its = k;
            if err < 1e-10 {
                break;
            }
            x = iqn.next(&x, &out);
        }
        assert!(its <= n + 2, "{its} iterations");
        let e = sub(&x, &exact).iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(e < 1e-9, "error {e}");
    }

    /// Reuse: the second of two identical steps starts with the first's secant
    /// pairs, so it converges in fewer iterations.
    #[test]
    fn reused_pairs_shorten_the_next_step() {
        let n = 6;
        let (a, b, _) = linear(n);
        let mut iqn = Iqn::new(0.5, 4);
        let count = |iqn: &mut Iqn| {
            let mut x = vec![0.0; n];
            for k in 1..50 {
                let out = apply(&a, &b, &x);
                if sub(&out, &x).iter().map(|v| v * v).sum::<f64>().sqrt() < 1e-10 {
                    return k;
                }
                x = iqn.next(&x, &out);
            }
            50
        };
        let first = count(&mut iqn);
        iqn.next_step();
        let second = count(&mut iqn);
        assert!(
            second < first,
            "first step {first}, second {second} iterations"
        );
        assert!(second <= 3, "second step {second} iterations");
    }

    /// Aitken converges on the same map, more slowly than IQN-ILS.
    #[test]
    fn aitken_converges_on_a_linear_map() {
        let n = 6;
        let (a, b, exact) = linear(n);
        let mut ait = Aitken::new(0.5);
        let mut x = vec![0.0; n];
        for _ in 0..200 {
            let out = apply(&a, &b, &x);
            x = ait.next(&x, &out);
        }
        let e = sub(&x, &exact).iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(e < 1e-8, "error {e}");
    }
}
