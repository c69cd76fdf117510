//! Generalized-alpha with its step chosen from the local error estimate
//! `C h^2 (a_n+1 - a_n)` of the coordinates (`wingdyn_rk::GeneralizedAlpha::adaptive`).
//!
//! The constant `C` comes from the Taylor expansion of the position update with the
//! method's accelerations lagging the true ones by `delta h`; here it is checked
//! against the true local error of single steps, in closed forms in rho_inf that the
//! method's code does not use (it evaluates the constants from its coefficients):
//! `C = 1/12 + delta^2 / 4` with Chung & Hulbert's coefficients (`delta = a_m - a_f
//! = (rho - 1) / (rho + 1)`; the index-3 form), and `C = (rho^2 - rho + 1) / (3 (1
//! + rho)^2)` with Jansen, Whiting & Hulbert's (the first-order form; the series of
//! its step on `y' = lambda y`).
use wingdyn_rk::{Dopri5, GeneralizedAlpha};
use wingdyn_solver::{solve, DenseMatrix, Form, Method, Problem, ProblemError, Stepper};

const G: f64 = 9.81;
const L: f64 = 1.0;
const THETA0: f64 = 1.0;

/// The pendulum's angle, `theta'' = -(g/l) sin theta`, `y = [theta, theta']`: as an
/// explicit ODE (the first-order method) or as a second-order system with no
/// constraints in the index-3 form (Chung & Hulbert's method).
struct Angle {
    form: Form,
    mass: DenseMatrix,
}

impl Angle {
    fn new(form: Form) -> Self {
        Self {
            form,
            mass: DenseMatrix::from_fn(2, 2, |i, j| f64::from(u8::from(i == j))),
        }
    }
}

impl Problem for Angle {
    fn dim(&self) -> usize {
        2
    }
    fn form(&self) -> Form {
        self.form
    }
    fn mass(&self) -> Option<&DenseMatrix> {
        (self.form != Form::Explicit).then_some(&self.mass)
    }
    fn second_order_coordinates(&self) -> Option<usize> {
        Some(1)
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        f[0] = y[1];
        f[1] = -(G / L) * y[0].sin();
        Ok(())
    }
}

/// The exact angle `h` after `(theta, theta')` (Dopri5 at rtol 1e-13: 1e-13 rad,
/// far below the local errors of 1e-7 measured against it).
fn exact_after(y: &[f64], h: f64) -> f64 {
    let sol = solve(
        &Dopri5::new(1e-13, 1e-15),
        Angle::new(Form::Explicit),
        0.0,
        y,
        &[h],
        false,
    )
    .expect("reference");
    sol.y[0][0]
}

/// `(true local error, h^2 (a_n+1 - a_n))` of the step of size `h` after `steps`
/// fixed steps (the start's transient has decayed by then), for the form's method
/// at `rho`. The first-order method's `yp` is its rate, whose second half is the
/// acceleration `a`; the index-3 method's `yp` holds the true accelerations `vd`,
/// from which `a` follows by its recurrence `(1 - a_m) a_n+1 + a_m a_n = (1 - a_f)
/// vd_n+1 + a_f vd_n` from `a_0 = vd_0`.
fn one_step(form: Form, rho: f64, h: f64, steps: usize) -> (f64, f64) {
    let mut s = GeneralizedAlpha::new(h, rho)
        .init(Angle::new(form), 0.0, &[THETA0, 0.0])
        .expect("init");
    let (am, af) = ((2.0 * rho - 1.0) / (rho + 1.0), rho / (rho + 1.0));
    let index3 = form != Form::Explicit;
    let (mut acc, mut vd) = (s.yp()[1], s.yp()[1]);
    let (mut y_n, mut a_n) = (Vec::new(), 0.0);
    for k in 1..=steps + 1 {
        if k == steps + 1 {
            (y_n, a_n) = (s.y().to_vec(), acc);
        }
        s.advance_to(k as f64 * h).expect("step");
        let vd_new = s.yp()[1];
        acc = if index3 {
            ((1.0 - af) * vd_new + af * vd - am * acc) / (1.0 - am)
        } else {
            vd_new
        };
        vd = vd_new;
    }
    (s.y()[0] - exact_after(&y_n, h), h * h * (acc - a_n))
}

/// The estimate's constant against the true local error of a step: the ratio of the
/// error to `h^2 (a_n+1 - a_n)` tends to `C` as `h -> 0` (the next term is O(h)
/// relative). At h = 5 ms, 100 steps into the swing (local errors about 3e-7 rad),
/// within 1 % of the closed form at rho_inf 1, 0.8 and 0.5 for both forms (measured
/// within 0.04 % to 0.28 %).
#[test]
fn the_estimate_has_the_constant_of_the_local_error() {
    let h = 0.005;
    for rho in [1.0, 0.8, 0.5] {
        for form in [Form::Explicit, Form::Mass { index: 3 }] {
            if form != Form::Explicit && rho > wingdyn_rk::INDEX3_RHO_MAX {
                continue;
            }
            let expected = if form == Form::Explicit {
                (rho * rho - rho + 1.0) / (3.0 * (1.0 + rho).powi(2))
            } else {
                let d = (2.0 * rho - 1.0) / (rho + 1.0) - rho / (rho + 1.0);
                1.0 / 12.0 + 0.25 * d * d
            };
            let (err, scale) = one_step(form, rho, h, 100);
            let ratio = err / scale;
            println!(
                "{form:?} rho_inf {rho}: local error {err:.3e}, ratio {ratio:.5}, C {expected:.5}"
            );
            assert!(
                (ratio / expected - 1.0).abs() < 0.01,
                "{form:?} rho_inf {rho}: ratio {ratio} against C = {expected}"
            );
        }
    }
}

/// Two uncoupled oscillators, `q1'' = -q1` and `q2'' = -w^2 q2` with `w = 1e4`, as
/// an explicit ODE or an index-3 system without constraints; `y = [q1, q2, v1, v2]`.
/// The stiff one starts displaced so that its acceleration equals the slow one's.
struct TwoModes {
    form: Form,
    mass: DenseMatrix,
}

const W_FAST: f64 = 1e4;

impl TwoModes {
    fn new(form: Form) -> Self {
        Self {
            form,
            mass: DenseMatrix::from_fn(4, 4, |i, j| f64::from(u8::from(i == j))),
        }
    }
    const Y0: [f64; 4] = [1.0, 1.0 / (W_FAST * W_FAST), 0.0, 0.0];
}

impl Problem for TwoModes {
    fn dim(&self) -> usize {
        4
    }
    fn form(&self) -> Form {
        self.form
    }
    fn mass(&self) -> Option<&DenseMatrix> {
        (self.form != Form::Explicit).then_some(&self.mass)
    }
    fn second_order_coordinates(&self) -> Option<usize> {
        Some(2)
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        f[0] = y[2];
        f[1] = y[3];
        f[2] = -y[0];
        f[3] = -W_FAST * W_FAST * y[1];
        Ok(())
    }
}

/// The point of an implicit method on a structure: a mode far above the motion of
/// interest does not hold the step. With rho_inf = 0.5 the stiff mode's start is
/// damped within the first steps (the controller shrinks the step until its share
/// of the estimate passes, and the method halves it per step), after which the step
/// follows the slow mode. Over 10 s (1.6 periods of the slow mode, 1.6e4 of the
/// stiff one) at rtol 1e-6: fewer than 2000 steps where an explicit method needs
/// more than 3e4 (its stability bound h < 3.3 / w), and the slow mode within 1e-3
/// of cos t (the global error of a second-order method at this rtol). Measured: 648
/// steps and 3.6e-4 on the explicit form, 614 and 4.6e-4 on the index-3 form.
#[test]
fn a_stiff_mode_does_not_hold_the_step() {
    let t_end = 10.0;
    for form in [Form::Explicit, Form::Mass { index: 3 }] {
        let mut s = GeneralizedAlpha::adaptive(1e-6, 1e-9, 0.5)
            .init(TwoModes::new(form), 0.0, &TwoModes::Y0)
            .expect("init");
        s.advance_to(t_end).expect("advance");
        let st = s.stats();
        let err = (s.y()[0] - t_end.cos()).abs();
        println!(
            "{form:?}: {} steps, {} rejected, {} Jacobians, slow-mode error {err:.2e}, \
             stiff mode {:.1e}",
            st.steps,
            st.rejected_steps,
            st.jacobian_evals,
            s.y()[1]
        );
        assert!(st.steps < 2000, "{form:?}: {st:?}");
        assert!(err < 1e-3, "{form:?}: {err}");
    }
}

/// `q'' = 2 q^3` from `q = q' = 1`: `q = 1 / (1 - t)` blows up at t = 1. The
/// adaptive step must stop with a typed error carrying a time between 0.9 and 1
/// (the conformance suite's blow-up check, in second-order form), not run past the
/// singularity or fail as the problem's error.
#[test]
fn a_blow_up_is_a_typed_error() {
    struct BlowUp;
    impl Problem for BlowUp {
        fn dim(&self) -> usize {
            2
        }
        fn form(&self) -> Form {
            Form::Explicit
        }
        fn second_order_coordinates(&self) -> Option<usize> {
            Some(1)
        }
        fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
            f[0] = y[1];
            f[1] = 2.0 * y[0].powi(3);
            Ok(())
        }
    }
    let mut s = GeneralizedAlpha::adaptive(1e-8, 1e-8, 0.5)
        .init(BlowUp, 0.0, &[1.0, 1.0])
        .expect("init");
    let err = s.advance_to(2.0).expect_err("cannot pass t = 1");
    let t = err.time().expect("run-time errors carry the time reached");
    println!("{err}");
    assert!(t > 0.9 && t < 1.001, "t = {t}: {err}");
    assert!(
        !matches!(err, wingdyn_solver::SolverError::Problem { .. }),
        "{err}"
    );
}

/// The adaptive step needs to know the coordinates whose error it tests: an ODE that
/// does not declare them is refused with the reason; tolerances outside the solver's
/// range are refused naming the field.
#[test]
fn what_the_adaptive_step_cannot_take_is_refused() {
    struct Decay;
    impl Problem for Decay {
        fn dim(&self) -> usize {
            1
        }
        fn form(&self) -> Form {
            Form::Explicit
        }
        fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
            f[0] = -y[0];
            Ok(())
        }
    }
    let err = GeneralizedAlpha::adaptive(1e-6, 1e-9, 0.5)
        .init(Decay, 0.0, &[1.0])
        .err()
        .expect("refused");
    assert!(
        err.to_string().contains("second-order coordinates"),
        "{err}"
    );
    // A fixed step takes it.
    assert!(GeneralizedAlpha::new(0.01, 0.5)
        .init(Decay, 0.0, &[1.0])
        .is_ok());
    for (rtol, atol, field) in [
        (0.0, 1e-9, "rtol"),
        (1e-6, -1.0, "atol"),
        (f64::NAN, 1e-9, "rtol"),
    ] {
        let err = GeneralizedAlpha::adaptive(rtol, atol, 0.5)
            .init(Angle::new(Form::Explicit), 0.0, &[THETA0, 0.0])
            .err()
            .expect("refused");
        assert!(err.to_string().contains(field), "{field}: {err}");
    }
    let err = GeneralizedAlpha::adaptive(1e-6, 1e-9, 0.5)
        .with_first_step(-1.0)
        .init(Angle::new(Form::Explicit), 0.0, &[THETA0, 0.0])
        .err()
        .expect("refused");
    assert!(err.to_string().contains("dt"), "{err}");
}
