//! [`DiffsolStepper`]: the running diffsol integration and the [`Stepper`] interface
//! over diffsol's `step`.
//!
//! diffsol's solvers borrow their `OdeSolverProblem`, whose closures reach the
//! wingdyn problem. The stepper owns all three: the wingdyn problem (with the error
//! slot and the Jacobian cache, [`Shared`]) lives in a heap cell that the closures
//! reach through a raw pointer; the diffsol problem is boxed and the solver borrows
//! it with an erased lifetime. `Drop` frees them in dependency order: solver,
//! diffsol problem, shared cell.
use std::cell::{Cell, RefCell};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr::NonNull;

use diffsol::error::{DiffsolError, OdeSolverError};
use diffsol::{
    Bdf, Closure, ConstantClosure, FaerMat, FaerVec, LinearClosure, OdeBuilder, OdeSolverEquations,
    OdeSolverMethod, OdeSolverProblem, OdeSolverStopReason, Sdirk, UnitCallable, Vector,
};
use wingdyn_solver::{
    check_finite, check_in_step, check_initial, check_state_len, check_stop, check_time,
    panic_message, replace_state, DenseMatrix, Problem, SolverError, Stats, Stepper, Tolerances,
};

use crate::shared::{erase_jac, erase_mass, erase_rhs, JacCache, JacFn, MassFn, RhsFn, Shared};
use crate::{Kind, Options, SdirkTableau};

type Mt = FaerMat<f64>;
type Vt = FaerVec<f64>;
type Ls = crate::lu::PartialPivotLu;
type InitFn = Box<dyn Fn(&[f64], f64, &mut [f64])>;
type Eqn = OdeSolverEquations<
    Mt,
    Closure<Mt, RhsFn, JacFn>,
    ConstantClosure<Mt, InitFn>,
    LinearClosure<Mt, MassFn>,
    UnitCallable<Mt>,
    UnitCallable<Mt>,
    UnitCallable<Mt>,
>;

/// The diffsol solver, borrowing the boxed problem of the stepper.
enum Engine {
    Bdf(Box<Bdf<'static, Eqn, Ls>>),
    Sdirk(Box<Sdirk<'static, Eqn, Ls>>),
}

macro_rules! with_engine {
    ($e:expr, $s:ident => $body:expr) => {
        match $e {
            Engine::Bdf($s) => $body,
            Engine::Sdirk($s) => $body,
        }
    };
}

/// A running diffsol integration ([`crate::DiffsolBdf`] or [`crate::DiffsolSdirk`]).
///
/// It is neither `Send` nor `Sync` (diffsol's solvers are not `Send`).
pub struct DiffsolStepper<P: Problem> {
    // Dropped by hand in this order: engine, ode, shared.
    engine: Option<Engine>,
    ode: Option<NonNull<OdeSolverProblem<Eqn>>>,
    shared: NonNull<Shared<P>>,
    opts: Options,
    n: usize,
    t: f64,
    t_prev: f64,
    y: Vec<f64>,
    yp: Vec<f64>,
    /// Counters of solvers before the last rebuild.
    base: Stats,
    restarts: usize,
    scratch: RefCell<Vt>,
}

impl<P: Problem> Drop for DiffsolStepper<P> {
    fn drop(&mut self) {
        self.engine = None;
        if let Some(p) = self.ode.take() {
            // SAFETY: from Box::into_raw in `build`; the solver borrowing it is gone.
            drop(unsafe { Box::from_raw(p.as_ptr()) });
        }
        // SAFETY: from Box::into_raw in `new`; no closure reaching it is left.
        drop(unsafe { Box::from_raw(self.shared.as_ptr()) });
    }
}

fn diffsol_code(e: &DiffsolError) -> String {
    let s = format!("{e:?}");
    let inner = s
        .split_once('(')
        .map(|(_, rest)| rest)
        .unwrap_or(&s)
        .to_string();
    inner
        .split(|c: char| !c.is_alphanumeric() && c != '_')
        .find(|w| !w.is_empty())
        .unwrap_or("DiffsolError")
        .to_string()
}

impl<P: Problem> DiffsolStepper<P> {
    pub(crate) fn new(opts: Options, problem: P, t0: f64, y0: &[f64]) -> Result<Self, SolverError> {
        Tolerances::new(opts.rtol, opts.atol)?;
        if opts.max_steps == 0 {
            return Err(SolverError::invalid("max_steps", 0, ">= 1"));
        }
        check_time("t0", t0)?;
        let n = problem.dim();
        if n == 0 {
            return Err(SolverError::invalid("dim", 0, ">= 1 unknown"));
        }
        check_initial(t0, y0, n)?;
        let mass = problem.mass().cloned();
        if let Some(m) = &mass {
            if m.nrows() != n || m.ncols() != n {
                return Err(SolverError::invalid(
                    "mass",
                    format!("{} x {}", m.nrows(), m.ncols()),
                    format!("{n} x {n}"),
                ));
            }
            for k in 0..n {
                if m[(k, k)] == 0.0 && (0..n).any(|j| m[(k, j)] != 0.0 || m[(j, k)] != 0.0) {
                    return Err(SolverError::invalid(
                        "mass",
                        format!(
                            "zero diagonal entry {k} with nonzero entries in its row or column"
                        ),
                        "diffsol marks unknowns with a zero diagonal entry of M as algebraic: \
                         their rows and columns of M must be zero",
                    ));
                }
            }
        }
        let shared = Box::new(Shared {
            problem: RefCell::new(problem),
            n,
            mass,
            error: RefCell::new(None),
            jac: RefCell::new(JacCache {
                valid: false,
                t: f64::NAN,
                y: vec![0.0; n],
                m: DenseMatrix::zeros(n, n),
            }),
            rhs_evals: Cell::new(0),
            jac_evals: Cell::new(0),
        });
        let shared = NonNull::from(Box::leak(shared));
        let mut s = Self {
            engine: None,
            ode: None,
            shared,
            opts,
            n,
            t: t0,
            t_prev: t0,
            y: y0.to_vec(),
            yp: vec![0.0; n],
            base: Stats::default(),
            restarts: 0,
            scratch: RefCell::new(Vt::zeros(n, Default::default())),
        };
        s.build()?;
        Ok(s)
    }

    fn shared(&self) -> &Shared<P> {
        // SAFETY: alive until drop; only shared references are made while a solver
        // may run.
        unsafe { self.shared.as_ref() }
    }

    /// Counters of the current solver.
    fn engine_stats(&self) -> Stats {
        let Some(e) = &self.engine else {
            return Stats::default();
        };
        let st = with_engine!(e, s => s.get_statistics().clone());
        Stats {
            steps: st.number_of_steps,
            rejected_steps: st.number_of_error_test_failures + st.number_of_nonlinear_solver_fails,
            nonlinear_iterations: st.number_of_nonlinear_solver_iterations,
            linear_solves: st.number_of_nonlinear_solver_iterations,
            nonlinear_failures: st.number_of_nonlinear_solver_fails,
            ..Stats::default()
        }
    }

    /// (Re)build the diffsol problem and solver from the current `(t, y)`; diffsol
    /// makes the state consistent (algebraic components and `y'`).
    fn build(&mut self) -> Result<(), SolverError> {
        let old = self.engine_stats();
        self.base += old;
        self.engine = None;
        if let Some(p) = self.ode.take() {
            // SAFETY: from Box::into_raw below; its solver was just dropped.
            drop(unsafe { Box::from_raw(p.as_ptr()) });
        }
        let t = self.t;
        self.shared().jac.borrow_mut().valid = false;
        let sh: *const Shared<P> = self.shared.as_ptr();
        // SAFETY (all closures): `sh` stays valid while the diffsol problem owning
        // the closures lives, see `erase_rhs` and `Drop`.
        let rhs: RhsFn = unsafe {
            erase_rhs(Box::new(
                move |x: &[f64], _p: &[f64], t: f64, y: &mut [f64]| (*sh).rhs(t, x, y),
            ))
        };
        let jac: JacFn = unsafe {
            erase_jac(Box::new(
                move |x: &[f64], _p: &[f64], t: f64, v: &[f64], y: &mut [f64]| {
                    (*sh).jac_mul(t, x, v, y)
                },
            ))
        };
        let mass: MassFn = unsafe {
            erase_mass(Box::new(
                move |v: &[f64], _p: &[f64], _t: f64, beta: f64, y: &mut [f64]| {
                    (*sh).mass_mul(v, beta, y)
                },
            ))
        };
        let y0 = self.y.clone();
        let init: InitFn = Box::new(move |_p: &[f64], _t: f64, y: &mut [f64]| {
            y.copy_from_slice(&y0);
        });
        let built = OdeBuilder::<Mt>::new()
            .t0(t)
            .rtol(self.opts.rtol)
            .atol([self.opts.atol])
            .rhs_implicit(rhs, jac)
            .mass(mass)
            .init(init, self.n)
            .build();
        let mut problem = match built {
            Ok(p) => p,
            Err(e) => return Err(self.map_error(e)),
        };
        problem.ode_options.max_number_timesteps = usize::MAX / 2;
        let raw = NonNull::from(Box::leak(Box::new(problem)));
        self.ode = Some(raw);
        // SAFETY: the box lives until `self.ode` is freed, after the engine.
        let pref: &'static OdeSolverProblem<Eqn> = unsafe { &*raw.as_ptr() };
        let engine = match self.opts.kind {
            Kind::Bdf => pref.bdf::<Ls>().map(|s| Engine::Bdf(Box::new(s))),
            Kind::Sdirk(SdirkTableau::Esdirk34) => {
                pref.esdirk34::<Ls>().map(|s| Engine::Sdirk(Box::new(s)))
            }
            Kind::Sdirk(SdirkTableau::TrBdf2) => {
                pref.tr_bdf2::<Ls>().map(|s| Engine::Sdirk(Box::new(s)))
            }
        };
        match engine {
            Ok(e) => self.engine = Some(e),
            Err(e) => return Err(self.map_error(e)),
        }
        self.check_problem_error()?;
        self.t_prev = self.t;
        self.copy_state();
        check_finite(self.t, &self.y)?;
        Ok(())
    }

    fn copy_state(&mut self) {
        if let Some(e) = &self.engine {
            with_engine!(e, s => {
                let st = s.state();
                for i in 0..self.n {
                    self.y[i] = st.y[i];
                    self.yp[i] = st.dy[i];
                }
            });
        }
    }

    fn check_problem_error(&mut self) -> Result<(), SolverError> {
        let err = self.shared().error.borrow_mut().take();
        match err {
            Some(source) => Err(SolverError::Problem { t: self.t, source }),
            None => Ok(()),
        }
    }

    fn map_error(&mut self, e: DiffsolError) -> SolverError {
        let t = self.t;
        if let Some(source) = self.shared().error.borrow_mut().take() {
            return SolverError::Problem { t, source };
        }
        let detail = e.to_string();
        match &e {
            DiffsolError::OdeSolverError(OdeSolverError::TooManyTimesteps { .. }) => {
                SolverError::TooManySteps {
                    t,
                    max_steps: self.opts.max_steps,
                }
            }
            DiffsolError::OdeSolverError(OdeSolverError::StepSizeTooSmall { .. }) => {
                let h = self
                    .engine
                    .as_ref()
                    .map_or(0.0, |e| with_engine!(e, s => s.state().h));
                SolverError::StepSizeUnderflow { t, h }
            }
            DiffsolError::OdeSolverError(OdeSolverError::TooManyNonlinearSolverFailures {
                ..
            })
            | DiffsolError::NonLinearSolverError(_) => {
                SolverError::NonlinearConvergence { t, detail }
            }
            DiffsolError::LaError(_) => SolverError::LinearSolve { t, detail },
            _ => SolverError::Backend {
                backend: self.opts.name,
                t,
                code: diffsol_code(&e),
                detail,
            },
        }
    }

    /// Set diffsol's stop time; `Ok(true)` if it is already reached.
    fn set_stop(&mut self, t_stop: f64) -> Result<bool, SolverError> {
        let Some(e) = self.engine.as_mut() else {
            return Err(self.no_engine());
        };
        match with_engine!(e, s => s.set_stop_time(t_stop)) {
            Ok(()) => Ok(false),
            Err(DiffsolError::OdeSolverError(OdeSolverError::StopTimeAtCurrentTime)) => Ok(true),
            Err(err) => Err(self.map_error(err)),
        }
    }

    fn no_engine(&self) -> SolverError {
        SolverError::Backend {
            backend: self.opts.name,
            t: self.t,
            code: "no solver".into(),
            detail: "an earlier restart failed; call restart() again".into(),
        }
    }

    /// One diffsol step; `true` if it reached the stop time.
    fn one_step(&mut self) -> Result<bool, SolverError> {
        let steps = self.stats().steps;
        if steps >= self.opts.max_steps {
            return Err(SolverError::TooManySteps {
                t: self.t,
                max_steps: self.opts.max_steps,
            });
        }
        let Some(e) = self.engine.as_mut() else {
            return Err(self.no_engine());
        };
        // diffsol is Rust and may panic on an internal invariant; the solver is then
        // dropped (a restart rebuilds it) and the panic becomes a typed error.
        let r = catch_unwind(AssertUnwindSafe(|| with_engine!(e, s => s.step())));
        let reason = match r {
            Ok(Ok(reason)) => reason,
            Ok(Err(err)) => return Err(self.map_error(err)),
            Err(p) => {
                self.engine = None;
                if let Some(source) = self.shared().error.borrow_mut().take() {
                    return Err(SolverError::Problem { t: self.t, source });
                }
                return Err(SolverError::Backend {
                    backend: self.opts.name,
                    t: self.t,
                    code: "panic".into(),
                    detail: panic_message(p.as_ref()),
                });
            }
        };
        self.check_problem_error()?;
        let t_new = self
            .engine
            .as_ref()
            .map_or(self.t, |e| with_engine!(e, s => s.state().t));
        self.t_prev = self.t;
        self.t = t_new;
        self.copy_state();
        check_finite(self.t, &self.y)?;
        Ok(matches!(reason, OdeSolverStopReason::TstopReached))
    }
}

impl<P: Problem> Stepper<P> for DiffsolStepper<P> {
    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &[f64] {
        &self.y
    }
    fn yp(&self) -> &[f64] {
        &self.yp
    }

    fn advance_to(&mut self, t_stop: f64) -> Result<(), SolverError> {
        check_stop(self.t, t_stop)?;
        if t_stop == self.t {
            return Ok(());
        }
        if self.set_stop(t_stop)? {
            self.t = t_stop;
            self.copy_state();
            return Ok(());
        }
        while !self.one_step()? {}
        self.t = t_stop;
        Ok(())
    }

    fn interpolates_outputs(&self) -> bool {
        true
    }

    fn step(&mut self, t_limit: f64) -> Result<f64, SolverError> {
        check_stop(self.t, t_limit)?;
        if t_limit == self.t {
            return Ok(self.t);
        }
        if self.set_stop(t_limit)? {
            self.t = t_limit;
            self.copy_state();
            return Ok(self.t);
        }
        if self.one_step()? || self.t > t_limit {
            self.t = t_limit;
        }
        Ok(self.t)
    }

    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), SolverError> {
        check_state_len(y, self.n)?;
        check_in_step(self.t_prev, self.t, t)?;
        let Some(e) = &self.engine else {
            return Err(self.no_engine());
        };
        let tq = t.clamp(self.t_prev, self.t);
        let mut v = self.scratch.borrow_mut();
        let r = with_engine!(e, s => s.interpolate_inplace(tq, &mut v));
        if let Err(err) = r {
            return Err(SolverError::invalid(
                "t",
                t,
                format!(
                    "a time inside the last step [{}, {}] ({err})",
                    self.t_prev, self.t
                ),
            ));
        }
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = v[i];
        }
        Ok(())
    }

    fn restart(&mut self) -> Result<(), SolverError> {
        self.restarts += 1;
        self.build()
    }

    fn set_state(&mut self, y: &[f64]) -> Result<(), SolverError> {
        replace_state(self.t, &mut self.y, y)?;
        self.restart()
    }

    fn reset(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        check_time("t", t)?;
        self.t = t;
        self.set_state(y)
    }

    fn stats(&self) -> Stats {
        let mut s = self.base;
        s += self.engine_stats();
        s.rhs_evals = self.shared().rhs_evals.get();
        s.jacobian_evals = self.shared().jac_evals.get();
        s.restarts = self.restarts;
        s
    }

    fn problem(&self) -> &P {
        // SAFETY: no closure runs while `&self` is borrowed by the caller (the solver
        // only runs inside `&mut self` methods).
        unsafe { &*self.shared().problem.as_ptr() }
    }

    fn problem_mut(&mut self) -> &mut P {
        // SAFETY: `&mut self` excludes any running solver; the closures only hold a
        // raw pointer.
        let shared = unsafe { &mut *self.shared.as_ptr() };
        // The caller may change the model: the cached Jacobian is no longer valid.
        shared.jac.get_mut().valid = false;
        shared.problem.get_mut()
    }
}
