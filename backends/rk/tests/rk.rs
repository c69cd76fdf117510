//! Validation of the explicit Runge-Kutta backend against closed-form solutions.
use std::cell::Cell;
use std::rc::Rc;

use wingdyn_rk::{Dopri5, Rk4};
use wingdyn_solver::{solve, Form, Method, Problem, ProblemError, SolverError, Stepper};

/// y1' = y1 (1 - y1) (logistic: y1 = 1 / (1 + 3 e^-t) from y1(0) = 1/4) and
/// y2' = y2 cos t (y2 = e^(sin t)). Smooth, nonlinear, closed form.
/// It counts its own right-hand-side calls so the statistics can be checked.
#[derive(Default)]
struct Nonlinear {
    calls: Rc<Cell<usize>>,
}
impl Nonlinear {
    const Y0: [f64; 2] = [0.25, 1.0];
    fn exact(t: f64) -> [f64; 2] {
        [1.0 / (1.0 + 3.0 * (-t).exp()), t.sin().exp()]
    }
}
impl Problem for Nonlinear {
    fn dim(&self) -> usize {
        2
    }
    fn form(&self) -> Form {
        Form::Explicit
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        self.calls.set(self.calls.get() + 1);
        f[0] = y[0] * (1.0 - y[0]);
        f[1] = y[1] * t.cos();
        Ok(())
    }
}

/// x'' = -w^2 x as a first-order system.
struct Oscillator {
    w: f64,
}
impl Problem for Oscillator {
    fn dim(&self) -> usize {
        2
    }
    fn form(&self) -> Form {
        Form::Explicit
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        f[0] = y[1];
        f[1] = -self.w * self.w * y[0];
        Ok(())
    }
}
fn energy(w: f64, y: &[f64]) -> f64 {
    0.5 * (y[1] * y[1] + w * w * y[0] * y[0])
}

fn max_error(y: &[f64], t: f64) -> f64 {
    let e = Nonlinear::exact(t);
    (y[0] - e[0]).abs().max((y[1] - e[1]).abs())
}

/// Least-squares slope of log(err) against log(h).
fn fitted_order(h: &[f64], err: &[f64]) -> f64 {
    let x: Vec<f64> = h.iter().map(|v| v.ln()).collect();
    let y: Vec<f64> = err.iter().map(|v| v.ln()).collect();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

fn order_study<M: Method>(make: impl Fn(f64) -> M, steps: &[usize]) -> f64 {
    let t_end = 4.0;
    let mut hs = vec![];
    let mut errs = vec![];
    for &n in steps {
        let h = t_end / n as f64;
        let sol = solve(
            &make(h),
            Nonlinear::default(),
            0.0,
            &Nonlinear::Y0,
            &[t_end],
            false,
        )
        .expect("integration");
        hs.push(h);
        errs.push(max_error(&sol.y[0], t_end));
    }
    fitted_order(&hs, &errs)
}

/// RK4 is fourth order (Hairer et al., Solving ODEs I, II.1): halving the step
/// divides the global error at t = 4 by 16. Steps (h = 1/8 .. 1/64) keep the error
/// 1e3 x above round-off and inside the asymptotic range (measured pairwise slopes
/// 3.91, 3.96, 3.98); the band +/- 0.2 is the acceptance criterion.
#[test]
fn rk4_converges_at_fourth_order() {
    let p = order_study(Rk4::new, &[32, 64, 128, 256]);
    assert!((p - 4.0).abs() < 0.2, "RK4 observed order {p}");
}

/// Dormand-Prince's propagated solution is fifth order (local extrapolation).
/// Its leading error constant is small, so coarser steps than these look
/// super-convergent (pairwise slopes above 6 at h = 1/2); from h = 1/8 on the
/// measured slopes are 4.80, 4.92, 4.96.
#[test]
fn dopri5_converges_at_fifth_order() {
    let p = order_study(Dopri5::fixed, &[32, 64, 128, 256]);
    assert!((p - 5.0).abs() < 0.2, "Dopri5 observed order {p}");
}

/// The adaptive method's global error follows the tolerance: below 20 x rtol at
/// every tolerance (diffsol's test suites accept 15-20 x tol) and falling about
/// proportionally, log-log slope 1 +/- 0.3 (Hairer et al. II.4: tolerance
/// proportionality of Dopri5 is close to but not exactly 1).
#[test]
fn dopri5_global_error_scales_with_rtol() {
    let mut tols = vec![];
    let mut errs = vec![];
    for k in 4..=10 {
        let rtol = 10f64.powi(-k);
        let sol = solve(
            &Dopri5::new(rtol, rtol),
            Nonlinear::default(),
            0.0,
            &Nonlinear::Y0,
            &[2.0],
            false,
        )
        .expect("integration");
        let err = max_error(&sol.y[0], 2.0);
        assert!(err < 20.0 * rtol, "rtol {rtol:e}: error {err:e}");
        tols.push(rtol);
        errs.push(err);
    }
    let slope = fitted_order(&tols, &errs);
    assert!((slope - 1.0).abs() < 0.3, "error ~ rtol^{slope}");
}

/// Dense output: the continuous extension is one order below the propagated
/// solution, so interpolated values carry more error than the step ends; at rtol
/// 1e-8 they stay within 50 x rtol of the exact solution (measured: 20 x), and
/// asking for many output times costs no extra steps.
#[test]
fn dopri5_dense_output_is_accurate_and_free() {
    let t_out: Vec<f64> = (1..=200).map(|i| i as f64 * 0.01).collect();
    let m = Dopri5::new(1e-8, 1e-8);
    let dense = solve(&m, Nonlinear::default(), 0.0, &Nonlinear::Y0, &t_out, true).unwrap();
    let end = solve(&m, Nonlinear::default(), 0.0, &Nonlinear::Y0, &[2.0], false).unwrap();
    for (t, y) in dense.t.iter().zip(&dense.y) {
        assert!(
            max_error(y, *t) < 50.0 * 1e-8,
            "t = {t}: {:e}",
            max_error(y, *t)
        );
    }
    assert_eq!(dense.stats.steps, end.stats.steps);
    let cut = solve(&m, Nonlinear::default(), 0.0, &Nonlinear::Y0, &t_out, false).unwrap();
    assert!(cut.stats.steps > dense.stats.steps);
}

/// RK4 on x'' = -w^2 x multiplies the energy by |R(i w h)|^2 each step, R the
/// method's stability polynomial 1 + z + z^2/2 + z^3/6 + z^4/24: the measured energy
/// after 100 periods must match that closed form to 1e-9 relative (round-off over
/// 10^4 steps). Dopri5 at rtol 1e-10 keeps the energy to 1e-6 over the same span.
#[test]
fn harmonic_oscillator_energy_over_many_periods() {
    let w = 2.0;
    let period = 2.0 * std::f64::consts::PI / w;
    let t_end = 100.0 * period;
    let n_steps = 10_000usize;
    let h = t_end / n_steps as f64;
    let y0 = [1.0, 0.0];
    let e0 = energy(w, &y0);
    let rk = solve(&Rk4::new(h), Oscillator { w }, 0.0, &y0, &[t_end], false).unwrap();
    assert_eq!(rk.stats.steps, n_steps);
    let x = w * h;
    let re = 1.0 - x * x / 2.0 + x.powi(4) / 24.0;
    let im = x - x.powi(3) / 6.0;
    let expected = (re * re + im * im).powi(n_steps as i32);
    let measured = energy(w, &rk.y[0]) / e0;
    assert!(
        (measured / expected - 1.0).abs() < 1e-9,
        "RK4 energy ratio {measured} vs closed form {expected}"
    );
    assert!(measured < 1.0, "RK4 is dissipative on the imaginary axis");

    let dp = solve(
        &Dopri5::new(1e-10, 1e-12),
        Oscillator { w },
        0.0,
        &y0,
        &[t_end],
        false,
    )
    .unwrap();
    let drift = (energy(w, &dp.y[0]) / e0 - 1.0).abs();
    assert!(drift < 1e-6, "Dopri5 energy drift {drift:e}");
    assert!((dp.y[0][0] - 1.0).abs() < 1e-6, "phase after 100 periods");
}

/// The counters agree with what the problem itself saw.
#[test]
fn statistics_are_counted_correctly() {
    let p = Nonlinear::default();
    let calls = p.calls.clone();
    let sol = solve(&Rk4::new(0.1), p, 0.0, &Nonlinear::Y0, &[1.0, 2.05], false).unwrap();
    // 0..1 in 10 steps, 1..2.05 in 10 full steps and a cut one.
    assert_eq!(sol.stats.steps, 21);
    assert_eq!(sol.stats.rhs_evals, calls.get());
    assert_eq!(sol.stats.rhs_evals, 1 + 4 * 21);

    let p = Nonlinear::default();
    let calls = p.calls.clone();
    let sol = solve(
        &Dopri5::new(1e-6, 1e-6),
        p,
        0.0,
        &Nonlinear::Y0,
        &[2.0],
        false,
    )
    .unwrap();
    assert_eq!(sol.stats.rhs_evals, calls.get());
    // one evaluation at t0, one in the starting-step probe, six per attempted step.
    let attempts = sol.stats.steps + sol.stats.rejected_steps;
    assert_eq!(sol.stats.rhs_evals, 2 + 6 * attempts);
    assert_eq!(sol.stats.jacobian_evals, 0);
}

/// y' = y^2 from y(0) = 1 blows up at t = 1: the failure is typed and carries a time
/// just short of the singularity.
#[test]
fn blow_up_is_a_typed_error_with_time() {
    struct Blow;
    impl Problem for Blow {
        fn dim(&self) -> usize {
            1
        }
        fn form(&self) -> Form {
            Form::Explicit
        }
        fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
            f[0] = y[0] * y[0];
            Ok(())
        }
    }
    let err = solve(&Dopri5::new(1e-8, 1e-8), Blow, 0.0, &[1.0], &[2.0], false).unwrap_err();
    let t = err.time().expect("run-time errors carry a time");
    assert!(t > 0.99 && t < 1.0 + 1e-6, "{err}");
    assert!(matches!(
        err,
        SolverError::StepSizeUnderflow { .. } | SolverError::NonFinite { .. }
    ));
}

/// The step budget and out-of-range options are typed errors naming the option
/// (the conformance suite checks problem errors and the initial state).
#[test]
fn limits_and_options_are_typed() {
    let mut m = Dopri5::new(1e-10, 1e-10);
    m.max_steps = 5;
    let err = solve(&m, Nonlinear::default(), 0.0, &Nonlinear::Y0, &[2.0], false).unwrap_err();
    assert!(matches!(
        err,
        SolverError::TooManySteps { max_steps: 5, .. }
    ));
    let err = solve(
        &Dopri5::new(0.0, 1e-6),
        Nonlinear::default(),
        0.0,
        &Nonlinear::Y0,
        &[1.0],
        false,
    )
    .unwrap_err();
    assert!(err.to_string().contains("rtol"), "{err}");
    let err = solve(
        &Rk4::new(-1.0),
        Nonlinear::default(),
        0.0,
        &Nonlinear::Y0,
        &[1.0],
        false,
    )
    .unwrap_err();
    assert!(err.to_string().contains("dt"), "{err}");
}

/// The refusal of a DAE names the form and the implicit backends to use instead
/// (the conformance suite checks that it is refused, with a typed error).
#[test]
fn dae_refusal_names_the_implicit_backends() {
    use wingdyn_solver::Method;
    for err in [
        Rk4::new(0.1).check_form(Form::Mass { index: 3 }),
        Dopri5::new(1e-6, 1e-6).check_form(Form::Mass { index: 3 }),
    ] {
        let err = err.expect_err("refused");
        assert!(err.to_string().contains("index-3"), "{err}");
        assert!(err.to_string().contains("ida"), "{err}");
    }
}

/// The continuous extension is of order 4 (Hairer et al. II.6): with fixed steps its
/// largest error inside the steps falls as h^5 over one step (measured slopes
/// 4.9-5.1 for h = 1/2 .. 1/16); the band +/- 0.3 allows for pre-asymptotic terms.
#[test]
fn dopri5_continuous_extension_is_fourth_order() {
    let mut errs = vec![];
    let mut hs = vec![];
    for n in [16usize, 32, 64] {
        let h = 4.0 / n as f64;
        let mut s = Dopri5::fixed(h)
            .init(Nonlinear::default(), 0.0, &Nonlinear::Y0)
            .unwrap();
        let mut emax: f64 = 0.0;
        let mut y = [0.0; 2];
        while s.t() < 4.0 {
            s.step(4.0).unwrap();
            for j in 1..10 {
                let t = s.t() - h * j as f64 / 10.0;
                s.interpolate(t, &mut y).unwrap();
                emax = emax.max(max_error(&y, t));
            }
        }
        errs.push(emax);
        hs.push(h);
    }
    let p = fitted_order(&hs, &errs);
    assert!((p - 5.0).abs() < 0.3, "dense output local order {p}");
}

/// A stiff-ish oscillator x'' = -w^2 x + f driven by a load `f` held constant over
/// each of many short intervals, the way a coupled run holds its air load over each
/// aero step: `f = sin(t)` sampled at the start of every interval of 0.01 s.
struct HeldLoad {
    w: f64,
    f: f64,
}
impl Problem for HeldLoad {
    fn dim(&self) -> usize {
        2
    }
    fn form(&self) -> Form {
        Form::Explicit
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        f[0] = y[1];
        f[1] = -self.w * self.w * y[0] + self.f;
        Ok(())
    }
}

/// Run `HeldLoad` through 200 load changes, telling the stepper of each change with
/// `restart` or with `inputs_changed`.
fn held_load_run(soft: bool) -> (Vec<f64>, wingdyn_solver::Stats) {
    let m = Dopri5::new(1e-8, 1e-10);
    let mut s = m
        .init(HeldLoad { w: 60.0, f: 0.0 }, 0.0, &[0.0, 0.0])
        .expect("init");
    for k in 0..200 {
        let t = k as f64 * 0.01;
        s.problem_mut().f = t.sin();
        if soft {
            s.inputs_changed().expect("inputs changed");
        } else {
            s.restart().expect("restart");
        }
        s.advance_to(t + 0.01).expect("advance");
    }
    (s.y().to_vec(), s.stats())
}

/// `inputs_changed` keeps Dopri5's step size across a change of the inputs (a held
/// load), where `restart` estimates a first step again (Hairer, Norsett & Wanner's
/// starting-step algorithm, one extra evaluation and a fresh controller memory): the
/// same solution to the tolerance (the problems are identical; only the step
/// sequences differ, each error-controlled at rtol 1e-8, so they agree to a small
/// multiple of the tolerance on a state of size 4e-4) with at least one evaluation
/// fewer per change and no restart counted.
#[test]
fn inputs_changed_keeps_the_step_size() {
    let (y_hard, hard) = held_load_run(false);
    let (y_soft, soft) = held_load_run(true);
    let scale = y_hard.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let diff = y_hard
        .iter()
        .zip(&y_soft)
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    println!(
        "restart: {} steps, {} evaluations; inputs_changed: {} steps, {} evaluations; \
         difference {diff:.2e} of {scale:.2e}",
        hard.steps, hard.rhs_evals, soft.steps, soft.rhs_evals
    );
    assert!(diff <= 1e-5 * scale, "difference {diff:e} of {scale:e}");
    assert!(
        soft.rhs_evals + 200 <= hard.rhs_evals,
        "{} evaluations with inputs_changed, {} with restart",
        soft.rhs_evals,
        hard.rhs_evals
    );
    assert_eq!((soft.restarts, hard.restarts), (0, 200));
}

/// Generalized-alpha is second order for every rho_inf (Jansen, Whiting & Hulbert
/// 2000, section 3: gamma = 1/2 + alpha_m - alpha_f is the second-order condition),
/// on the nonlinear problem as on linear ones: halving the step divides the error at
/// t = 4 by 4 (slope 2 +/- 0.2, the band of the other order tests; measured 2.001
/// and 2.011). At small rho_inf the pre-asymptotic range reaches further on this
/// problem (measured slopes 1.81 at rho_inf = 0.2, 2.7 at 0), so those are not in
/// the band test.
#[test]
fn generalized_alpha_converges_at_second_order() {
    use wingdyn_rk::GeneralizedAlpha;
    for rho in [1.0, 0.5] {
        let p = order_study(|h| GeneralizedAlpha::new(h, rho), &[32, 64, 128, 256]);
        println!("rho_inf {rho}: observed order {p:.3}");
        assert!((p - 2.0).abs() < 0.2, "rho_inf {rho}: observed order {p}");
    }
}

/// The spectral radius of the amplification at omega h -> infinity is rho_inf
/// (Jansen et al. 2000). On y' = lambda y with lambda h = 1000 i and rho_inf = 0.5 the
/// two roots of the amplification have moduli 0.521 and 0.480 (computed from the
/// method's recurrence): an oscillator of omega h = 1e3 loses, per step, a factor
/// within [0.45, 0.55] of its amplitude (measured between steps 10 and 20, after the
/// start's mix of the two roots has settled). One the step resolves (omega h =
/// 0.01) keeps its amplitude to the method's small dissipation, within 1e-5 over
/// 100 steps (measured 2.8e-6). With rho_inf = 1 the method is the trapezoidal rule and conserves the
/// energy of a linear oscillator to round-off at any step.
#[test]
fn generalized_alpha_damps_what_the_step_cannot_resolve() {
    use wingdyn_rk::GeneralizedAlpha;
    let amplitude_after = |w: f64, h: f64, rho: f64, steps: usize| {
        let m = GeneralizedAlpha::new(h, rho);
        let mut s = m.init(Oscillator { w }, 0.0, &[1.0, 0.0]).expect("init");
        s.advance_to(steps as f64 * h).expect("advance");
        (energy(w, s.y()) / energy(w, &[1.0, 0.0])).sqrt()
    };
    let rate = (amplitude_after(1e3, 1.0, 0.5, 20) / amplitude_after(1e3, 1.0, 0.5, 10)).powf(0.1);
    println!("omega h = 1e3, rho_inf 0.5: amplitude factor per step {rate:.4}");
    assert!((0.45..=0.55).contains(&rate), "{rate}");
    let resolved = amplitude_after(1.0, 0.01, 0.5, 100);
    assert!((resolved - 1.0).abs() < 1e-5, "resolved mode: {resolved}");
    let trapezoid = amplitude_after(1e3, 1.0, 1.0, 10);
    assert!((trapezoid - 1.0).abs() < 1e-9, "rho_inf = 1: {trapezoid}");
}

/// Prothero-Robinson: y' = -lambda (y - cos t) - sin t, solution y = cos t. With
/// lambda = 1e6 the accuracy allows steps of about 1e-2 s but Dopri5's stability
/// region holds them at h = 3.3 / lambda (Hairer & Wanner, Solving ODEs II, sec.
/// IV.1): the step budget runs out and the error names stiffness, where the
/// non-stiff problem above, out of budget, gets the plain "too many steps".
struct ProtheroRobinson {
    lambda: f64,
}
impl Problem for ProtheroRobinson {
    fn dim(&self) -> usize {
        1
    }
    fn form(&self) -> Form {
        Form::Explicit
    }
    fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        f[0] = -self.lambda * (y[0] - t.cos()) - t.sin();
        Ok(())
    }
}

#[test]
fn dopri5_out_of_steps_on_a_stiff_problem_says_it_is_stiff() {
    let mut m = Dopri5::new(1e-6, 1e-8);
    m.max_steps = 20_000;
    let p = ProtheroRobinson { lambda: 1e6 };
    let err = solve(&m, p, 0.0, &[1.0], &[1.0], false).unwrap_err();
    match &err {
        SolverError::Stiff {
            t, h, max_steps, ..
        } => {
            assert_eq!(*max_steps, 20_000);
            // The step sits at the stability bound, within the controller's swing.
            assert!((1.0..5.0).contains(&(h * 1e6)), "h lambda = {}", h * 1e6);
            assert!(*t > 0.0 && *t < 0.2, "t = {t}");
        }
        other => panic!("expected a stiffness error, got {other}"),
    }
    assert!(err.to_string().contains("implicit method"), "{err}");
    // The same problem, mildly stiff (lambda = 10), runs to the end within budget.
    let sol = solve(
        &m,
        ProtheroRobinson { lambda: 10.0 },
        0.0,
        &[1.0],
        &[1.0],
        false,
    )
    .expect("non-stiff run");
    assert!((sol.y.last().expect("state")[0] - 1f64.cos()).abs() < 1e-5);
}

/// Told where the run ends, Dopri5 gives up on the stiff problem as soon as the
/// stiffness test has fired its 15 times (about 1000 steps in): at the stability
/// bound (h = 3.3e-6 s) the 10 s run needs 3e6 steps, more than the 1e6 it allows a
/// stiff run ahead, though within the default budget of 1e7. With lambda = 1e3 the
/// step also sits at the bound but the end is 3000 steps ahead: it runs there.
#[test]
fn dopri5_told_the_horizon_stops_a_stiff_run_it_cannot_finish_early() {
    let m = Dopri5::new(1e-6, 1e-8);
    let mut s = m
        .init(ProtheroRobinson { lambda: 1e6 }, 0.0, &[1.0])
        .expect("init");
    s.set_horizon(10.0);
    match s.advance_to(10.0) {
        Err(SolverError::Stiff { max_steps, .. }) => assert_eq!(max_steps, m.max_steps),
        other => panic!("expected a stiffness error, got {other:?}"),
    }
    let steps = s.stats().steps;
    assert!(steps < 2_000, "gave up after {steps} steps");

    let mut s = m
        .init(ProtheroRobinson { lambda: 1e3 }, 0.0, &[1.0])
        .expect("init");
    s.set_horizon(10.0);
    s.advance_to(10.0).expect("3000 steps ahead");
    assert!((s.y()[0] - 10f64.cos()).abs() < 1e-5);
}

/// x'' = -x with x(0) = 1 looks fast to no one, but with the horizon at 1e9 s the
/// mean step of the first 1000 steps (about 0.1 s at rtol 1e-6) puts the end 1e10
/// steps ahead, more than 100 times the budget: Dopri5 stops after that first
/// window with EndOutOfReach, where without the horizon it would spend all 1e7.
#[test]
fn dopri5_stops_early_when_the_end_is_far_out_of_reach() {
    let m = Dopri5::new(1e-6, 1e-8);
    let mut s = m
        .init(Oscillator { w: 1.0 }, 0.0, &[1.0, 0.0])
        .expect("init");
    s.set_horizon(1e9);
    match s.advance_to(1e9) {
        Err(SolverError::EndOutOfReach { ahead, mean_h, .. }) => {
            assert!(ahead > 1e9, "ahead {ahead}");
            assert!((0.01..1.0).contains(&mean_h), "mean h {mean_h}");
        }
        other => panic!("expected EndOutOfReach, got {other:?}"),
    }
    assert!(s.stats().steps <= 1_001, "{} steps", s.stats().steps);
    // With the end 3e7 steps ahead (3 times a budget of 1e7, inside the margin of
    // 100) it stops after ten windows of 1000 steps that agree.
    let mut s = m
        .init(Oscillator { w: 1.0 }, 0.0, &[1.0, 0.0])
        .expect("init");
    s.set_horizon(3e6);
    match s.advance_to(3e6) {
        Err(SolverError::EndOutOfReach { .. }) => {}
        other => panic!("expected EndOutOfReach, got {other:?}"),
    }
    let steps = s.stats().steps;
    assert!((10_000..=11_000).contains(&steps), "{steps} steps");
    // The same oscillator to t = 100 (about 1000 steps) is within reach.
    let mut s = m
        .init(Oscillator { w: 1.0 }, 0.0, &[1.0, 0.0])
        .expect("init");
    s.set_horizon(100.0);
    s.advance_to(100.0).expect("within reach");
}
