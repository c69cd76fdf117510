//! Owned wrappers around the SUNDIALS objects IDA needs: the context (with an error
//! handler that collects messages instead of printing them), serial vectors, the dense
//! matrix and the IDA memory (the linear solver is in `linear_solver`). Each is freed on drop.
//!
//! Everything here holds raw pointers, so none of it is `Send` or `Sync`.
use std::cell::RefCell;
use std::ffi::{c_char, c_int, c_void, CStr};
use std::ptr::{self, NonNull};

use sundials_sys as sun;

/// Messages that SUNDIALS' error handler reported, oldest first.
#[derive(Default)]
pub(crate) struct ErrorLog {
    messages: RefCell<Vec<String>>,
}

impl ErrorLog {
    /// Take every message collected so far, joined by "; ".
    pub(crate) fn take(&self) -> String {
        let mut m = self.messages.borrow_mut();
        let s = m.join("; ");
        m.clear();
        s
    }
}

/// The error handler pushed onto the context: store the message, print nothing.
unsafe extern "C" fn collect_error(
    _line: c_int,
    func: *const c_char,
    _file: *const c_char,
    msg: *const c_char,
    err_code: sun::SUNErrCode,
    err_user_data: *mut c_void,
    _sunctx: sun::SUNContext,
) {
    // Never unwind into C.
    let _ = std::panic::catch_unwind(|| {
        if err_user_data.is_null() {
            return;
        }
        // SAFETY: the pointer is the ErrorLog boxed in `Context`, alive as long as the
        // context; C strings from SUNDIALS are NUL-terminated or null.
        let log = unsafe { &*(err_user_data as *const ErrorLog) };
        let text = |p: *const c_char| {
            if p.is_null() {
                String::new()
            } else {
                unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
            }
        };
        let entry = format!("{} (code {}): {}", text(func), err_code, text(msg));
        if let Ok(mut m) = log.messages.try_borrow_mut() {
            if m.len() < 32 {
                m.push(entry);
            }
        }
    });
}

/// A SUNDIALS context with the collecting error handler.
pub(crate) struct Context {
    ctx: sun::SUNContext,
    log: Box<ErrorLog>,
}

impl Context {
    pub(crate) fn new() -> Option<Self> {
        let mut ctx: sun::SUNContext = ptr::null_mut();
        // SAFETY: plain FFI constructor; the out pointer is valid.
        let rc = unsafe { sun::SUNContext_Create(sun::SUN_COMM_NULL, &mut ctx) };
        if rc != 0 || ctx.is_null() {
            return None;
        }
        let log = Box::<ErrorLog>::default();
        // SAFETY: ctx is valid; the log outlives the context (freed after it in Drop).
        unsafe {
            sun::SUNContext_ClearErrHandlers(ctx);
            sun::SUNContext_PushErrHandler(
                ctx,
                Some(collect_error),
                &*log as *const ErrorLog as *mut c_void,
            );
            // Warnings go through the logger, which prints to stderr by default.
            let mut logger: sun::SUNLogger = ptr::null_mut();
            if sun::SUNContext_GetLogger(ctx, &mut logger) == 0 && !logger.is_null() {
                sun::SUNLogger_SetWarningFilename(logger, c"".as_ptr());
            }
        }
        Some(Self { ctx, log })
    }

    pub(crate) fn raw(&self) -> sun::SUNContext {
        self.ctx
    }

    pub(crate) fn log(&self) -> &ErrorLog {
        &self.log
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: created by SUNContext_Create, freed once.
        unsafe {
            sun::SUNContext_Free(&mut self.ctx);
        }
    }
}

/// A serial N_Vector owning its data.
pub(crate) struct Vector {
    v: NonNull<sun::_generic_N_Vector>,
    n: usize,
}

impl Vector {
    pub(crate) fn new(n: usize, ctx: &Context) -> Option<Self> {
        // SAFETY: FFI constructor.
        let v = unsafe { sun::N_VNew_Serial(n as sun::sunindextype, ctx.raw()) };
        let v = NonNull::new(v)?;
        let mut s = Self { v, n };
        s.as_mut_slice().fill(0.0);
        Some(s)
    }

    pub(crate) fn from_slice(data: &[f64], ctx: &Context) -> Option<Self> {
        let mut v = Self::new(data.len(), ctx)?;
        v.as_mut_slice().copy_from_slice(data);
        Some(v)
    }

    pub(crate) fn raw(&self) -> sun::N_Vector {
        self.v.as_ptr()
    }

    pub(crate) fn as_slice(&self) -> &[f64] {
        if self.n == 0 {
            return &[];
        }
        // SAFETY: a serial vector of length n owns n contiguous f64.
        unsafe { std::slice::from_raw_parts(sun::N_VGetArrayPointer(self.raw()), self.n) }
    }

    pub(crate) fn as_mut_slice(&mut self) -> &mut [f64] {
        if self.n == 0 {
            return &mut [];
        }
        // SAFETY: as above, and &mut self gives exclusive access.
        unsafe { std::slice::from_raw_parts_mut(sun::N_VGetArrayPointer(self.raw()), self.n) }
    }
}

impl Drop for Vector {
    fn drop(&mut self) {
        // SAFETY: created by N_VNew_Serial, freed once.
        unsafe { sun::N_VDestroy(self.raw()) }
    }
}

/// View of a serial N_Vector handed to a callback.
///
/// # Safety
/// `v` must be a valid serial vector of length `n` that outlives the slice.
pub(crate) unsafe fn slice<'a>(v: sun::N_Vector, n: usize) -> &'a [f64] {
    if n == 0 {
        return &[];
    }
    std::slice::from_raw_parts(sun::N_VGetArrayPointer(v), n)
}

/// Mutable view of a serial N_Vector handed to a callback.
///
/// # Safety
/// As [`slice`], and no other reference to the data may be alive.
pub(crate) unsafe fn slice_mut<'a>(v: sun::N_Vector, n: usize) -> &'a mut [f64] {
    if n == 0 {
        return &mut [];
    }
    std::slice::from_raw_parts_mut(sun::N_VGetArrayPointer(v), n)
}

/// A dense SUNMatrix.
pub(crate) struct DenseMatrix {
    m: NonNull<sun::_generic_SUNMatrix>,
}

impl DenseMatrix {
    pub(crate) fn new(n: usize, ctx: &Context) -> Option<Self> {
        let n = n as sun::sunindextype;
        // SAFETY: FFI constructor.
        let m = unsafe { sun::SUNDenseMatrix(n, n, ctx.raw()) };
        Some(Self {
            m: NonNull::new(m)?,
        })
    }

    pub(crate) fn raw(&self) -> sun::SUNMatrix {
        self.m.as_ptr()
    }
}

impl Drop for DenseMatrix {
    fn drop(&mut self) {
        // SAFETY: created by SUNDenseMatrix, freed once.
        unsafe { sun::SUNMatDestroy(self.raw()) }
    }
}

/// The IDA integrator memory.
pub(crate) struct IdaMem {
    mem: NonNull<c_void>,
}

impl IdaMem {
    pub(crate) fn new(ctx: &Context) -> Option<Self> {
        // SAFETY: FFI constructor.
        let mem = unsafe { sun::IDACreate(ctx.raw()) };
        Some(Self {
            mem: NonNull::new(mem)?,
        })
    }

    pub(crate) fn raw(&self) -> *mut c_void {
        self.mem.as_ptr()
    }
}

impl Drop for IdaMem {
    fn drop(&mut self) {
        let mut p = self.mem.as_ptr();
        // SAFETY: created by IDACreate, freed once.
        unsafe { sun::IDAFree(&mut p) }
    }
}

/// The symbolic name of an IDA return flag, such as `IDA_CONV_FAIL`.
pub(crate) fn flag_name(flag: c_int) -> String {
    // SAFETY: IDAGetReturnFlagName returns a freshly malloc'ed C string.
    unsafe {
        let p = sun::IDAGetReturnFlagName(flag as std::ffi::c_long);
        if p.is_null() {
            return format!("IDA flag {flag}");
        }
        let s = CStr::from_ptr(p).to_string_lossy().into_owned();
        libc_free(p as *mut c_void);
        s
    }
}

extern "C" {
    #[link_name = "free"]
    fn libc_free(p: *mut c_void);
}
