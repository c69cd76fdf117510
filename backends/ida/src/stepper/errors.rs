//! IDA's return codes as typed [`SolverError`]s, with the problem's own error (or a
//! non-finite value) seen in a callback taking precedence over the code.
use std::ffi::c_int;

use sundials_sys as sun;
use wingdyn_solver::{Problem, SolverError};

use super::IdaStepper;
use crate::ffi;

impl<P: Problem> IdaStepper<P> {
    /// Map a return code of a set-up call to an error.
    pub(super) fn check(&mut self, flag: c_int) -> Result<(), SolverError> {
        if flag >= 0 {
            Ok(())
        } else {
            Err(self.error_for(flag, self.t))
        }
    }

    /// The time IDA's solution has reached (its internal `tn`).
    pub(super) fn ida_time(&self) -> f64 {
        let mut t = self.t;
        // SAFETY: valid memory and out pointer.
        unsafe { sun::IDAGetCurrentTime(self.mem.raw(), &mut t) };
        t
    }

    /// The typed error for an IDA failure `flag` with the solution at `t`.
    pub(super) fn error_for(&mut self, flag: c_int, t: f64) -> SolverError {
        let detail = self.ctx.log().take();
        if let Some(source) = self.user.error.take() {
            self.user.nonfinite = None;
            return SolverError::Problem { t, source };
        }
        let code = ffi::flag_name(flag);
        let detail = if detail.is_empty() {
            code.clone()
        } else {
            detail
        };
        match flag {
            sun::IDA_TOO_MUCH_WORK => SolverError::TooManySteps {
                t,
                max_steps: self.opts.max_steps,
            },
            sun::IDA_CONV_FAIL => SolverError::NonlinearConvergence { t, detail },
            sun::IDA_ERR_FAIL => {
                let mut h = 0.0;
                // SAFETY: valid memory and out pointer.
                unsafe { sun::IDAGetCurrentStep(self.mem.raw(), &mut h) };
                SolverError::StepSizeUnderflow { t, h }
            }
            sun::IDA_LSETUP_FAIL | sun::IDA_LSOLVE_FAIL => match self.user.nonfinite.take() {
                Some(component) => SolverError::NonFinite { t, component },
                None => SolverError::LinearSolve { t, detail },
            },
            sun::IDA_REP_RES_ERR | sun::IDA_RES_FAIL | sun::IDA_FIRST_RES_FAIL => {
                match self.user.nonfinite.take() {
                    Some(component) => SolverError::NonFinite { t, component },
                    None => SolverError::Backend {
                        backend: "ida",
                        t,
                        code,
                        detail,
                    },
                }
            }
            _ => SolverError::Backend {
                backend: "ida",
                t,
                code,
                detail,
            },
        }
    }
}
