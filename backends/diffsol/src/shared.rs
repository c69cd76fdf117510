//! What diffsol's closures share with the stepper ([`Shared`]: the wingdyn problem,
//! the mass matrix, the first problem error, the Jacobian cache and the call
//! counters), the calls that turn problem errors and panics into NaN outputs plus a
//! stored error, and the lifetime erasure of the closures that reach it.
use std::cell::{Cell, RefCell};
use std::panic::{catch_unwind, AssertUnwindSafe};

use wingdyn_solver::{panic_message, DenseMatrix, Problem, ProblemError};

pub(crate) type RhsFnA<'a> = Box<dyn Fn(&[f64], &[f64], f64, &mut [f64]) + 'a>;
pub(crate) type JacFnA<'a> = Box<dyn Fn(&[f64], &[f64], f64, &[f64], &mut [f64]) + 'a>;
pub(crate) type MassFnA<'a> = Box<dyn Fn(&[f64], &[f64], f64, f64, &mut [f64]) + 'a>;
pub(crate) type RhsFn = RhsFnA<'static>;
pub(crate) type JacFn = JacFnA<'static>;
pub(crate) type MassFn = MassFnA<'static>;

pub(crate) struct JacCache {
    pub(crate) valid: bool,
    pub(crate) t: f64,
    pub(crate) y: Vec<f64>,
    pub(crate) m: DenseMatrix,
}

/// What the closures share with the stepper.
pub(crate) struct Shared<P> {
    pub(crate) problem: RefCell<P>,
    pub(crate) n: usize,
    pub(crate) mass: Option<DenseMatrix>,
    pub(crate) error: RefCell<Option<ProblemError>>,
    pub(crate) jac: RefCell<JacCache>,
    pub(crate) rhs_evals: Cell<usize>,
    pub(crate) jac_evals: Cell<usize>,
}

impl<P: Problem> Shared<P> {
    pub(crate) fn failed(&self) -> bool {
        self.error.borrow().is_some()
    }

    pub(crate) fn fail(&self, e: ProblemError, out: &mut [f64]) {
        self.error.borrow_mut().get_or_insert(e);
        out.fill(f64::NAN);
    }

    fn call(
        &self,
        out: &mut [f64],
        what: &str,
        f: impl FnOnce(&mut P, &mut [f64]) -> Result<(), ProblemError>,
    ) {
        if self.failed() {
            out.fill(f64::NAN);
            return;
        }
        let r = catch_unwind(AssertUnwindSafe(|| match self.problem.try_borrow_mut() {
            Ok(mut p) => f(&mut p, out),
            Err(_) => Err(ProblemError::msg("re-entrant call of the problem")),
        }));
        match r {
            Ok(Ok(())) => {}
            Ok(Err(e)) => self.fail(e, out),
            Err(p) => self.fail(
                ProblemError::msg(format!("panic in {what}: {}", panic_message(p.as_ref()))),
                out,
            ),
        }
    }

    pub(crate) fn rhs(&self, t: f64, x: &[f64], y: &mut [f64]) {
        self.rhs_evals.set(self.rhs_evals.get() + 1);
        self.call(y, "rhs", |p, out| p.rhs(t, x, out));
    }

    /// `y = J(t, x) v`, evaluating the Jacobian once per `(t, x)`.
    pub(crate) fn jac_mul(&self, t: f64, x: &[f64], v: &[f64], y: &mut [f64]) {
        if self.failed() {
            y.fill(f64::NAN);
            return;
        }
        let mut c = self.jac.borrow_mut();
        if !(c.valid && c.t == t && c.y == x) {
            c.valid = false;
            let JacCache { m, .. } = &mut *c;
            for j in 0..self.n {
                for i in 0..self.n {
                    m[(i, j)] = 0.0;
                }
            }
            self.jac_evals.set(self.jac_evals.get() + 1);
            let mut ok = true;
            let r = catch_unwind(AssertUnwindSafe(|| match self.problem.try_borrow_mut() {
                Ok(mut p) => p.rhs_jacobian(t, x, m),
                Err(_) => Err(ProblemError::msg("re-entrant call of the problem")),
            }));
            match r {
                Ok(Ok(())) => {}
                Ok(Err(e)) => {
                    ok = false;
                    self.fail(e, y);
                }
                Err(p) => {
                    ok = false;
                    let msg = format!("panic in Jacobian: {}", panic_message(p.as_ref()));
                    self.fail(ProblemError::msg(msg), y);
                }
            }
            if !ok {
                return;
            }
            c.t = t;
            c.y.copy_from_slice(x);
            c.valid = true;
        }
        // Column by column, skipping the zero entries of `v`: diffsol assembles a
        // dense Jacobian from n unit vectors, so each product costs n, not n^2.
        y.fill(0.0);
        for (j, &vj) in v.iter().enumerate().take(self.n) {
            if vj != 0.0 {
                for (yi, mij) in y.iter_mut().zip(c.m.col_as_slice(j)) {
                    *yi += mij * vj;
                }
            }
        }
    }

    /// `y = M v + beta y`.
    pub(crate) fn mass_mul(&self, v: &[f64], beta: f64, y: &mut [f64]) {
        match &self.mass {
            Some(m) => {
                for (i, yi) in y.iter_mut().enumerate() {
                    let mut s = 0.0;
                    for (j, vj) in v.iter().enumerate() {
                        s += m[(i, j)] * vj;
                    }
                    *yi = s + beta * *yi;
                }
            }
            None => {
                for (yi, vi) in y.iter_mut().zip(v) {
                    *yi = vi + beta * *yi;
                }
            }
        }
    }
}

/// Forget the lifetime of a closure that reaches the shared cell.
///
/// # Safety
/// The closure must not be called after the data it borrows is freed; the stepper
/// guarantees this by dropping the diffsol problem (which owns the closure) before
/// the shared cell.
pub(crate) unsafe fn erase_rhs<'a>(f: RhsFnA<'a>) -> RhsFn {
    std::mem::transmute::<RhsFnA<'a>, RhsFn>(f)
}

/// # Safety
/// As [`erase_rhs`].
pub(crate) unsafe fn erase_jac<'a>(f: JacFnA<'a>) -> JacFn {
    std::mem::transmute::<JacFnA<'a>, JacFn>(f)
}

/// # Safety
/// As [`erase_rhs`].
pub(crate) unsafe fn erase_mass<'a>(f: MassFnA<'a>) -> MassFn {
    std::mem::transmute::<MassFnA<'a>, MassFn>(f)
}
