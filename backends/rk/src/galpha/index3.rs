//! Generalized-alpha on the index-3 DAE of a constrained mechanical system (Arnold &
//! Bruls, "Convergence of the generalized-alpha scheme for constrained mechanical
//! systems", Multibody Syst. Dyn. 18, 2007; coefficients of Chung & Hulbert, J. Appl.
//! Mech. 60, 1993). The problem is stated as `M y' = f` with `y = [q, v, lambda]`:
//!
//! ```text
//! q' = v,   M_vv v' = f_v(q, v, lambda, t),   0 = g(q, t)
//! ```
//!
//! (the first block row of `M` the identity, the last `m` rows zero). A step of size
//! `h` solves for the accelerations `vd = v'_n+1` and `lambda_n+1`, with the
//! method's acceleration-like variable `a` and
//!
//! ```text
//! (1 - a_m) a_n+1 + a_m a_n = (1 - a_f) vd_n+1 + a_f vd_n
//! q_n+1 = q_n + h v_n + h^2 (1/2 - beta) a_n + h^2 beta a_n+1
//! v_n+1 = v_n + h (1 - gamma) a_n + h gamma a_n+1
//! M_vv vd_n+1 = f_v(q_n+1, v_n+1, lambda_n+1),   0 = g(q_n+1)
//! a_m = (2 rho - 1) / (rho + 1), a_f = rho / (rho + 1),
//! gamma = 1/2 + a_f - a_m, beta = (gamma + 1/2)^2 / 4
//! ```
//!
//! The constraints hold at every step's end to Newton's tolerance; their time
//! derivative does not (the velocities drift at O(h^2)). With `beta' = (1 - a_m) /
//! (h^2 beta (1 - a_f))` and `gamma' = gamma / (h beta)` the Newton matrix in
//! `(vd, lambda)` with the constraint rows scaled by `beta'`,
//!
//! ```text
//! [ M_vv - J_vq / beta' - gamma' J_vv / beta'    -J_vl ]
//! [ J_gq + gamma' J_gv                    beta' J_gl ]
//! ```
//!
//! stays of order one as `h -> 0` (the unscaled form has condition number O(h^-4)).
//! `J` is the problem's `df/dy`, kept over steps while Newton contracts fast.
use faer::linalg::solvers::Solve;
use faer::Mat;
use wingdyn_solver::{
    check_finite, check_initial, check_stop, check_time, replace_state, Form, NewtonLu, Problem,
    SolverError, Stats, Stepper,
};

use super::control::StepControl;
use super::{
    matrix_serves, take_step, GeneralizedAlpha, StepParts, NEWTON_ATOL, NEWTON_MAX, NEWTON_RTOL,
    SLOW_RATE,
};
use crate::interpolate_index3;

/// The largest `rho_inf` on an index-3 DAE. The errors of the accelerations and
/// multipliers are multiplied by `-rho_inf` per step (the algebraic part of the
/// recurrence), so at 1 they never decay: on a pendulum the multiplier grows to
/// 200 x its physical value and Newton fails after 1600 steps (3800 at 0.99), where
/// 0.95 runs 40 000 steps with bounded energy (tests/galpha_index3.rs).
pub const INDEX3_RHO_MAX: f64 = 0.95;

/// The size of round-off in the positions, relative to the largest: 100 machine
/// epsilons.
const ROUNDOFF: f64 = 100.0 * f64::EPSILON;

/// A kept projection matrix serves while each solve leaves at most this share of
/// the velocity constraints' violation (with the current `Phi_q`, round-off).
const PROJECTION_CONTRACTION: f64 = 1e-3;

/// The projection matrix is built again when `Phi_q` has moved by more than this
/// share of its largest entry: the correction's component along the constraints is
/// that share of it, and it changes the energy at first order in the drift, where
/// the normal correction takes it out at second order.
const PROJECTOR_DRIFT: f64 = 1e-3;

/// Solves of the velocity projection per step at most: with a matrix that serves,
/// two reach round-off from any drift below 1e-6 relative.
const PROJECTION_SOLVES: usize = 4;

/// The time step (s) of the second differences of the constraints at a start, cut
/// where the coordinates move more than 1e-3 of their size in it.
const CURVATURE_STEP: f64 = 1e-3;

/// Chung & Hulbert's coefficients for `rho_inf`.
#[derive(Debug, Clone, Copy)]
struct Coefficients {
    alpha_m: f64,
    alpha_f: f64,
    gamma: f64,
    beta: f64,
}

impl Coefficients {
    fn new(rho: f64) -> Self {
        let alpha_m = (2.0 * rho - 1.0) / (rho + 1.0);
        let alpha_f = rho / (rho + 1.0);
        let gamma = 0.5 + alpha_f - alpha_m;
        Self {
            alpha_m,
            alpha_f,
            gamma,
            beta: 0.25 * (gamma + 0.5).powi(2),
        }
    }

    /// The constant `C` of the local error `C h^3 q'''` of the positions: the
    /// method's accelerations lag the true ones by `delta h`, `delta = a_m - a_f`, so
    /// `q_n+1` gains `h^3 q''' (beta + delta / 2)` where the Taylor series has
    /// `h^3 q''' / 6` ([`super::control`]).
    fn error_constant(&self) -> f64 {
        self.beta + 0.5 * (self.alpha_m - self.alpha_f) - 1.0 / 6.0
    }

    /// `(beta', gamma')` for the step `h`.
    fn scales(&self, h: f64) -> (f64, f64) {
        (
            (1.0 - self.alpha_m) / (h * h * self.beta * (1.0 - self.alpha_f)),
            self.gamma / (h * self.beta),
        )
    }
}

/// The block sizes of `y = [q, v, lambda]`: `n` coordinates, `m` constraints.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Blocks {
    pub(crate) n: usize,
    pub(crate) m: usize,
}

impl Blocks {
    /// The blocks of the mass matrix `diag(I, M_vv, 0)`, with `n` as the problem
    /// declares it ([`Problem::second_order_coordinates`]) or, where it does not, read
    /// from the trailing zero rows of the mass matrix; or why it is not of that form.
    pub(crate) fn of(
        method: &'static str,
        mass: Option<&Mat<f64>>,
        dim: usize,
        declared: Option<usize>,
    ) -> Result<Self, SolverError> {
        let refuse = |why: &str| SolverError::UnsupportedForm {
            method,
            form: "an index-3 DAE".into(),
            hint: format!(
                "it takes the second-order form y = [q, v, lambda] with mass matrix \
                 diag(I, M, 0) (the natural-coordinate index-3 formulation); {why}"
            ),
        };
        let mass = mass.ok_or_else(|| refuse("this problem has no mass matrix"))?;
        let n = match declared {
            Some(n) if 2 * n <= dim && n > 0 => n,
            Some(n) => {
                return Err(refuse(&format!(
                    "it declares {n} coordinates of {dim} unknowns"
                )))
            }
            None => {
                let zero_row = |i: usize| (0..dim).all(|j| mass[(i, j)] == 0.0);
                let m = (0..dim).rev().take_while(|&i| zero_row(i)).count();
                if !(dim - m).is_multiple_of(2) || dim == m {
                    return Err(refuse("its differential part is not two equal blocks"));
                }
                (dim - m) / 2
            }
        };
        let m = dim - 2 * n;
        for i in 0..dim {
            for j in 0..dim {
                let expected = match (i < n, j < n) {
                    (true, _) => f64::from(u8::from(i == j)),
                    (false, true) => 0.0,
                    _ if i >= 2 * n || j >= 2 * n => 0.0,
                    _ => continue,
                };
                if mass[(i, j)] != expected {
                    return Err(refuse(&format!(
                        "its mass matrix has {} at ({i}, {j}) where the form has {expected}",
                        mass[(i, j)]
                    )));
                }
            }
        }
        Ok(Self { n, m })
    }
}

/// The state at a step boundary: `y`, `y'` and the method's accelerations.
#[derive(Debug, Clone)]
struct Point {
    t: f64,
    y: Vec<f64>,
    yp: Vec<f64>,
    /// The method's acceleration-like variable `a`.
    acc: Vec<f64>,
}

/// A running generalized-alpha integration of an index-3 DAE.
pub struct Index3Stepper<P> {
    problem: P,
    control: StepControl,
    c: Coefficients,
    max_steps: usize,
    blocks: Blocks,
    now: Point,
    prev: Point,
    /// `M_vv` (singular where coordinates are massless).
    mass: Mat<f64>,
    /// The nonzeros `(i, j, M_ij)` of `M_vv`, row by row (for `M_vv vd` in each
    /// Newton residual: the mass matrix of natural coordinates is block-sparse).
    mass_entries: Vec<(usize, usize, f64)>,
    /// `df/dy` and the factorized Newton matrix with the step it was built for.
    jac: Mat<f64>,
    lu: Option<(f64, NewtonLu)>,
    /// Whether `lu` predates `jac` (its symbolic factorization is reused).
    refactor: bool,
    stale: bool,
    stage: Vec<f64>,
    f: Vec<f64>,
    /// The method's `a_n` as the step being taken uses it ([`Self::prepare_acc`]).
    acc_start: Vec<f64>,
    /// Where the inputs last changed, for [`Stepper::rewind`].
    mark: Option<Point>,
    /// Whether each step's velocities are projected onto the velocity constraints,
    /// and the factorized `[M_vv, Phi_q^T; Phi_q, 0]` of the projection, built again
    /// when `Phi_q` has moved ([`Index3Stepper::project_velocities`]).
    project: bool,
    projector: Option<NewtonLu>,
    /// The nonzeros of `Phi_q` at the step's end, for the projection, and those
    /// `projector` holds.
    phi_q: Vec<(usize, usize, f64)>,
    projector_phi_q: Vec<(usize, usize, f64)>,
    stats: Stats,
}

impl<P: Problem> Index3Stepper<P> {
    /// Start at `(t0, y0)`; `y0` must satisfy the constraints and carry consistent
    /// multipliers (the accelerations follow from them).
    pub(super) fn new(
        problem: P,
        method: &GeneralizedAlpha,
        t0: f64,
        y0: &[f64],
    ) -> Result<Self, SolverError> {
        debug_assert_eq!(problem.form(), Form::Mass { index: 3 });
        if method.rho_inf > INDEX3_RHO_MAX {
            return Err(SolverError::invalid(
                "rho_inf",
                method.rho_inf,
                format!(
                    "0 <= rho_inf <= {INDEX3_RHO_MAX} on an index-3 DAE (at 1 the errors \
                     of the multipliers never decay)"
                ),
            ));
        }
        let dim = problem.dim();
        check_initial(t0, y0, dim)?;
        let blocks = Blocks::of(
            "generalized-alpha",
            problem.mass(),
            dim,
            problem.second_order_coordinates(),
        )?;
        let n = blocks.n;
        let mass = Mat::from_fn(n, n, |i, j| {
            problem.mass().map_or(0.0, |m| m[(n + i, n + j)])
        });
        let point = Point {
            t: t0,
            y: y0.to_vec(),
            yp: vec![0.0; dim],
            acc: vec![0.0; n],
        };
        let c = Coefficients::new(method.rho_inf);
        let mut stepper = Self {
            problem,
            control: StepControl::new(method.step, c.error_constant()),
            c,
            max_steps: method.max_steps,
            blocks,
            prev: point.clone(),
            now: point,
            mass_entries: (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .filter(|&(i, j)| mass[(i, j)] != 0.0)
                .map(|(i, j)| (i, j, mass[(i, j)]))
                .collect(),
            mass,
            jac: Mat::zeros(dim, dim),
            lu: None,
            refactor: true,
            stale: true,
            stage: vec![0.0; dim],
            f: vec![0.0; dim],
            acc_start: vec![0.0; n],
            mark: None,
            project: method.project_velocities,
            projector: None,
            phi_q: Vec::new(),
            projector_phi_q: Vec::new(),
            stats: Stats::default(),
        };
        if stepper.project {
            let mut rates = vec![0.0; blocks.m];
            let given = stepper
                .problem
                .velocity_constraints(t0, y0, &mut rates, &mut stepper.phi_q)
                .map_err(|source| SolverError::Problem { t: t0, source })?;
            if !given {
                return Err(SolverError::UnsupportedForm {
                    method: "generalized-alpha",
                    form: "an index-3 DAE without its velocity constraints".into(),
                    hint: "the velocity projection needs Phi_q v + Phi_t \
                           (Problem::velocity_constraints); integrate without it"
                        .into(),
                });
            }
        }
        stepper.start_rates()?;
        stepper.stats.restarts = 0;
        let now = &stepper.now;
        stepper
            .control
            .guess_first(&now.y[..n], &now.y[n..2 * n], &now.acc);
        Ok(stepper)
    }

    /// `y'`, the multipliers and the method's accelerations at the current state (the
    /// start of a history). The accelerations and multipliers solve the index-1 system
    ///
    /// ```text
    /// [ M_vv   -J_vl ] [ vd     ]   [ f_v(q, v, 0, t) ]
    /// [ J_gq    0    ] [ lambda ] = [ -c              ]
    /// ```
    ///
    /// with `c` the second time derivative of the constraints along the motion less
    /// `J_gq vd`, by central differences of `g(q + s v, t + s)` (Richardson-extrapolated:
    /// O(s^4)). Unlike `M_vv^-1 f_v` it holds where `M_vv` is singular (massless
    /// coordinates fixed by constraints) and does not need consistent multipliers.
    fn start_rates(&mut self) -> Result<(), SolverError> {
        let Blocks { n, m } = self.blocks;
        let t = self.now.t;
        self.control.restart();
        self.refresh_jacobian()?;
        let mut probe = self.now.y.clone();
        probe[2 * n..].fill(0.0);
        let f0 = self.evaluate(t, &probe)?;
        let c = self.constraint_curvature(t, &probe)?;
        let j = &self.jac;
        let a = Mat::from_fn(n + m, n + m, |r, k| match (r < n, k < n) {
            (true, true) => self.mass[(r, k)],
            (true, false) => -j[(n + r, n + k)],
            (false, true) => j[(n + r, k)],
            (false, false) => 0.0,
        });
        let mut x = Mat::from_fn(n + m, 1, |r, _| if r < n { f0[n + r] } else { -c[r - n] });
        a.partial_piv_lu().solve_in_place(x.as_mut());
        let now = &mut self.now;
        now.yp.fill(0.0);
        now.yp[..n].copy_from_slice(&now.y[n..2 * n]);
        for i in 0..n {
            now.yp[n + i] = x[(i, 0)];
            now.acc[i] = x[(i, 0)];
        }
        for k in 0..m {
            now.y[2 * n + k] = x[(n + k, 0)];
        }
        check_finite(t, &now.yp)?;
        check_finite(t, &now.y)?;
        self.stats.restarts += 1;
        self.prev = self.now.clone();
        Ok(())
    }

    /// `f(t, y)`, counted.
    fn evaluate(&mut self, t: f64, y: &[f64]) -> Result<Vec<f64>, SolverError> {
        let mut f = vec![0.0; y.len()];
        self.stats.rhs_evals += 1;
        self.problem
            .rhs(t, y, &mut f)
            .map_err(|source| SolverError::Problem { t, source })?;
        Ok(f)
    }

    /// `d^2 g / dt^2 - J_gq vd` at `(t, y)`: the second difference of the constraint
    /// rows along `(q + s v, t + s)`, at `s` and `s / 2`, extrapolated.
    fn constraint_curvature(&mut self, t: f64, y: &[f64]) -> Result<Vec<f64>, SolverError> {
        let Blocks { n, m } = self.blocks;
        let size = y[..n].iter().fold(1.0f64, |a, v| a.max(v.abs()));
        let speed = y[n..2 * n].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let s = CURVATURE_STEP * (size / speed.max(f64::MIN_POSITIVE)).min(1.0);
        let g0 = self.evaluate(t, y)?;
        let mut second = |s: f64| -> Result<Vec<f64>, SolverError> {
            let mut d = vec![0.0; m];
            for sign in [1.0, -1.0] {
                let mut shifted = y.to_vec();
                for i in 0..n {
                    shifted[i] += sign * s * y[n + i];
                }
                let g = self.evaluate(t + sign * s, &shifted)?;
                for k in 0..m {
                    d[k] += g[2 * n + k];
                }
            }
            Ok((0..m)
                .map(|k| (d[k] - 2.0 * g0[2 * n + k]) / (s * s))
                .collect())
        };
        let (coarse, fine) = (second(s)?, second(0.5 * s)?);
        Ok(fine
            .iter()
            .zip(&coarse)
            .map(|(f, c)| (4.0 * f - c) / 3.0)
            .collect())
    }

    fn refresh_jacobian(&mut self) -> Result<(), SolverError> {
        let t = self.now.t;
        self.problem
            .rhs_jacobian(t, &self.now.y, &mut self.jac)
            .map_err(|source| SolverError::Problem { t, source })?;
        self.stats.jacobian_evals += 1;
        self.stale = false;
        self.refactor = true;
        Ok(())
    }

    /// The factorized, scaled Newton matrix for the step `h` (module docs).
    fn newton_matrix(&mut self, h: f64) {
        if !self.refactor
            && self
                .lu
                .as_ref()
                .is_some_and(|(hl, _)| matrix_serves(*hl, h))
        {
            return;
        }
        let Blocks { n, m } = self.blocks;
        let (bp, gp) = self.c.scales(h);
        let (j, mass) = (&self.jac, &self.mass);
        let entry = |r: usize, c: usize| match (r < n, c < n) {
            (true, true) => mass[(r, c)] - (j[(n + r, c)] + gp * j[(n + r, n + c)]) / bp,
            (true, false) => -j[(n + r, n + c)],
            (false, true) => j[(n + r, c)] + gp * j[(n + r, n + c)],
            (false, false) => bp * j[(n + r, n + c)],
        };
        if !self.refactor {
            // The Jacobian is the one the matrix was built from: only the step changed.
            if let Some((built, lu)) = self.lu.as_mut() {
                if lu.refill(entry) {
                    *built = h;
                    return;
                }
            }
        }
        self.refactor = false;
        let matrix = Mat::from_fn(n + m, n + m, entry);
        let previous = self.lu.take().map(|(_, lu)| lu);
        self.lu = Some((h, NewtonLu::factor(matrix.as_ref(), previous)));
    }

    /// The method's `a_n` for a step `h`, into `acc_start`. `a_n` runs ahead of the
    /// true accelerations by `delta h` (`a_n - vd_n ~ delta h q'''`, module
    /// [`super::control`]), so for a step other than the last one it is rescaled to
    /// `vd_n + (h / h_last) (a_n - vd_n)`: unscaled, each change of step leaves an
    /// error in `a` that decays only by `-rho_inf` per step and shows in the error
    /// estimate as an alternating term (on the Cartesian pendulum at rtol 1e-4, 29
    /// rejected steps of 98 without the rescaling).
    fn prepare_acc(&mut self, h: f64) {
        let n = self.blocks.n;
        let (now, h_last) = (&self.now, self.now.t - self.prev.t);
        self.acc_start.copy_from_slice(&now.acc);
        if h_last > 0.0 && h != h_last {
            let r = h / h_last;
            for (i, a) in self.acc_start.iter_mut().enumerate() {
                let vd = now.yp[n + i];
                *a = vd + r * (*a - vd);
            }
        }
    }

    /// The method's `a_n+1` from the accelerations `vd` at the step's end.
    fn next_acc(&self, vd: &[f64], out: &mut [f64]) {
        let Coefficients {
            alpha_m, alpha_f, ..
        } = self.c;
        for i in 0..out.len() {
            out[i] = (alpha_f * self.now.yp[self.blocks.n + i] + (1.0 - alpha_f) * vd[i]
                - alpha_m * self.acc_start[i])
                / (1.0 - alpha_m);
        }
    }

    /// `[q, v]` at the step's end for the method's `a_n+1`, into `stage`.
    fn end_state(&mut self, h: f64, acc: &[f64]) {
        let Blocks { n, .. } = self.blocks;
        let Coefficients { gamma, beta, .. } = self.c;
        let (q, v, a) = (&self.now.y[..n], &self.now.y[n..2 * n], &self.acc_start);
        for i in 0..n {
            self.stage[i] = q[i] + h * v[i] + h * h * ((0.5 - beta) * a[i] + beta * acc[i]);
            self.stage[n + i] = v[i] + h * ((1.0 - gamma) * a[i] + gamma * acc[i]);
        }
    }

    /// Newton's iteration for `(vd, lambda)` at the end of a step of size `h`;
    /// `Ok(None)` when it does not converge with the current Jacobian.
    fn solve_step(&mut self, h: f64) -> Result<Option<Vec<f64>>, SolverError> {
        self.newton_matrix(h);
        self.prepare_acc(h);
        let Blocks { n, m } = self.blocks;
        let (bp, gp) = self.c.scales(h);
        let (rtol, atol) = self.control.newton_weights((NEWTON_RTOL, NEWTON_ATOL));
        // An update of the velocities is gamma' times that of the positions, which
        // round-off keeps above ROUNDOFF |q|: a velocity weight below gamma' times that
        // could never be met (at rtol 1e-10 on the paper wing Newton stalled there).
        let q_size = self.now.y[..n].iter().fold(0.0f64, |a, q| a.max(q.abs()));
        let v_floor = gp * ROUNDOFF * q_size;
        let mut x = self.predicted(h);
        let mut acc = vec![0.0; n];
        let mut mv = vec![0.0; n];
        let mut last_norm = f64::INFINITY;
        let ts = self.now.t + h;
        for it in 0..NEWTON_MAX {
            self.next_acc(&x[..n], &mut acc);
            self.end_state(h, &acc);
            self.stage[2 * n..].copy_from_slice(&x[n..]);
            self.stats.rhs_evals += 1;
            self.problem
                .rhs(ts, &self.stage, &mut self.f)
                .map_err(|source| SolverError::Problem {
                    t: self.now.t,
                    source,
                })?;
            mv.fill(0.0);
            for &(i, j, mij) in &self.mass_entries {
                mv[i] += mij * x[j];
            }
            let mut r = Mat::from_fn(n + m, 1, |i, _| {
                if i < n {
                    self.f[n + i] - mv[i]
                } else {
                    -bp * self.f[n + i]
                }
            });
            let Some((_, lu)) = self.lu.as_mut() else {
                return Ok(None);
            };
            lu.solve(r.as_mut());
            self.stats.linear_solves += 1;
            self.stats.nonlinear_iterations += 1;
            let mut sum = 0.0;
            for i in 0..n {
                let dvd = r[(i, 0)];
                let wq = atol + rtol * self.stage[i].abs();
                let wv = (atol + rtol * self.stage[n + i].abs()).max(v_floor);
                sum += (dvd / (bp * wq)).powi(2) + (gp * dvd / (bp * wv)).powi(2);
            }
            for (xi, d) in x.iter_mut().zip(r.col(0).iter()) {
                *xi += d;
            }
            let norm = (sum / (2 * n).max(1) as f64).sqrt();
            if !norm.is_finite() {
                return Ok(None);
            }
            let rate = norm / last_norm;
            if it > 0 && rate > SLOW_RATE {
                self.stale = true;
            }
            // The error left after this update, from the rate of contraction so far
            // (Hairer & Wanner, Solving ODEs II, IV.8): rate / (1 - rate) |update|.
            let left = if it > 0 && rate < 1.0 {
                norm * rate / (1.0 - rate)
            } else {
                norm
            };
            if norm <= 1.0 || left <= 1.0 {
                return Ok(Some(x));
            }
            last_norm = norm;
        }
        Ok(None)
    }

    /// Move the velocities of the step's end onto `Phi_q v + Phi_t = 0`: the
    /// correction `dv` smallest in the kinetic-energy norm, from
    /// `[M, Phi_q^T; Phi_q, 0] [dv; mu] = [0; -c]`, which takes out only the velocity
    /// normal to the constraints. The factorized matrix is kept over steps while its
    /// `Phi_q` serves: a solve must leave at most `PROJECTION_CONTRACTION` of the
    /// violation, else the matrix is refilled with the `Phi_q` of the step's end (on
    /// its kept sparse pattern), as it is when `Phi_q` has moved by more than
    /// `PROJECTOR_DRIFT`; the solves go on until the violation is at round-off. A
    /// `Phi_q` far from the current one also moves the velocity along the
    /// constraints: with the Jacobian's, some steps old and never refilled, the
    /// pendulum's energy error over 200 s was 7.1e-3 instead of 2.6e-4. The
    /// positions, accelerations and multipliers are the method's.
    fn project_velocities(&mut self) -> Result<(), SolverError> {
        let Blocks { n, m } = self.blocks;
        let t = self.now.t;
        let mut rates = vec![0.0; m];
        self.constraint_rates(&mut rates)?;
        // `phi_q` is now that of the step's end (it depends on the positions only).
        let largest = |v: &[f64]| v.iter().fold(0.0f64, |a, c| a.max(c.abs()));
        let gradient = self.phi_q.iter().fold(0.0f64, |a, e| a.max(e.2.abs()));
        let floor = ROUNDOFF * gradient * largest(&self.now.y[n..2 * n]);
        let mut last = largest(&rates);
        let mut fresh = self.projector.is_none() || self.projector_moved(gradient);
        if fresh {
            self.refill_projector();
        }
        for _ in 0..PROJECTION_SOLVES {
            if last <= floor {
                break;
            }
            let Some(projector) = self.projector.as_mut() else {
                break;
            };
            let mut x = Mat::from_fn(n + m, 1, |i, _| if i < n { 0.0 } else { -rates[i - n] });
            projector.solve(x.as_mut());
            self.stats.linear_solves += 1;
            let mut moved = self.now.y.clone();
            for i in 0..n {
                moved[n + i] += x[(i, 0)];
            }
            check_finite(t, &moved[n..2 * n])?;
            let mut after = vec![0.0; m];
            self.problem
                .velocity_constraints(t, &moved, &mut after, &mut self.phi_q)
                .map_err(|source| SolverError::Problem { t, source })?;
            let left = largest(&after);
            let served = left <= PROJECTION_CONTRACTION * last;
            if left < last {
                self.now.y = moved;
                (rates, last) = (after, left);
            }
            if !served && !fresh {
                self.refill_projector();
                fresh = true;
            }
        }
        self.now.yp[..n].copy_from_slice(&self.now.y[n..2 * n]);
        Ok(())
    }

    /// `Phi_q v + Phi_t` at the step's end into `rates`, and `Phi_q` into `phi_q`.
    fn constraint_rates(&mut self, rates: &mut [f64]) -> Result<(), SolverError> {
        let t = self.now.t;
        self.problem
            .velocity_constraints(t, &self.now.y, rates, &mut self.phi_q)
            .map(|_| ())
            .map_err(|source| SolverError::Problem { t, source })
    }

    /// Whether `Phi_q` moved since the projection matrix was built by more than
    /// `PROJECTOR_DRIFT` of its largest entry `gradient`.
    fn projector_moved(&self, gradient: f64) -> bool {
        let (a, b) = (&self.phi_q, &self.projector_phi_q);
        a.len() != b.len()
            || a.iter().zip(b).any(|(x, y)| {
                (x.0, x.1) != (y.0, y.1) || (x.2 - y.2).abs() > PROJECTOR_DRIFT * gradient
            })
    }

    /// Factor `[M, Phi_q^T; Phi_q, 0]` with the `phi_q` held, on the kept pattern.
    fn refill_projector(&mut self) {
        let Blocks { n, m } = self.blocks;
        let mut phi_q = Mat::<f64>::zeros(m, n);
        for &(r, c, v) in &self.phi_q {
            phi_q[(r, c)] += v;
        }
        let mass = &self.mass;
        let entry = |r: usize, c: usize| match (r < n, c < n) {
            (true, true) => mass[(r, c)],
            (true, false) => phi_q[(c - n, r)],
            (false, true) => phi_q[(r - n, c)],
            (false, false) => 0.0,
        };
        if !self.projector.as_mut().is_some_and(|p| p.refill(entry)) {
            let matrix = Mat::from_fn(n + m, n + m, entry);
            self.projector = Some(NewtonLu::factor(matrix.as_ref(), self.projector.take()));
        }
        self.projector_phi_q.clone_from(&self.phi_q);
    }

    /// Newton's start for `(vd, lambda)` at the end of a step `h`: extrapolated
    /// linearly from the last two step ends (the last step's values after a restart).
    fn predicted(&self, h: f64) -> Vec<f64> {
        let n = self.blocks.n;
        let (p, c) = (&self.prev, &self.now);
        let hp = c.t - p.t;
        let s = if hp > 0.0 { h / hp } else { 0.0 };
        let at = |cur: f64, old: f64| cur + s * (cur - old);
        c.yp[n..2 * n]
            .iter()
            .zip(&p.yp[n..2 * n])
            .chain(c.y[2 * n..].iter().zip(&p.y[2 * n..]))
            .map(|(&cur, &old)| at(cur, old))
            .collect()
    }
}

impl<P: Problem> StepParts for Index3Stepper<P> {
    const WHAT: &'static str = "generalized-alpha (index 3)";
    fn time(&self) -> f64 {
        self.now.t
    }
    fn stats_mut(&mut self) -> &mut Stats {
        &mut self.stats
    }
    fn control_mut(&mut self) -> &mut StepControl {
        &mut self.control
    }
    fn max_steps(&self) -> usize {
        self.max_steps
    }
    fn jacobian_stale(&self) -> bool {
        self.stale
    }
    fn refresh_jacobian(&mut self) -> Result<(), SolverError> {
        Index3Stepper::refresh_jacobian(self)
    }
    fn solve_step(&mut self, h: f64) -> Result<Option<Vec<f64>>, SolverError> {
        Index3Stepper::solve_step(self, h)
    }
    /// The estimate from the method's accelerations at the step's ends.
    fn error_norm(&mut self, h: f64, x: &[f64]) -> f64 {
        if !self.control.is_adaptive() {
            return 0.0;
        }
        let n = self.blocks.n;
        let mut acc = vec![0.0; n];
        self.next_acc(&x[..n], &mut acc);
        self.end_state(h, &acc);
        self.control
            .error(h, &self.now.y[..n], &self.stage[..n], &self.acc_start, &acc)
    }
    /// Take the converged `(vd, lambda)`.
    fn accept(&mut self, h: f64, t_new: f64, x: &[f64]) -> Result<(), SolverError> {
        let Blocks { n, .. } = self.blocks;
        let mut acc = vec![0.0; n];
        self.next_acc(&x[..n], &mut acc);
        self.end_state(h, &acc);
        std::mem::swap(&mut self.prev, &mut self.now);
        let (prev, now) = (&self.prev, &mut self.now);
        now.t = t_new;
        now.y[..2 * n].copy_from_slice(&self.stage[..2 * n]);
        now.y[2 * n..].copy_from_slice(&x[n..]);
        now.yp[..n].copy_from_slice(&self.stage[n..2 * n]);
        now.yp[n..2 * n].copy_from_slice(&x[..n]);
        for (k, lam) in x[n..].iter().enumerate() {
            now.yp[2 * n + k] = (lam - prev.y[2 * n + k]) / h;
        }
        now.acc.copy_from_slice(&acc);
        check_finite(t_new, &now.y)?;
        if self.project {
            self.project_velocities()?;
        }
        Ok(())
    }
}

impl<P: Problem> Stepper<P> for Index3Stepper<P> {
    fn t(&self) -> f64 {
        self.now.t
    }
    fn y(&self) -> &[f64] {
        &self.now.y
    }
    fn yp(&self) -> &[f64] {
        &self.now.yp
    }

    /// An adaptive step is not cut for an output: its cubic Hermite interpolant is of
    /// the steps' order. A fixed step lands on outputs that are multiples of it.
    fn interpolates_outputs(&self) -> bool {
        self.control.is_adaptive()
    }

    fn step(&mut self, t_limit: f64) -> Result<f64, SolverError> {
        take_step(self, t_limit)
    }

    fn advance_to(&mut self, t_stop: f64) -> Result<(), SolverError> {
        check_stop(self.now.t, t_stop)?;
        while self.now.t < t_stop {
            let before = self.now.t;
            self.step(t_stop)?;
            if self.now.t == before {
                self.now.t = t_stop;
            }
        }
        Ok(())
    }

    /// Cubic Hermite in `q` (with `v`) and in `v` (with `vd`), linear in `lambda`.
    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), SolverError> {
        let (p, c) = (&self.prev, &self.now);
        interpolate_index3((p.t, &p.y, &p.yp), (c.t, &c.y, &c.yp), self.blocks.n, t, y)
    }

    /// The accelerations restart from the equations at the current state; the
    /// Jacobian is kept.
    fn restart(&mut self) -> Result<(), SolverError> {
        self.start_rates()
    }

    fn set_state(&mut self, y: &[f64]) -> Result<(), SolverError> {
        replace_state(self.now.t, &mut self.now.y, y)?;
        self.restart()
    }

    /// A new run from `(t, y)`: the history and the controller's step start again.
    fn reset(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        check_time("t", t)?;
        self.now.t = t;
        self.set_state(y)?;
        let n = self.blocks.n;
        self.control.forget();
        let now = &self.now;
        self.control
            .guess_first(&now.y[..n], &now.y[n..2 * n], &now.acc);
        Ok(())
    }

    /// The history carries on (the next step evaluates the new inputs at its end);
    /// the state is marked for [`Stepper::rewind`].
    fn inputs_changed(&mut self) -> Result<(), SolverError> {
        self.mark = Some(self.now.clone());
        Ok(())
    }

    /// Back to the marked state with its history; elsewhere a [`Stepper::reset`].
    fn rewind(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        match &self.mark {
            Some(mark) if mark.t == t && mark.y.as_slice() == y => {
                self.now = mark.clone();
                self.prev = mark.clone();
                self.control.restart();
                Ok(())
            }
            _ => self.reset(t, y),
        }
    }

    fn stats(&self) -> Stats {
        self.stats
    }
    fn problem(&self) -> &P {
        &self.problem
    }
    fn problem_mut(&mut self) -> &mut P {
        &mut self.problem
    }
}
