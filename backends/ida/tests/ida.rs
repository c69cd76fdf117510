//! Validation of the IDA backend against SUNDIALS' documented output, closed forms
//! and the interface contract.
mod problems;
use problems::{Failing, OutOfRange};

use problems::*;
use wingdyn_ida::Ida;
use wingdyn_solver::{solve, Method, Problem, SolverError, Stepper};

/// Sign changes of `x = y[0]` over `[t, t_end]`, located by bisection on the dense
/// output, plus the largest position and velocity constraint drift seen at step ends.
pub fn x_crossings<P: Problem, S: Stepper<P>>(
    s: &mut S,
    t_end: f64,
    drift: impl Fn(&[f64]) -> (f64, f64),
) -> (Vec<f64>, f64, f64) {
    let mut out = vec![];
    let (mut dp, mut dv) = (0.0f64, 0.0f64);
    let mut x_prev = s.y()[0];
    let mut buf = vec![0.0; s.y().len()];
    while s.t() < t_end {
        let t0 = s.t();
        s.step(t_end).expect("step");
        let (p, v) = drift(s.y());
        dp = dp.max(p);
        dv = dv.max(v);
        let x_new = s.y()[0];
        if x_prev != 0.0 && x_prev.signum() != x_new.signum() {
            let (mut a, mut b) = (t0, s.t());
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                s.interpolate(m, &mut buf).expect("interpolate");
                if buf[0].signum() == x_prev.signum() {
                    a = m;
                } else {
                    b = m;
                }
            }
            out.push(0.5 * (a + b));
        }
        x_prev = x_new;
    }
    (out, dp, dv)
}

/// Period from the crossings: T/4, 3T/4, 5T/4, ... are spaced T/2 apart.
pub fn period_from_crossings(c: &[f64]) -> f64 {
    2.0 * (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64
}

/// Robertson through IDA at rtol 1e-8 against the documented `idaRoberts_dns`
/// output (SUNDIALS, examples/ida/serial/idaRoberts_dns.out) at every printed time
/// from 0.4 to 4e10: that output was computed at rtol 1e-4, so agreement is asked to
/// 20 x its tolerance (see `matches_sundials_out`). Mass conservation y1 + y2 + y3 = 1
/// holds to round-off since it is an equation of the system.
#[test]
fn robertson_matches_sundials_documented_output() {
    for implicit in [false, true] {
        let m = Ida::new(1e-8, 1e-14);
        let t_out: Vec<f64> = ROBERTSON_SUNDIALS_OUT.iter().map(|r| r.0).collect();
        let sol = if implicit {
            solve(
                &m,
                RobertsonImplicit { analytic: true },
                0.0,
                &Robertson::Y0,
                &t_out,
                false,
            )
        } else {
            solve(&m, Robertson::new(), 0.0, &Robertson::Y0, &t_out, false)
        }
        .expect("Robertson");
        let mut worst_sum = 0.0f64;
        for ((t, reference), y) in ROBERTSON_SUNDIALS_OUT.iter().zip(&sol.y) {
            assert!(
                matches_sundials_out(y, reference),
                "implicit {implicit}, t = {t:e}: {y:?} vs {reference:?}"
            );
            worst_sum = worst_sum.max((y[0] + y[1] + y[2] - 1.0).abs());
        }
        // The linear constraint is met to the Newton tolerance (IDA scales its
        // corrections by 2 / (1 + cj ratio) when the iteration matrix is old, so the
        // constraint row is not solved exactly): bound 10 x rtol.
        assert!(worst_sum < 1e-7, "mass conservation {worst_sum:e}");
        let y = &sol.y[sol.y.len() - 1];
        eprintln!(
            "robertson (implicit {implicit}) at 4e10: {:.6e} {:.6e} {:.6e}; sum-1 {worst_sum:.1e}; {:?}",
            y[0], y[1], y[2], sol.stats
        );
    }
}

/// The implicit form with the interface's default finite-difference iteration
/// matrix, to t = 40 (beyond, with steps of 1e3 and more, its perturbation of
/// y2 ~ 1e-10 by up to 1e-3 makes the 3e7 y2^2 term's derivative wrong and Newton
/// fails: a limitation of the default, not of IDA). Same 20 x reference-rtol bound.
#[test]
fn robertson_implicit_with_fd_jacobian() {
    let t_out: Vec<f64> = ROBERTSON_SUNDIALS_OUT[..3].iter().map(|r| r.0).collect();
    let sol = solve(
        &Ida::new(1e-8, 1e-14),
        RobertsonImplicit { analytic: false },
        0.0,
        &Robertson::Y0,
        &t_out,
        false,
    )
    .expect("Robertson");
    for ((t, reference), y) in ROBERTSON_SUNDIALS_OUT.iter().zip(&sol.y) {
        assert!(matches_sundials_out(y, reference), "t = {t:e}: {y:?}");
    }
}

/// At the example's own settings (rtol 1e-4, here a scalar atol of 1e-8) IDA
/// reproduces the printed values to the printed digits' accuracy at t = 0.4 and 40:
/// 2e-3 relative, 20 x rtol.
#[test]
fn robertson_at_example_tolerance() {
    let sol = solve(
        &Ida::new(1e-4, 1e-8),
        Robertson::new(),
        0.0,
        &Robertson::Y0,
        &[0.4, 40.0],
        false,
    )
    .expect("Robertson");
    for (y, r) in sol
        .y
        .iter()
        .zip([&ROBERTSON_SUNDIALS_OUT[0].1, &ROBERTSON_SUNDIALS_OUT[2].1])
    {
        for i in [0, 2] {
            assert!((y[i] - r[i]).abs() <= 2e-3 * r[i], "{y:?} vs {r:?}");
        }
    }
}

/// The index-3 pendulum (released at 1 rad) against the elliptic-integral period
/// T = 4 sqrt(L/g) K(sin(theta0/2)) over 5 periods. IDA at rtol 1e-8 with the
/// multiplier out of the error test and the h-scaled weights of the index-2/3
/// components (velocities weighted by h, the multiplier by h^2, as in RADAU5): the
/// velocities are thus controlled only to about rtol / h, so the period from 10 zero
/// crossings of x is asked to 1e-5 relative (measured 1.8e-6). The position
/// constraint is an equation and stays at the Newton tolerance (bound 1e-6 L^2,
/// measured 2.3e-8); the hidden velocity constraint is not enforced in the index-3
/// form and drifts (bound 1e-3 x 2 L v_max, measured 9.9e-4 / 11).
#[test]
fn index3_pendulum_period_and_drift() {
    let p = Pendulum::new(PendulumForm::Index3);
    let theta0 = 1.0;
    let exact = pendulum_period(p.l, p.g, theta0);
    let y0 = p.y0(theta0);
    let l = p.l;
    let mut s = Ida::new(1e-8, 1e-10).init(p, 0.0, &y0).expect("init");
    let (c, dp, dv) = x_crossings(&mut s, 5.0 * exact, |y| {
        (
            (y[0] * y[0] + y[1] * y[1] - l * l).abs(),
            (2.0 * (y[0] * y[2] + y[1] * y[3])).abs(),
        )
    });
    assert_eq!(c.len(), 10, "crossings {c:?}");
    let t = period_from_crossings(&c);
    let rel = (t - exact).abs() / exact;
    eprintln!(
        "index-3 pendulum: T = {t:.12} vs {exact:.12} (rel {rel:.2e}), drift pos {dp:.2e} \
         vel {dv:.2e}, {:?}",
        s.stats()
    );
    assert!(rel < 1e-5, "period error {rel:e}");
    assert!(dp < 1e-6 * l * l, "position drift {dp:e}");
    let v_max = (2.0 * 9.81 * l * (1.0 - theta0.cos())).sqrt();
    assert!(dv < 1e-3 * 2.0 * l * v_max, "velocity drift {dv:e}");
}

/// The GGL (index-2) pendulum: both position and velocity constraints are equations,
/// so both drifts stay at the Newton tolerance: the iteration stops when its
/// correction is below the weighted tolerance, so a constraint residual of
/// rtol x the constrained quantity is left; bounds 10 x rtol x L^2 for the position
/// and 10 x rtol x 2 L v_max (v_max = 3.7 m/s) for the velocity constraint. The
/// period matches to 1e-6 relative and the extra multiplier mu stays zero
/// (|mu| < 1e-6).
#[test]
fn ggl_pendulum_period_and_drift() {
    let p = Pendulum::new(PendulumForm::Ggl);
    let theta0 = 1.0;
    let exact = pendulum_period(p.l, p.g, theta0);
    let y0 = p.y0(theta0);
    let l = p.l;
    let mut s = Ida::new(1e-8, 1e-10).init(p, 0.0, &y0).expect("init");
    let (c, dp, dv) = x_crossings(&mut s, 5.0 * exact, |y| {
        (
            (y[0] * y[0] + y[1] * y[1] - l * l).abs(),
            (2.0 * (y[0] * y[2] + y[1] * y[3])).abs(),
        )
    });
    assert_eq!(c.len(), 10);
    let t = period_from_crossings(&c);
    let rel = (t - exact).abs() / exact;
    eprintln!(
        "GGL pendulum: T = {t:.12} vs {exact:.12} (rel {rel:.2e}), drift pos {dp:.2e} vel \
         {dv:.2e}, mu {:.2e}, {:?}",
        s.y()[5],
        s.stats()
    );
    assert!(rel < 1e-6, "period error {rel:e}");
    let v_max = (2.0 * 9.81 * l * (1.0 - theta0.cos())).sqrt();
    assert!(dp < 10.0 * 1e-8 * l * l, "position drift {dp:e}");
    assert!(dv < 10.0 * 1e-8 * 2.0 * l * v_max, "velocity drift {dv:e}");
    assert!(s.y()[5].abs() < 1e-6);
}

/// The index-3 start: y' of the differential components is M_dd^-1 f_d(y0), so at
/// rest the velocities' derivatives are the accelerations -2 x lambda / m and
/// -g - 2 y lambda / m (tangential, g sin(theta0) in magnitude), exactly.
#[test]
fn index3_initial_derivative_from_the_differential_rows() {
    let p = Pendulum::new(PendulumForm::Index3);
    let y0 = p.y0(0.7);
    let (m, g) = (p.m, p.g);
    let s = Ida::default().init(p, 0.0, &y0).expect("init");
    let yp = s.yp();
    assert_eq!(&yp[0..2], &[0.0, 0.0]);
    assert!((yp[2] - (-2.0 * y0[0] * y0[4] / m)).abs() < 1e-14);
    assert!((yp[3] - (-g - 2.0 * y0[1] * y0[4] / m)).abs() < 1e-14);
    let a = (yp[2] * yp[2] + yp[3] * yp[3]).sqrt();
    assert!((a - g * 0.7f64.sin()).abs() < 1e-12);
    assert_eq!(yp[4], 0.0);
}

/// An index-1 start that is not consistent: IDACalcIC replaces the algebraic y3 so
/// that y1 + y2 + y3 = 1 and computes y' from the differential equations.
#[test]
fn index1_calc_ic_corrects_algebraic_components() {
    let s = Ida::default()
        .init(Robertson::new(), 0.0, &[1.0, 0.0, 0.5])
        .expect("init");
    let y = s.y();
    assert!((y[0] - 1.0).abs() < 1e-14 && y[1].abs() < 1e-14, "{y:?}");
    assert!(y[2].abs() < 1e-10, "{y:?}");
    // IDACalcIC's Newton stops at 0.33 x 0.01 of the weighted norm (its default
    // epiccon), so y' carries a relative error up to about 1e-3 (measured 1.1e-4).
    assert!((s.yp()[0] + 0.04).abs() < 4e-5, "{:?}", s.yp());
    assert!((s.yp()[0] + s.yp()[1]).abs() < 1e-12);
}

/// A residual error at t > t1 = 0.5 comes back as SolverError::Problem with the
/// problem's own error inside and the time reached within one step (h_max = 0.01)
/// before t1; a panic in the residual is caught at the FFI boundary and reported the
/// same way instead of aborting the process.
#[test]
fn problem_errors_and_panics_are_typed() {
    for panic in [false, true] {
        let mut m = Ida::new(1e-8, 1e-10);
        m.h_max = Some(0.01);
        let mut s = m
            .init(Failing { t1: 0.5, panic }, 0.0, &[1.0])
            .expect("init");
        let err = s.advance_to(2.0).expect_err("must fail");
        match &err {
            SolverError::Problem { t, source } => {
                assert!(*t <= 0.5 && *t > 0.5 - 0.0101, "t = {t}");
                assert_eq!(s.t(), *t);
                if panic {
                    assert!(source.to_string().contains("deliberate panic"), "{source}");
                } else {
                    let e = source.downcast_ref::<OutOfRange>().expect("own error type");
                    assert!(e.0 > 0.5);
                }
            }
            other => panic!("unexpected {other:?}"),
        }
        // The state at the time reached is still the solution there.
        assert!((s.y()[0] - (-s.t()).exp()).abs() < 1e-6);
    }
}

/// The step budget maps to TooManySteps with the time reached.
#[test]
fn step_budget_maps_to_too_many_steps() {
    let mut m = Ida::new(1e-10, 1e-12);
    m.max_steps = 20;
    let mut s = m
        .init(Oscillator::new(2.0), 0.0, &[1.0, 0.0])
        .expect("init");
    match s.advance_to(100.0) {
        Err(SolverError::TooManySteps { t, max_steps }) => {
            assert_eq!(max_steps, 20);
            assert!(t > 0.0 && t < 100.0);
            assert_eq!(s.t(), t);
        }
        other => panic!("unexpected {other:?}"),
    }
}

/// IDA's options outside their ranges are refused (the conformance suite checks
/// the initial state and the refusal of forms beyond index 3).
#[test]
fn invalid_options() {
    let m = Ida {
        max_order: 6,
        ..Ida::default()
    };
    assert!(matches!(
        m.init(Oscillator::new(1.0), 0.0, &[1.0, 0.0]),
        Err(SolverError::InvalidInput {
            field: "max_order",
            ..
        })
    ));
    let m = Ida::new(-1.0, 1e-8);
    assert!(matches!(
        m.init(Oscillator::new(1.0), 0.0, &[1.0, 0.0]),
        Err(SolverError::InvalidInput { field: "rtol", .. })
    ));
}

/// restart() after an input change continues from the kept state with the new
/// dynamics: the oscillator's frequency is switched at t = 1, y' is recomputed with
/// it, and the segment matches its closed form (1e-7 at rtol 1e-10, 1000 x rtol for
/// the error accumulated over the segment). The conformance suite checks set_state
/// and restart without an input change.
#[test]
fn restart_after_an_input_change() {
    let y0 = [1.0, 0.0];
    let mut s = Ida::new(1e-10, 1e-12)
        .init(Oscillator::new(2.0), 0.0, &y0)
        .expect("init");
    s.advance_to(1.0).expect("advance");
    let y1 = [s.y()[0], s.y()[1]];
    s.problem_mut().w = 5.0;
    s.restart().expect("restart");
    assert_eq!(s.t(), 1.0);
    assert_eq!(s.y(), &y1);
    // y' is recomputed with the new frequency.
    assert!((s.yp()[1] + 25.0 * y1[0]).abs() < 1e-9);
    s.advance_to(2.0).expect("advance");
    let e = Oscillator::exact(5.0, 1.0, &y1, 2.0);
    assert!((s.y()[0] - e[0]).abs() < 1e-7, "{:?} vs {e:?}", s.y());
}

/// The counters are non-zero and consistent: every Newton iteration is one residual
/// evaluation and one linear solve, Jacobians are re-evaluated only occasionally
/// (fewer than steps), and every factorisation has its Jacobian (the conformance
/// suite checks that the problem's own call count equals `rhs_evals`).
#[test]
fn statistics_are_consistent() {
    let mut s = Ida::new(1e-6, 1e-10)
        .init(Robertson::new(), 0.0, &Robertson::Y0)
        .expect("init");
    s.advance_to(4e5).expect("advance");
    let st = s.stats();
    eprintln!(
        "robertson 4e5 stats {st:?}, LU setups {}",
        s.linear_setups()
    );
    assert!(st.steps > 50);
    assert!(st.jacobian_evals >= 1 && st.jacobian_evals < st.steps);
    assert!(st.nonlinear_iterations >= st.steps);
    assert_eq!(st.linear_solves, st.nonlinear_iterations);
    assert!(st.rhs_evals >= st.nonlinear_iterations);
    assert!(st.rejected_steps >= st.nonlinear_failures);
    assert!(s.linear_setups() >= st.jacobian_evals);
    assert_eq!(st.restarts, 0);
}

/// Callback timing: when enabled, time inside the callbacks is at least the time
/// inside the problem's functions, and counts match IDA's residual counter.
#[test]
fn callback_timing() {
    let mut s = Ida::new(1e-6, 1e-10)
        .init(Robertson::new(), 0.0, &Robertson::Y0)
        .expect("init");
    s.enable_timing(true);
    let before = s.stats().rhs_evals;
    s.advance_to(40.0).expect("advance");
    let tm = s.timing().expect("timing");
    assert_eq!(tm.residual_calls, s.stats().rhs_evals - before);
    assert!(tm.residual_total >= tm.residual_problem);
    assert!(tm.jacobian_calls >= 1 && tm.jacobian_total >= tm.jacobian_problem);
}

/// set_state() on the index-3 pendulum mid-run (the state is replaced by itself
/// projected back onto the circle): y' is recomputed by the index-3 start and the
/// run continues to the same period (1e-5 relative, as in the test above) over the
/// remaining 4 periods.
#[test]
fn index3_set_state_mid_run() {
    let p = Pendulum::new(PendulumForm::Index3);
    let theta0 = 1.0;
    let exact = pendulum_period(p.l, p.g, theta0);
    let y0 = p.y0(theta0);
    let l = p.l;
    let mut s = Ida::new(1e-8, 1e-10).init(p, 0.0, &y0).expect("init");
    s.advance_to(0.6 * exact).expect("advance");
    let mut y = s.y().to_vec();
    let r = (y[0] * y[0] + y[1] * y[1]).sqrt();
    y[0] *= l / r;
    y[1] *= l / r;
    // Remove the radial velocity component too (consistent hidden constraint).
    let vr = (y[0] * y[2] + y[1] * y[3]) / (l * l);
    y[2] -= vr * y[0];
    y[3] -= vr * y[1];
    s.set_state(&y).expect("set_state");
    assert_eq!(s.stats().restarts, 1);
    let (c, _, _) = x_crossings(&mut s, 5.0 * exact, |_| (0.0, 0.0));
    let t = period_from_crossings(&c);
    assert!(c.len() >= 8, "{c:?}");
    assert!((t - exact).abs() < 1e-5 * exact, "{t} vs {exact}");
}

/// A start off the constraint by round-off-like amounts (x scaled by 1 + 1e-10, so
/// |Phi(q0)| = 3.2e-10 m^2, far inside rtol 1e-8 x L^2): the first Newton
/// corrections of the GGL multiplier mu and of the index-3 velocities are then of
/// order |Phi(q0)| / h. IDA evaluates the error weights of its first step before
/// choosing that step and keeps them through its retries, so unless they are scaled
/// by the first step (not by IDA's current step, still zero), these corrections fail
/// every Newton test and IDA stops at t = 0 with h at its minimum (issue #4, seen on
/// every multibody chain). Checked: with the weights of the first step scaled by
/// IDA's current step the index-3 form stops at t = 0 here for offsets from 1e-12 to
/// 1e-8 (the GGL pendulum happens to pass; its failure shows on the chains of
/// tests/cross.rs). Required: both forms run 1 s and end on the constraint within the
/// Newton tolerance (bound 10 x rtol x L^2, as above).
#[test]
fn first_step_weights_scaled_by_the_first_step() {
    for form in [PendulumForm::Ggl, PendulumForm::Index3] {
        let p = Pendulum::new(form);
        let mut y0 = p.y0(1.0);
        y0[0] *= 1.0 + 1e-10;
        let l = p.l;
        let phi0 = p.position_drift(&y0);
        assert!(phi0 > 1e-10 && phi0 < 1e-9, "start off by {phi0:e}");
        let mut s = Ida::new(1e-8, 1e-10).init(p, 0.0, &y0).expect("init");
        s.advance_to(1.0)
            .unwrap_or_else(|e| panic!("{form:?}: {e}"));
        let drift = (s.y()[0].powi(2) + s.y()[1].powi(2) - l * l).abs();
        eprintln!(
            "{form:?} from |Phi(q0)| = {phi0:.1e}: |Phi(1 s)| {drift:.1e}, {:?}",
            s.stats()
        );
        assert!(drift < 10.0 * 1e-8 * l * l, "{form:?}: drift {drift:e}");
    }
}

/// A stiff problem large and sparse enough for the sparse LU of IDA's iteration
/// matrix (`wingdyn_solver::NewtonLu`: order 60 >= 24, 5 % nonzeros < 30 %): the heat
/// equation from the sum of its first and fifth sine modes, whose exact solution
/// decays each by `exp(lambda_k t)` (stiffness ratio `lambda_60 / lambda_1` about
/// 1500). At rtol 1e-8 the global error of IDA's BDF is asked to 1e-7 of the
/// initial amplitude (measured 2.4e-9; BDF's global error runs 10-100 x rtol); a
/// wrong solve would leave the Newton iteration unconverged or the decay rates off
/// by far more.
#[test]
fn heat_equation_through_the_sparse_lu() {
    let heat = Heat { n: 60 };
    let (m1, m5) = (heat.mode(1), heat.mode(5));
    let (l1, l5) = (heat.eigenvalue(1), heat.eigenvalue(5));
    let y0: Vec<f64> = m1.iter().zip(&m5).map(|(a, b)| a + b).collect();
    let t_out = [0.01, 0.05, 0.2];
    let sol = solve(&Ida::new(1e-8, 1e-10), heat, 0.0, &y0, &t_out, false).expect("heat");
    let mut worst = 0.0f64;
    for (&t, y) in t_out.iter().zip(&sol.y) {
        for i in 0..y.len() {
            let exact = m1[i] * (l1 * t).exp() + m5[i] * (l5 * t).exp();
            worst = worst.max((y[i] - exact).abs());
        }
    }
    assert!(worst < 1e-7, "largest error {worst:e}");
    assert!(sol.stats.jacobian_evals > 0);
}
