//! wingdyn-solver's conformance suite for RK4 and Dopri5 (the checks, problems and
//! closed-form references are in `wingdyn_solver::conformance`).
//!
//! The constants are regression bounds: twice the largest ratio measured over the
//! suite's problems (printed by the tests).
use wingdyn_solver::conformance::Subject;
use wingdyn_solver::Form;

/// Dopri5 at rtol = atol = tol. Global error / tol measured 1.4 (tol 1e-5) and 2.3
/// (tol 1e-8), dense output 1.3: C = 5 and 5. Its fifth-order steps keep the
/// accumulated local errors (each below tol |y|) near the tolerance over the
/// period of the run.
mod dopri5 {
    use super::*;
    use wingdyn_rk::Dopri5;
    wingdyn_solver::conformance_tests!(Subject::<Dopri5> {
        make: |tol| Dopri5::new(tol, tol),
        accepts: &[Form::Explicit],
        error_constant: 5.0,
        dense_constant: 5.0,
        rerun_tolerance: 0.0,
        adaptive: true,
    });
}

/// RK4 has no tolerance: `tol` maps to the step dt = tol^(1/4), so that the global
/// error K dt^4 of a fourth-order method is K tol. Measured K = 1.01 (tol 1e-5,
/// dt = 0.056) and 1.00 (tol 1e-8, dt = 0.01), dense output (cubic Hermite) 0.34:
/// C = 2 and 2. Not error-controlled, so the blow-up check does not apply.
mod rk4 {
    use super::*;
    use wingdyn_rk::Rk4;
    wingdyn_solver::conformance_tests!(Subject::<Rk4> {
        make: |tol| Rk4::new(tol.powf(0.25)),
        accepts: &[Form::Explicit],
        error_constant: 2.0,
        dense_constant: 2.0,
        rerun_tolerance: 0.0,
        adaptive: false,
    });
}

/// Generalized-alpha has no tolerance either: `tol` maps to the step dt = tol^(1/2)
/// of a second-order method, with rho_inf = 0.95 (the least numerical damping its
/// index-3 form allows, so the error on the undamped oscillators is mostly the phase
/// error). Not error-controlled: no blow-up check. Measured error / tol on the explicit
/// form: 2.48 (tol 1e-5 and 1e-8; the trapezoidal rule's phase error (omega h)^2
/// omega t / 12 on the oscillator of omega = 2); on the index-3 form 1.00: C = 6.
mod generalized_alpha {
    use super::*;
    use wingdyn_rk::GeneralizedAlpha;
    wingdyn_solver::conformance_tests!(Subject::<GeneralizedAlpha> {
        make: |tol| GeneralizedAlpha::new(tol.sqrt(), wingdyn_rk::INDEX3_RHO_MAX),
        accepts: &[Form::Explicit, Form::Mass { index: 3 }],
        error_constant: 6.0,
        dense_constant: 6.0,
        rerun_tolerance: 0.0,
        adaptive: false,
    });
}

/// Adaptive generalized-alpha controls the local error of the coordinates per step,
/// C h^3 q''', so its global error grows as rtol^(2/3) (h ~ rtol^(1/3) over
/// 1/h steps of a second-order method): `tol` maps to rtol = atol = tol^(3/2), for
/// which the global error is proportional to tol. rho_inf = 0.95 as above. The
/// suite's blow-up problem y' = y^2 is first order, which the adaptive step does
/// not take (it needs second-order coordinates); tests/galpha_adaptive.rs runs its
/// second-order form. Measured error / tol 8.39 and 8.45 (explicit, tol 1e-5 and
/// 1e-8: the same ratio three decades apart confirms the rtol^(2/3) law), 5.17 and
/// 6.11 (index 3); dense output 2.06 and 2.63: C = 20 and 6.
mod generalized_alpha_adaptive {
    use super::*;
    use wingdyn_rk::GeneralizedAlpha;
    wingdyn_solver::conformance_tests!(Subject::<GeneralizedAlpha> {
        make: |tol| {
            let local = tol.powf(1.5);
            GeneralizedAlpha::adaptive(local, local, wingdyn_rk::INDEX3_RHO_MAX)
        },
        accepts: &[Form::Explicit, Form::Mass { index: 3 }],
        error_constant: 20.0,
        dense_constant: 6.0,
        rerun_tolerance: 0.0,
        adaptive: false,
    });
}

/// ALI3-P has no tolerance: `tol` maps to the step dt = tol^(1/2) of a second-order
/// method, on the index-3 form only (the others are refused). Not error-controlled:
/// no blow-up check.
mod ali3p {
    use super::*;
    use wingdyn_rk::Ali3p;
    wingdyn_solver::conformance_tests!(Subject::<Ali3p> {
        make: |tol| Ali3p::new(tol.sqrt()),
        accepts: &[Form::Mass { index: 3 }],
        error_constant: 6.0,
        dense_constant: 6.0,
        rerun_tolerance: 0.0,
        adaptive: false,
    });
}
