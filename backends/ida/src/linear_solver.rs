//! faer's LU as IDA's linear solver: a SUNDIALS direct solver over the dense matrix
//! that IDA fills through the Jacobian callback, factored by [`NewtonLu`], which is
//! sparse on the matrix's own pattern (kept from one Jacobian to the next) and dense
//! only for small or full matrices. The natural-coordinate DAEs give IDA iteration
//! matrices of 100 to 400 unknowns with a few per cent nonzeros, where SUNDIALS'
//! dense LU spends `2 N^2` flops on every Newton iteration's solve.
use std::ffi::{c_int, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr::NonNull;

use faer::{MatMut, MatRef};
use sundials_sys as sun;
use wingdyn_solver::NewtonLu;

use crate::ffi::{self, Context};

/// What the solver keeps between IDA's calls.
struct Content {
    n: usize,
    lu: Option<NewtonLu>,
}

/// Recoverable failure: IDA retries the step with a smaller one.
const RECOVERABLE: c_int = sun::SUNLS_PACKAGE_FAIL_REC as c_int;
/// Unrecoverable failure (bad arguments, or a panic caught before it reached C).
const UNRECOVERABLE: c_int = -1;

/// The solver's content.
///
/// # Safety
/// `s` must be a solver made by [`LinearSolver::faer_lu`], not yet freed.
unsafe fn content<'a>(s: sun::SUNLinearSolver) -> Option<&'a mut Content> {
    unsafe { ((*s).content as *mut Content).as_mut() }
}

unsafe extern "C" fn get_type(_s: sun::SUNLinearSolver) -> sun::SUNLinearSolver_Type {
    sun::SUNLinearSolver_Type_SUNLINEARSOLVER_DIRECT
}

unsafe extern "C" fn get_id(_s: sun::SUNLinearSolver) -> sun::SUNLinearSolver_ID {
    sun::SUNLinearSolver_ID_SUNLINEARSOLVER_CUSTOM
}

/// Factor IDA's matrix `a` (dense, `n x n`, column-major).
unsafe extern "C" fn setup(s: sun::SUNLinearSolver, a: sun::SUNMatrix) -> c_int {
    // SAFETY: IDA passes the solver it was given and its n x n dense matrix.
    let Some(c) = (unsafe { content(s) }) else {
        return UNRECOVERABLE;
    };
    if a.is_null() {
        return UNRECOVERABLE;
    }
    let (data, rows) = unsafe { (sun::SUNDenseMatrix_Data(a), sun::SUNDenseMatrix_Rows(a)) };
    if data.is_null() || rows as usize != c.n {
        return UNRECOVERABLE;
    }
    let n = c.n;
    // SAFETY: a dense matrix of n rows and n columns holds n * n contiguous values.
    let values = unsafe { std::slice::from_raw_parts(data, n * n) };
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let a = MatRef::from_column_major_slice(values, n, n);
        c.lu = Some(NewtonLu::factor(a, c.lu.take()));
    }));
    match outcome {
        Ok(()) => 0,
        Err(_) => UNRECOVERABLE,
    }
}

/// `x = A^-1 b` with the last factorization; a non-finite solution (a singular
/// matrix) is a recoverable failure.
unsafe extern "C" fn solve(
    s: sun::SUNLinearSolver,
    _a: sun::SUNMatrix,
    x: sun::N_Vector,
    b: sun::N_Vector,
    _tol: sun::sunrealtype,
) -> c_int {
    // SAFETY: as in `setup`; x and b are serial vectors of length n.
    let Some(c) = (unsafe { content(s) }) else {
        return UNRECOVERABLE;
    };
    let n = c.n;
    let Some(lu) = c.lu.as_mut() else {
        return UNRECOVERABLE;
    };
    let (xs, bs) = unsafe { (ffi::slice_mut(x, n), ffi::slice(b, n)) };
    if xs.as_ptr() != bs.as_ptr() {
        xs.copy_from_slice(bs);
    }
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        lu.solve(MatMut::from_column_major_slice_mut(xs, n, 1));
    }));
    match outcome {
        Ok(()) if xs.iter().all(|v| v.is_finite()) => 0,
        Ok(()) => RECOVERABLE,
        Err(_) => UNRECOVERABLE,
    }
}

unsafe extern "C" fn free(s: sun::SUNLinearSolver) -> sun::SUNErrCode {
    if s.is_null() {
        return 0;
    }
    // SAFETY: the content was boxed in `faer_lu` and is dropped once, here.
    unsafe {
        let c = (*s).content as *mut Content;
        if !c.is_null() {
            drop(Box::from_raw(c));
            (*s).content = std::ptr::null_mut();
        }
        sun::SUNLinSolFreeEmpty(s);
    }
    0
}

/// IDA's linear solver, freed on drop.
pub(crate) struct LinearSolver {
    ls: NonNull<sun::_generic_SUNLinearSolver>,
}

impl LinearSolver {
    /// The faer LU for `n` unknowns.
    pub(crate) fn faer_lu(n: usize, ctx: &Context) -> Option<Self> {
        // SAFETY: FFI constructor; it allocates an empty ops table.
        let ls = NonNull::new(unsafe { sun::SUNLinSolNewEmpty(ctx.raw()) })?;
        let s = ls.as_ptr();
        // SAFETY: `s` and its ops table were just allocated; the content is owned
        // by the solver from here and dropped by `free`.
        unsafe {
            let ops = (*s).ops;
            if ops.is_null() {
                sun::SUNLinSolFreeEmpty(s);
                return None;
            }
            (*s).content = Box::into_raw(Box::new(Content { n, lu: None })) as *mut c_void;
            (*ops).gettype = Some(get_type);
            (*ops).getid = Some(get_id);
            (*ops).setup = Some(setup);
            (*ops).solve = Some(solve);
            (*ops).free = Some(free);
        }
        Some(Self { ls })
    }

    pub(crate) fn raw(&self) -> sun::SUNLinearSolver {
        self.ls.as_ptr()
    }
}

impl Drop for LinearSolver {
    fn drop(&mut self) {
        // SAFETY: made by `faer_lu`; SUNLinSolFree calls `free` once.
        unsafe {
            sun::SUNLinSolFree(self.raw());
        }
    }
}
