//! wingdyn-solver's conformance suite for diffsol's BDF, ESDIRK3(4) and TR-BDF2 on
//! the explicit and index-0/1 mass forms (the checks, problems and closed-form
//! references are in `wingdyn_solver::conformance`).
//!
//! Every method at rtol = atol = tol. Each step's local error is held below the
//! tolerance; on the suite's undamped oscillators those local errors are not damped
//! and add up over the steps, so the global error exceeds tol by a method-dependent
//! factor, largest for the low-order SDIRK methods with their many steps. The
//! constants are regression bounds, twice the largest ratio measured (printed by the
//! tests).
use wingdyn_diffsol::{DiffsolBdf, DiffsolSdirk};
use wingdyn_solver::conformance::Subject;
use wingdyn_solver::Form;

const ACCEPTS: &[Form] = &[
    Form::Explicit,
    Form::Mass { index: 0 },
    Form::Mass { index: 1 },
];

/// Global error / tol measured up to 13.1 (tol 1e-5) and 49.5 (tol 1e-8): C = 100;
/// dense output up to 4.4: 10.
mod bdf {
    use super::*;
    wingdyn_solver::conformance_tests!(Subject::<DiffsolBdf> {
        make: |tol| DiffsolBdf::new(tol, tol),
        accepts: ACCEPTS,
        error_constant: 100.0,
        dense_constant: 10.0,
        rerun_tolerance: 0.0,
        adaptive: true,
    });
}

/// Global error / tol measured up to 34.4 (tol 1e-5) and 237 (tol 1e-8): C = 500;
/// dense output up to 57: 120.
mod esdirk34 {
    use super::*;
    wingdyn_solver::conformance_tests!(Subject::<DiffsolSdirk> {
        make: |tol| DiffsolSdirk::new(tol, tol),
        accepts: ACCEPTS,
        error_constant: 500.0,
        dense_constant: 120.0,
        rerun_tolerance: 0.0,
        adaptive: true,
    });
}

/// Second order: global error / tol measured up to 117 (tol 1e-5) and 1483
/// (tol 1e-8): C = 3000; dense output up to 708: 1500.
mod tr_bdf2 {
    use super::*;
    wingdyn_solver::conformance_tests!(Subject::<DiffsolSdirk> {
        make: |tol| DiffsolSdirk::tr_bdf2(tol, tol),
        accepts: ACCEPTS,
        error_constant: 3000.0,
        dense_constant: 1500.0,
        rerun_tolerance: 0.0,
        adaptive: true,
    });
}
