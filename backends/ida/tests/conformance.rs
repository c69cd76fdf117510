//! wingdyn-solver's conformance suite for IDA on every form up to index 3 (the
//! checks, problems and closed-form references are in `wingdyn_solver::conformance`).
//!
//! IDA at rtol = atol = tol. Global error / tol measured up to 14.8 at tol 1e-5 and
//! 52.8 at tol 1e-8 (the index-0 forms; printed by the tests): BDF's error test
//! bounds the local error of each step, and on the undamped oscillators those local
//! errors add up over the ~10^2 to 10^3 steps of the run. C = 100, twice the largest
//! measured ratio (a regression bound). Dense output (IDAGetDky, the interpolating
//! polynomial of the current order) measured up to 19.3: 50.
//!
//! `reset` repeats the first run only within 1e-7 at tol 1e-8 (2 x the measured
//! 5.0e-8, index-1 forms; 2.5e-15 on the explicit form), not to the bit:
//! IDACalcIC starts its Newton iteration from the `y'` IDA holds (zero after
//! `init`, the last derivative after `reset`) and stops within its own tolerance, so
//! the consistent start (index-1 multiplier -1.5000000000000002 against
//! -1.4999999999999982, and `y'`) and with it the first step differ, and the rerun
//! follows the solution within the integration tolerance.
use wingdyn_ida::Ida;
use wingdyn_solver::conformance::Subject;
use wingdyn_solver::Form;

wingdyn_solver::conformance_tests!(Subject::<Ida> {
    make: |tol| Ida::new(tol, tol),
    accepts: &[
        Form::Explicit,
        Form::Mass { index: 0 },
        Form::Mass { index: 1 },
        Form::Mass { index: 2 },
        Form::Mass { index: 3 },
        Form::Implicit { index: 0 },
        Form::Implicit { index: 1 },
        Form::Implicit { index: 2 },
        Form::Implicit { index: 3 },
    ],
    error_constant: 100.0,
    dense_constant: 50.0,
    rerun_tolerance: 1e-7,
    adaptive: true,
});
