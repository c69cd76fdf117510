//! Validation of the diffsol backends against SUNDIALS' documented output, closed
//! forms and the interface contract.
#[path = "../../ida/tests/problems/mod.rs"]
mod problems;
use problems::{Failing, OutOfRange};

use problems::*;
use wingdyn_diffsol::{DiffsolBdf, DiffsolSdirk};
use wingdyn_solver::{solve, Form, Method, Problem, ProblemError, SolverError, Stepper};

/// Robertson (index-1 mass form) through diffsol's BDF at rtol 1e-8 against the
/// documented `idaRoberts_dns` output (SUNDIALS examples/ida/serial/
/// idaRoberts_dns.out) at every printed time from 0.4 to 4e10, to 20 x that output's
/// own rtol of 1e-4 (see `matches_sundials_out`); the algebraic equation
/// y1 + y2 + y3 = 1 holds to 10 x rtol.
#[test]
fn bdf_robertson_matches_sundials_documented_output() {
    let t_out: Vec<f64> = ROBERTSON_SUNDIALS_OUT.iter().map(|r| r.0).collect();
    let sol = solve(
        &DiffsolBdf::new(1e-8, 1e-14),
        Robertson::new(),
        0.0,
        &Robertson::Y0,
        &t_out,
        false,
    )
    .expect("Robertson");
    for ((t, reference), y) in ROBERTSON_SUNDIALS_OUT.iter().zip(&sol.y) {
        assert!(
            matches_sundials_out(y, reference),
            "t = {t:e}: {y:?} vs {reference:?}"
        );
        assert!((y[0] + y[1] + y[2] - 1.0).abs() < 1e-7);
    }
    let y = &sol.y[sol.y.len() - 1];
    eprintln!(
        "diffsol bdf robertson at 4e10: {:.6e} {:.6e} {:.6e}; {:?}",
        y[0], y[1], y[2], sol.stats
    );
}

/// The SDIRK methods on Robertson to t = 4e5 (ESDIRK3(4) at rtol 1e-8, TR-BDF2 at
/// rtol 1e-7 since its second order needs many more steps), same reference and bound.
#[test]
fn sdirk_robertson_matches_sundials_documented_output() {
    let t_out: Vec<f64> = ROBERTSON_SUNDIALS_OUT[..7].iter().map(|r| r.0).collect();
    for m in [
        DiffsolSdirk::new(1e-8, 1e-14),
        DiffsolSdirk::tr_bdf2(1e-7, 1e-13),
    ] {
        let sol =
            solve(&m, Robertson::new(), 0.0, &Robertson::Y0, &t_out, false).expect("Robertson");
        for ((t, reference), y) in ROBERTSON_SUNDIALS_OUT.iter().zip(&sol.y) {
            assert!(
                matches_sundials_out(y, reference),
                "{}: t = {t:e}: {y:?} vs {reference:?}",
                m.name()
            );
        }
        eprintln!("{} robertson to 4e5: {:?}", m.name(), sol.stats);
    }
}

/// Sign changes of x = y[0] located by bisection on the dense output, and the
/// largest position / velocity constraint drift at step ends.
fn x_crossings<P: Problem, S: Stepper<P>>(s: &mut S, t_end: f64, l: f64) -> (Vec<f64>, f64, f64) {
    let mut out = vec![];
    let (mut dp, mut dv) = (0.0f64, 0.0f64);
    let mut x_prev = s.y()[0];
    let mut buf = vec![0.0; s.y().len()];
    while s.t() < t_end {
        let t0 = s.t();
        s.step(t_end).expect("step");
        let y = s.y();
        dp = dp.max((y[0] * y[0] + y[1] * y[1] - l * l).abs());
        dv = dv.max((2.0 * (y[0] * y[2] + y[1] * y[3])).abs());
        let x_new = y[0];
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

/// The index-1 pendulum (acceleration-level constraint, M = diag(1, 1, m, m, 0))
/// over 5 periods from 1 rad: the period from 10 zero crossings matches the
/// elliptic-integral value to 1e-6 relative at rtol 1e-9 (1000 x rtol: the period is
/// read from dense output by bisection; measured values are printed), and the
/// position constraint, which this formulation does not enforce, drifts only by
/// the accumulated integration error (bound 1e-5 L^2).
#[test]
fn index1_pendulum_period_and_drift() {
    for bdf in [true, false] {
        let p = Pendulum::new(PendulumForm::Index1);
        let theta0 = 1.0;
        let exact = pendulum_period(p.l, p.g, theta0);
        let (l, y0) = (p.l, p.y0(theta0));
        let (c, dp, dv, name, stats) = if bdf {
            let mut s = DiffsolBdf::new(1e-9, 1e-11)
                .init(p, 0.0, &y0)
                .expect("init");
            let (c, dp, dv) = x_crossings(&mut s, 5.0 * exact, l);
            (c, dp, dv, "bdf", s.stats())
        } else {
            let mut s = DiffsolSdirk::new(1e-9, 1e-11)
                .init(p, 0.0, &y0)
                .expect("init");
            let (c, dp, dv) = x_crossings(&mut s, 5.0 * exact, l);
            (c, dp, dv, "esdirk34", s.stats())
        };
        assert_eq!(c.len(), 10, "{name}: {c:?}");
        let t = 2.0 * (c[9] - c[0]) / 9.0;
        let rel = (t - exact).abs() / exact;
        eprintln!(
            "index-1 pendulum {name}: T rel error {rel:.2e}, drift pos {dp:.2e} vel {dv:.2e}, \
             {stats:?}"
        );
        assert!(rel < 1e-6, "{name}: period error {rel:e}");
        assert!(dp < 1e-5 * l * l, "{name}: drift {dp:e}");
    }
}

/// diffsol computes the algebraic multiplier of an index-1 start: given a wrong
/// lambda, init replaces it by the static tension m g cos(theta0) / (2 L) (to
/// 1e-8 relative, the Newton tolerance at rtol 1e-10).
#[test]
fn index1_initial_algebraic_component_is_made_consistent() {
    let p = Pendulum::new(PendulumForm::Index1);
    let mut y0 = p.y0(0.5);
    let lam = y0[4];
    y0[4] = 100.0;
    for s in [
        DiffsolBdf::new(1e-10, 1e-12)
            .init(Pendulum::new(PendulumForm::Index1), 0.0, &y0)
            .expect("init")
            .y()[4],
        DiffsolSdirk::new(1e-10, 1e-12)
            .init(Pendulum::new(PendulumForm::Index1), 0.0, &y0)
            .expect("init")
            .y()[4],
    ] {
        assert!((s - lam).abs() < 1e-8 * lam, "{s} vs {lam}");
    }
}

/// The refusal of index-2/3 mass forms and implicit residuals names ida as the
/// backend to use (the conformance suite checks which forms are refused, with a
/// typed error).
#[test]
fn refusal_names_ida() {
    for form in [
        Form::Mass { index: 2 },
        Form::Mass { index: 3 },
        Form::Implicit { index: 1 },
        Form::Implicit { index: 0 },
    ] {
        for r in [
            DiffsolBdf::new(1e-6, 1e-8).check_form(form),
            DiffsolSdirk::new(1e-6, 1e-8).check_form(form),
        ] {
            match r {
                Err(SolverError::UnsupportedForm { hint, .. }) => {
                    assert!(hint.contains("ida"), "{hint}")
                }
                other => panic!("{form:?}: {other:?}"),
            }
        }
    }
}

/// A problem error at t > t1 = 0.5 inside diffsol's closures comes back as
/// SolverError::Problem with the problem's own error and the time reached before
/// t1 and within 0.5 of it (diffsol has no step limit option; at rtol 1e-8 its steps
/// on y' = -y are far shorter); a panic is reported the same way.
#[test]
fn problem_errors_and_panics_are_typed() {
    for panic in [false, true] {
        for bdf in [true, false] {
            let p = Failing { t1: 0.5, panic };
            let r = if bdf {
                let mut s = DiffsolBdf::new(1e-8, 1e-10)
                    .init(p, 0.0, &[1.0])
                    .expect("init");
                s.advance_to(2.0).map(|_| s.t())
            } else {
                let mut s = DiffsolSdirk::new(1e-8, 1e-10)
                    .init(p, 0.0, &[1.0])
                    .expect("init");
                s.advance_to(2.0).map(|_| s.t())
            };
            match r {
                Err(SolverError::Problem { t, source }) => {
                    assert!(t <= 0.5 && t > 0.0, "t = {t}");
                    if panic {
                        assert!(source.to_string().contains("deliberate panic"));
                    } else {
                        assert!(source.downcast_ref::<OutOfRange>().is_some());
                    }
                }
                other => panic!("bdf {bdf} panic {panic}: {other:?}"),
            }
        }
    }
}

/// The step budget (over the whole run, unlike diffsol's default of 5000 per
/// solver) maps to TooManySteps; a long run beyond diffsol's default limit of 5000
/// steps succeeds with the default budget.
#[test]
fn step_budget() {
    let mut m = DiffsolBdf::new(1e-10, 1e-12);
    m.max_steps = 20;
    let mut s = m
        .init(Oscillator::new(2.0), 0.0, &[1.0, 0.0])
        .expect("init");
    match s.advance_to(100.0) {
        Err(SolverError::TooManySteps { t, max_steps }) => {
            assert_eq!(max_steps, 20);
            assert!(t > 0.0 && t < 100.0);
        }
        other => panic!("unexpected {other:?}"),
    }
    let mut s = DiffsolBdf::new(1e-8, 1e-10)
        .init(Oscillator::new(20.0), 0.0, &[1.0, 0.0])
        .expect("init");
    s.advance_to(100.0).expect("long run");
    assert!(s.stats().steps > 5000, "{:?}", s.stats());
}

/// restart() after an input change continues from the kept state with the new
/// dynamics: the oscillator's frequency is switched at t = 1, y' is recomputed with
/// it, and the segment matches its closed form to 1e-7 at rtol 1e-10 (1000 x rtol
/// for the error accumulated over the segment). The conformance suite checks
/// set_state and restart without an input change.
#[test]
fn restart_after_an_input_change() {
    let y0 = [1.0, 0.0];
    let mut s = DiffsolBdf::new(1e-10, 1e-12)
        .init(Oscillator::new(2.0), 0.0, &y0)
        .expect("init");
    s.advance_to(1.0).expect("advance");
    let y1 = [s.y()[0], s.y()[1]];
    s.problem_mut().w = 5.0;
    s.restart().expect("restart");
    assert_eq!(s.t(), 1.0);
    assert_eq!(s.y(), &y1);
    assert!((s.yp()[1] + 25.0 * y1[0]).abs() < 1e-9);
    s.advance_to(2.0).expect("advance");
    let e = Oscillator::exact(5.0, 1.0, &y1, 2.0);
    assert!((s.y()[0] - e[0]).abs() < 1e-7, "{:?} vs {e:?}", s.y());
}

/// The counters are consistent: Newton iterations at least one per step, Jacobians
/// fewer than steps, linear solves one per Newton iteration (the conformance suite
/// checks that the problem's own call count equals `rhs_evals`).
#[test]
fn statistics_are_consistent() {
    let mut s = DiffsolBdf::new(1e-6, 1e-10)
        .init(Oscillator::new(2.0), 0.0, &[1.0, 0.0])
        .expect("init");
    s.advance_to(20.0).expect("advance");
    let st = s.stats();
    eprintln!("diffsol bdf oscillator stats {st:?}");
    assert!(st.steps > 50);
    assert!(st.nonlinear_iterations >= st.steps);
    assert_eq!(st.linear_solves, st.nonlinear_iterations);
    assert!(st.jacobian_evals >= 1 && st.jacobian_evals < st.steps);
    assert!(st.rejected_steps >= st.nonlinear_failures);
}

/// Why index-2/3 mass forms are refused: handed the GGL (index-2) or the index-3
/// pendulum under a false index-1 claim, diffsol's consistent-initialisation Newton
/// solve fails at t = 0 for both methods (the constraints do not involve the
/// multipliers, so its algebraic Jacobian is singular). If this test starts failing,
/// diffsol has learnt to start such problems and the refusal should be revisited.
#[test]
fn higher_index_mass_forms_fail_in_diffsol_itself() {
    struct ClaimIndex1(Pendulum);
    impl Problem for ClaimIndex1 {
        fn dim(&self) -> usize {
            self.0.dim()
        }
        fn form(&self) -> Form {
            Form::Mass { index: 1 }
        }
        fn mass(&self) -> Option<&wingdyn_solver::DenseMatrix> {
            self.0.mass()
        }
        fn rhs(&mut self, t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
            self.0.rhs(t, y, f)
        }
    }
    for form in [PendulumForm::Ggl, PendulumForm::Index3] {
        let y0 = Pendulum::new(form).y0(1.0);
        let p = || ClaimIndex1(Pendulum::new(form));
        for r in [
            DiffsolBdf::new(1e-8, 1e-10).init(p(), 0.0, &y0).map(|_| ()),
            DiffsolSdirk::new(1e-8, 1e-10)
                .init(p(), 0.0, &y0)
                .map(|_| ()),
        ] {
            match r {
                Err(SolverError::NonlinearConvergence { t, .. }) => assert_eq!(t, 0.0),
                other => panic!("{form:?}: {other:?}"),
            }
        }
    }
}
