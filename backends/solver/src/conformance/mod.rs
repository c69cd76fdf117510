//! The conformance suite every backend runs (feature `conformance`).
//!
//! A backend describes itself in a [`Subject`] (how to build its method at a
//! tolerance, which [`Form`]s it integrates, its error constant) and runs every check
//! with [`conformance_tests!`](crate::conformance_tests) from one short test file. The
//! problems are linear with closed-form solutions, one per form ([`Linear`]):
//!
//! * index 0 (explicit, mass matrix `diag(1, 1, 2, 3)`, implicit residual): two
//!   uncoupled oscillators `p'' = -p`, `q'' = -4 q`;
//! * index 1 to 3 (mass and implicit forms, `M = diag(1, 1, 1, 1, 0)`): two
//!   oscillators `p'' = -p + lambda`, `q'' = -4 q - lambda` tied by `p = q` (index 3),
//!   `p' = q'` (index 2) or `p'' = q''` (index 1); from a consistent start
//!   `p = q = P cos(w t) + U / w sin(w t)` with `w^2 = 5/2` and `lambda = -3/2 p`.
//!
//! Every check panics with the measured values when it fails.
use crate::{solve, Form, Method, Problem, SolverError, Stepper};

mod problems;
pub use problems::{BlowUp, Linear};

/// Every form the suite knows: the backend accepts some, refuses the others.
pub const FORMS: [Form; 11] = [
    Form::Explicit,
    Form::Mass { index: 0 },
    Form::Mass { index: 1 },
    Form::Mass { index: 2 },
    Form::Mass { index: 3 },
    Form::Mass { index: 4 },
    Form::Implicit { index: 0 },
    Form::Implicit { index: 1 },
    Form::Implicit { index: 2 },
    Form::Implicit { index: 3 },
    Form::Implicit { index: 4 },
];

/// Final time of the accuracy runs (about one period of the slower oscillator).
pub const T_END: f64 = 3.0;

/// The two tolerances of the proportionality check, three decades apart.
pub const TOLERANCES: [f64; 2] = [1e-5, 1e-8];

/// What a backend tells the suite about itself.
pub struct Subject<M> {
    /// The method at tolerance `tol` (relative and absolute, as the backend maps it).
    pub make: fn(f64) -> M,
    /// The forms of [`FORMS`] the method integrates; the others must be refused.
    pub accepts: &'static [Form],
    /// `C` of `error <= C tol`: the largest error at [`T_END`] (and at every stop),
    /// over the components [`Linear::checked`] names, for the method at `tol`.
    pub error_constant: f64,
    /// The bound of dense output inside a step, `error <= dense_constant tol`, over
    /// the differential components of [`Linear::checked`].
    pub dense_constant: f64,
    /// How far a run after `reset(t0, y0)` may differ from the first run from
    /// `(t0, y0)` (largest absolute difference; 0 asks for identical bits).
    pub rerun_tolerance: f64,
    /// Whether the method controls its error (a blow-up must then stop it with a
    /// typed error before the singularity).
    pub adaptive: bool,
}

impl<M: Method> Subject<M> {
    fn accepted(&self) -> impl Iterator<Item = Form> + '_ {
        self.accepts.iter().copied()
    }
}

fn differential(form: Form) -> Vec<bool> {
    Linear::new(form).differential()
}

/// `check_form` accepts exactly [`Subject::accepts`], and `init` refuses every
/// other form with [`SolverError::UnsupportedForm`] naming the method.
pub fn forms_accepted_and_refused<M: Method>(s: &Subject<M>) {
    let m = (s.make)(1e-6);
    for form in FORMS {
        let expected = s.accepts.contains(&form);
        let checked = m.check_form(form);
        assert_eq!(
            checked.is_ok(),
            expected,
            "{}: check_form({form:?}) = {checked:?}",
            m.name()
        );
        if expected {
            let p = Linear::new(form);
            let y0 = p.y0();
            if let Err(e) = m.init(p, 0.0, &y0) {
                panic!("{}: init of an accepted {form:?} failed: {e}", m.name());
            }
        } else {
            let p = Linear::new(form);
            let y0 = p.y0();
            match m.init(p, 0.0, &y0) {
                Err(SolverError::UnsupportedForm { method, .. }) => {
                    assert_eq!(method, m.name(), "{form:?}")
                }
                Err(e) => panic!("{}: {form:?} refused with {e}", m.name()),
                Ok(_) => panic!("{}: init accepted the refused {form:?}", m.name()),
            }
        }
    }
}

/// On every accepted form, the error at t = 1, 2, [`T_END`] is at most `C tol` at
/// both [`TOLERANCES`], and falls at least as fast as `sqrt(tol)` between them.
pub fn error_scales_with_tolerance<M: Method>(s: &Subject<M>) {
    for form in s.accepted() {
        let mut errs = [0.0; 2];
        for (k, &tol) in TOLERANCES.iter().enumerate() {
            let m = (s.make)(tol);
            let p = Linear::new(form);
            let y0 = p.y0();
            let t_out = [1.0, 2.0, T_END];
            let sol = solve(&m, Linear::new(form), 0.0, &y0, &t_out, false)
                .unwrap_or_else(|e| panic!("{} {form:?} tol {tol:e}: {e}", m.name()));
            errs[k] = sol
                .t
                .iter()
                .zip(&sol.y)
                .map(|(&t, y)| p.error(y, &p.exact(&y0, t)))
                .fold(0.0, f64::max);
            assert!(
                errs[k] <= s.error_constant * tol,
                "{} {form:?}: error {:.3e} = {:.2} x tol at tol {tol:e} (C = {})",
                m.name(),
                errs[k],
                errs[k] / tol,
                s.error_constant
            );
        }
        eprintln!(
            "{} {form:?}: error / tol = {:.3} at tol {:e}, {:.3} at tol {:e}",
            (s.make)(1.0).name(),
            errs[0] / TOLERANCES[0],
            TOLERANCES[0],
            errs[1] / TOLERANCES[1],
            TOLERANCES[1]
        );
        let ratio = (TOLERANCES[1] / TOLERANCES[0]).sqrt();
        assert!(
            errs[1] <= errs[0] * ratio,
            "{:?}: error {:.3e} at tol {:e} vs {:.3e} at tol {:e}: not falling with tol",
            form,
            errs[1],
            TOLERANCES[1],
            errs[0],
            TOLERANCES[0]
        );
    }
}

/// `advance_to(t)` lands on `t` to the bit (stops 1e-9 apart and times that are not
/// multiples of any step included) with the error within `C tol`; `step(t_limit)`
/// never passes `t_limit` and ends on it; stops before `t()` or not finite are
/// refused with [`SolverError::InvalidInput`].
pub fn stops_are_exact<M: Method>(s: &Subject<M>) {
    let tol = 1e-8;
    let stops = [0.1, 0.1 + 1e-9, 0.37, 1.0 / 3.0 + 0.5, 1.7, 2.0, 2.9];
    for form in s.accepted() {
        let m = (s.make)(tol);
        let p = Linear::new(form);
        let y0 = p.y0();
        let mut st = m.init(Linear::new(form), 0.0, &y0).expect("init");
        for &t in &stops {
            st.advance_to(t).expect("advance_to");
            assert_eq!(st.t(), t, "{} {form:?}", m.name());
            let e = p.error(st.y(), &p.exact(&y0, t));
            assert!(e <= s.error_constant * tol, "{form:?} t = {t}: error {e:e}");
        }
        for bad in [1.0, f64::NAN, f64::INFINITY] {
            assert!(
                matches!(st.advance_to(bad), Err(SolverError::InvalidInput { .. })),
                "{form:?}: advance_to({bad})"
            );
        }
        let mut st = m.init(Linear::new(form), 0.0, &y0).expect("init");
        let limit = 0.05;
        for _ in 0..100_000 {
            if st.t() == limit {
                break;
            }
            let t = st.step(limit).expect("step");
            assert!(
                t <= limit && t == st.t(),
                "{form:?}: step to {t} past {limit}"
            );
        }
        assert_eq!(st.t(), limit, "{form:?}: step() never reached its limit");
    }
}

/// Dense output inside the last step, at 1/4, 1/2 and 3/4 of every step to t = 1,
/// is within [`Subject::dense_constant`] `tol` of the exact solution on the
/// differential components (the algebraic ones are printed: a continuous extension
/// need not satisfy the algebraic equations), and a time outside the last step is
/// refused.
pub fn interpolation_in_the_last_step<M: Method>(s: &Subject<M>) {
    let tol = 1e-8;
    for form in s.accepted() {
        let m = (s.make)(tol);
        let p = Linear::new(form);
        let y0 = p.y0();
        let diff = differential(form);
        let mut st = m.init(Linear::new(form), 0.0, &y0).expect("init");
        let mut buf = vec![0.0; y0.len()];
        let (mut worst_diff, mut worst_alg) = (0.0f64, 0.0f64);
        while st.t() < 1.0 {
            let t0 = st.t();
            let t1 = st.step(1.0).expect("step");
            for f in [0.25, 0.5, 0.75] {
                let tm = t0 + f * (t1 - t0);
                st.interpolate(tm, &mut buf).expect("interpolate");
                let exact = p.exact(&y0, tm);
                for i in p.checked() {
                    let e = (buf[i] - exact[i]).abs();
                    if diff[i] {
                        worst_diff = worst_diff.max(e);
                    } else {
                        worst_alg = worst_alg.max(e);
                    }
                }
            }
        }
        eprintln!(
            "{} {form:?}: dense output error / tol = {:.3} (differential), {:.3} (algebraic)",
            m.name(),
            worst_diff / tol,
            worst_alg / tol
        );
        assert!(
            worst_diff <= s.dense_constant * tol,
            "{} {form:?}: dense output error {worst_diff:e}",
            m.name()
        );
        for bad in [-1.0, 2.0] {
            assert!(
                matches!(
                    st.interpolate(bad, &mut buf),
                    Err(SolverError::InvalidInput { .. })
                ),
                "{form:?}: interpolate({bad})"
            );
        }
    }
}

/// After `reset(t0, y0)` a run repeats the first run from `(t0, y0)` (same states
/// at the same stops within [`Subject::rerun_tolerance`], 0 meaning to the bit;
/// counters keep running and count one restart);
/// `reset` to another time starts the same solution there; a time that is not
/// finite and a state of the wrong length are refused.
pub fn reset_reproduces_the_first_run<M: Method>(s: &Subject<M>) {
    let tol = 1e-8;
    for form in s.accepted() {
        let m = (s.make)(tol);
        let p = Linear::new(form);
        let y0 = p.y0();
        let mut st = m.init(Linear::new(form), 0.0, &y0).expect("init");
        let start = st.y().to_vec();
        let mut first = vec![];
        for t in [1.0, 2.0] {
            st.advance_to(t).expect("advance");
            first.push(st.y().to_vec());
        }
        let before = st.stats();
        st.reset(0.0, &y0).expect("reset");
        assert_eq!(st.t(), 0.0);
        let rerun = [(0.0, start)]
            .into_iter()
            .chain([1.0, 2.0].into_iter().zip(first));
        for (t, y) in rerun {
            st.advance_to(t).expect("advance");
            let d = st
                .y()
                .iter()
                .zip(&y)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                d <= s.rerun_tolerance,
                "{} {form:?}: rerun at t = {t} differs by {d:e}: {:?} vs {y:?}",
                m.name(),
                st.y()
            );
        }
        let after = st.stats();
        assert_eq!(after.restarts, before.restarts + 1, "{form:?}");
        assert!(after.steps > before.steps && after.rhs_evals > before.rhs_evals);
        // Another start time: the problem is autonomous.
        st.reset(5.0, &y0).expect("reset");
        assert_eq!(st.t(), 5.0);
        st.advance_to(6.0).expect("advance");
        let e = p.error(st.y(), &p.exact(&y0, 1.0));
        assert!(
            e <= s.error_constant * tol,
            "{form:?}: after reset to 5: {e:e}"
        );
        assert!(matches!(
            st.reset(f64::NAN, &y0),
            Err(SolverError::InvalidInput { field: "t", .. })
        ));
        assert_eq!(st.t(), 6.0);
        assert!(matches!(
            st.reset(6.0, &y0[1..]),
            Err(SolverError::InvalidInput { field: "y", .. })
        ));
    }
}

/// `set_state(y)` replaces the state without moving `t` (the differential
/// components as given, to the bit; algebraic ones consistent within `C tol`) and
/// the run continues on the solution from `(t, y)`; a state of the wrong length or
/// with a NaN is refused and leaves time and state as they were.
pub fn set_state_keeps_the_time<M: Method>(s: &Subject<M>) {
    let tol = 1e-8;
    for form in s.accepted() {
        let m = (s.make)(tol);
        let p = Linear::new(form);
        let diff = differential(form);
        let mut st = m.init(Linear::new(form), 0.0, &p.y0()).expect("init");
        st.advance_to(1.3).expect("advance");
        // Half the current state: consistent again, the constraints being linear
        // and homogeneous.
        let y1: Vec<f64> = st.y().iter().map(|v| 0.5 * v).collect();
        st.set_state(&y1).expect("set_state");
        assert_eq!(st.t(), 1.3, "{form:?}: set_state moved t");
        for (i, (&a, &b)) in st.y().iter().zip(&y1).enumerate() {
            if diff[i] {
                assert_eq!(a, b, "{form:?}: component {i}");
            } else {
                assert!(
                    (a - b).abs() <= s.error_constant * tol,
                    "{form:?}: {i}: {a} against {b}"
                );
            }
        }
        assert_eq!(st.stats().restarts, 1);
        st.advance_to(2.3).expect("advance");
        let e = p.error(st.y(), &p.exact(&y1, 1.0));
        assert!(
            e <= s.error_constant * tol,
            "{form:?}: after set_state: {e:e}"
        );
        let (t, y) = (st.t(), st.y().to_vec());
        assert!(matches!(
            st.set_state(&y[1..]),
            Err(SolverError::InvalidInput { field: "y", .. })
        ));
        let mut bad = y.clone();
        bad[1] = f64::NAN;
        assert!(matches!(
            st.set_state(&bad),
            Err(SolverError::NonFinite { component: 1, .. })
        ));
        assert_eq!((st.t(), st.y()), (t, &y[..]), "{form:?}: refused set_state");
    }
}

/// `restart()` keeps `t` and the state (the differential components to the bit),
/// counts a restart, and the run continues on the same solution.
pub fn restart_keeps_the_state<M: Method>(s: &Subject<M>) {
    let tol = 1e-8;
    for form in s.accepted() {
        let m = (s.make)(tol);
        let p = Linear::new(form);
        let y0 = p.y0();
        let diff = differential(form);
        let mut st = m.init(Linear::new(form), 0.0, &y0).expect("init");
        st.advance_to(1.0).expect("advance");
        let y1 = st.y().to_vec();
        st.restart().expect("restart");
        assert_eq!(st.t(), 1.0);
        for i in (0..y1.len()).filter(|&i| diff[i]) {
            assert_eq!(st.y()[i], y1[i], "{form:?}: component {i}");
        }
        assert_eq!(st.stats().restarts, 1);
        st.advance_to(2.0).expect("advance");
        let e = p.error(st.y(), &p.exact(&y0, 2.0));
        assert!(
            e <= s.error_constant * tol,
            "{form:?}: after restart: {e:e}"
        );
    }
}

/// The counters are present and consistent: steps and right-hand-side evaluations
/// are positive, at least one evaluation per step, every evaluation is a call of the
/// problem (the problem counts its own), no restarts, and they keep growing.
pub fn statistics_are_counted<M: Method>(s: &Subject<M>) {
    for form in s.accepted() {
        let m = (s.make)(1e-6);
        let p = Linear::new(form);
        let y0 = p.y0();
        let mut st = m.init(p, 0.0, &y0).expect("init");
        st.advance_to(1.0).expect("advance");
        let a = st.stats();
        assert!(a.steps > 0 && a.rhs_evals >= a.steps, "{form:?}: {a:?}");
        assert_eq!(a.restarts, 0);
        assert_eq!(st.problem().calls, a.rhs_evals, "{} {form:?}", m.name());
        st.advance_to(2.0).expect("advance");
        let b = st.stats();
        assert!(b.steps > a.steps && b.rhs_evals > a.rhs_evals, "{form:?}");
        assert_eq!(st.problem().calls, b.rhs_evals, "{form:?}");
    }
}

/// `init` refuses an initial state of the wrong length ([`SolverError::InvalidInput`]
/// on `y0`) or with a NaN ([`SolverError::NonFinite`] naming the component).
pub fn initial_state_is_checked<M: Method>(s: &Subject<M>) {
    let m = (s.make)(1e-6);
    for form in s.accepted() {
        let y0 = Linear::new(form).y0();
        assert!(matches!(
            m.init(Linear::new(form), 0.0, &y0[1..]),
            Err(SolverError::InvalidInput { field: "y0", .. })
        ));
        let mut bad = y0.clone();
        bad[0] = f64::NAN;
        assert!(matches!(
            m.init(Linear::new(form), 0.0, &bad),
            Err(SolverError::NonFinite { component: 0, .. })
        ));
    }
}

/// A right-hand side that fails for t > 0.5 stops the run with
/// [`SolverError::Problem`] carrying the problem's error and the time reached, in
/// (0, 0.5], which is where the stepper stays.
pub fn problem_errors_are_typed<M: Method>(s: &Subject<M>) {
    for form in s.accepted() {
        let m = (s.make)(1e-8);
        let mut p = Linear::new(form);
        let y0 = p.y0();
        p.fail_after = Some(0.5);
        let mut st = m.init(p, 0.0, &y0).expect("init");
        match st.advance_to(2.0) {
            Err(SolverError::Problem { t, source }) => {
                assert!(t > 0.0 && t <= 0.5, "{} {form:?}: t = {t}", m.name());
                assert_eq!(st.t(), t);
                assert!(source.to_string().contains("conformance: failed"));
            }
            other => panic!("{} {form:?}: {other:?}", m.name()),
        }
    }
}

/// For error-controlled methods: `y' = y^2` from `y(0) = 1` cannot be passed at
/// `t = 1`; the run stops with a typed run-time error (not a problem error) whose
/// time lies in (0.9, 1.001) (the numerical solution's singularity moves with its
/// error).
pub fn blow_up_is_a_typed_error<M: Method>(s: &Subject<M>) {
    if !s.adaptive {
        return;
    }
    let m = (s.make)(1e-8);
    let mut st = m.init(BlowUp, 0.0, &[1.0]).expect("init");
    let err = st.advance_to(2.0).expect_err("cannot pass t = 1");
    let t = err.time().expect("run-time errors carry the time reached");
    assert!(t > 0.9 && t < 1.001, "{}: t = {t}: {err}", m.name());
    assert!(!matches!(err, SolverError::Problem { .. }), "{err}");
}

/// One `#[test]` per conformance check for the [`Subject`] expression given.
///
/// ```ignore
/// wingdyn_solver::conformance_tests!(Subject { make: |tol| MyMethod::new(tol, tol), .. });
/// ```
#[macro_export]
macro_rules! conformance_tests {
    ($subject:expr) => {
        $crate::conformance_tests!(@each $subject;
            forms_accepted_and_refused,
            error_scales_with_tolerance,
            stops_are_exact,
            interpolation_in_the_last_step,
            reset_reproduces_the_first_run,
            set_state_keeps_the_time,
            restart_keeps_the_state,
            statistics_are_counted,
            initial_state_is_checked,
            problem_errors_are_typed,
            blow_up_is_a_typed_error,
        );
    };
    (@each $subject:expr; $($check:ident,)*) => {
        $(
            #[test]
            fn $check() {
                $crate::conformance::$check(&$subject);
            }
        )*
    };
}
