//! The index-3 augmented Lagrangian formulation with mass-orthogonal projections
//! (ALI3-P: Bayo & Ledesma, "Augmented Lagrangian and mass-orthogonal projection
//! methods for constrained multibody dynamics", Nonlinear Dyn. 9, 1996; Cuadrado,
//! Cardenal, Morer & Bayo, Multibody Syst. Dyn. 4, 2000) with the trapezoidal rule,
//! on the second-order index-3 form `y = [q, v, lambda]`, `q' = v`,
//! `M v' = f_v(q, v, lambda, t)` (linear in `lambda`: `Q - Phi_q^T lambda`),
//! `0 = Phi(q, t)`.
//!
//! The trapezoidal rule gives the end of a step `h` from its accelerations `a`:
//! `q = q_n + h v_n + (h^2/4)(a_n + a)`, `v = v_n + (h/2)(a_n + a)`. The
//! constraints enter through a penalty `A = diag(alpha_k)` and multipliers
//! `lambda*` that a Newton iteration on
//!
//! ```text
//! r(a) = M a - f_v(q, v, lambda* + A Phi(q)) = 0,
//! lambda* <- lambda* + A Phi(q)          (each iteration)
//! N = M - (h/2) J_vv - (h^2/4) J_vq + (h^2/4) Phi_q^T A Phi_q
//! ```
//!
//! drives to `Phi = 0` and `lambda*` to the multipliers (`J` the problem's `df/dy`,
//! evaluated once per step at the predicted end of the step; `N` is the tangent of
//! `r` times `h^2/4` in the positions, of the coordinates' order only, symmetric
//! where the forces are conservative, and of order one as `h -> 0`). Each
//! constraint's `alpha_k` makes its term weigh `penalty` times the mass, whatever
//! the size of its gradient. The velocities and accelerations are then projected
//! onto the velocity and acceleration constraints with the same matrix:
//!
//! ```text
//! N dv = -(h^2/4) Phi_q^T A (Phi_q v + Phi_t)
//! N da = -(h^2/4) Phi_q^T A (Phi_q a - gamma)
//! ```
//!
//! Repeated, these are a fixed-point iteration of the projection; here they are
//! the first direction of a conjugate-gradient solve of it, which goes on until the
//! violation is at round-off. The multipliers are then the ones the projected
//! accelerations call for, so all three levels of the constraints hold at every
//! step (`Phi_q a - gamma` as the problem gives it, or the central difference of
//! the velocity constraints along `(v, a)`). The rule is second order; it keeps a
//! linear system's energy, and the projections take a little out, at third order
//! in the step.
use faer::{unzip, zip, Mat, MatMut};
use wingdyn_solver::{
    check_finite, check_initial, check_stop, check_time, replace_state, Form, Method, NewtonLu,
    Problem, SolverError, Stats, Stepper,
};

// Newton converges when the weighted RMS of the update of `q`, with generalized-
// alpha's weights `NEWTON_ATOL + NEWTON_RTOL |q|`, is below 1.
use crate::galpha::{Blocks, NEWTON_ATOL, NEWTON_RTOL};
use crate::{interpolate_index3, next_fixed_step};

/// Newton iterations per step before the step fails.
const NEWTON_MAX: usize = 10;
/// Conjugate-gradient iterations (one solve each) per projection at most. To
/// round-off, measured at 1 ms: about 4 per level on the paper wing (five
/// fixed-point solves left |Phi_q q'' - gamma| at 3.1e-10 against accelerations of
/// 1e3 m/s^2), 8 to 9 on the 24-body cantilever.
const PROJECTION_SOLVES: usize = 30;
/// Iterations of the penalized acceleration solve at a start.
const START_ITERATIONS: usize = 30;
/// Round-off of a constraint level, relative to its scale.
const ROUNDOFF: f64 = 100.0 * f64::EPSILON;
/// The penalty weight an automatic choice starts from. Larger weights hold the
/// constraints no better (the iteration drives them to Newton's tolerance either
/// way), but the iteration needs them on long chains: the smallest eigenvalue of
/// the constraints' Gram matrix `Phi_q M^-1 Phi_q^T` falls with the chain's length,
/// and with it the share of a violation each iteration takes out along it (the
/// 24-body cantilever runs with 1e2 at 1 ms, at 4.7 Newton iterations a step, and
/// fails with it at 3 ms, at t = 0.026 s).
pub const DEFAULT_PENALTY: f64 = 1e2;
/// The penalty weights [`Ali3p`] accepts: below 10 each Newton iteration leaves more
/// than a tenth of the violation even on a single body; above 1e4 the Newton matrix,
/// which holds `Phi_q` from the predicted end of the step, feeds the motion along the
/// constraints a penalty force of order `penalty` times the turn of `Phi_q` over
/// Newton's updates, and the error stops converging (the pendulum at 10 ms: 2.9e-4
/// with 1e2, 3.6e-4 with 1e4, 1.3e-2 with 1e5; at 1e6 Newton fails).
pub const PENALTY_RANGE: (f64, f64) = (1e1, 1e4);

/// ALI3-P with a fixed step `dt` (s), shortened only to land on a stop time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ali3p {
    /// The step (s).
    pub dt: f64,
    /// The penalty `alpha`'s weight against the mass matrix: `alpha (h^2/4)
    /// |Phi_q,k|^2 = penalty * max diag(M)` for each constraint `k`. `None`:
    /// automatic, [`DEFAULT_PENALTY`] raised tenfold (up to the top of
    /// [`PENALTY_RANGE`]) at a step whose Newton iteration fails, which is then
    /// taken again, and kept for the rest of the run. A given weight is kept as
    /// given.
    pub penalty: Option<f64>,
    /// Largest number of steps before [`SolverError::TooManySteps`].
    pub max_steps: usize,
}

impl Ali3p {
    /// The method with step `dt` and the automatic penalty, a budget of ten million
    /// steps.
    pub fn new(dt: f64) -> Self {
        Self {
            dt,
            penalty: None,
            max_steps: 10_000_000,
        }
    }

    /// This method with the penalty weight `penalty`.
    pub fn with_penalty(mut self, penalty: f64) -> Self {
        self.penalty = Some(penalty);
        self
    }

    fn check_options(&self) -> Result<(), SolverError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(SolverError::invalid("dt", self.dt, "a finite step > 0 s"));
        }
        let (low, high) = PENALTY_RANGE;
        match self.penalty {
            Some(p) if !(p.is_finite() && (low..=high).contains(&p)) => Err(SolverError::invalid(
                "penalty",
                p,
                format!("{low:e} ..= {high:e}"),
            )),
            _ => Ok(()),
        }
    }
}

impl Method for Ali3p {
    type Stepper<P: Problem> = Ali3pStepper<P>;

    fn name(&self) -> &'static str {
        "ali3p"
    }

    fn check_form(&self, form: Form) -> Result<(), SolverError> {
        match form {
            Form::Mass { index: 3 } => Ok(()),
            other => Err(SolverError::UnsupportedForm {
                method: "ali3p",
                form: other.describe(),
                hint: "ALI3-P integrates the index-3 DAE of natural coordinates; use the \
                       index-3 formulation, or generalized-alpha for the others"
                    .into(),
            }),
        }
    }

    fn init<P: Problem>(
        &self,
        problem: P,
        t0: f64,
        y0: &[f64],
    ) -> Result<Ali3pStepper<P>, SolverError> {
        self.check_form(problem.form())?;
        self.check_options()?;
        Ali3pStepper::new(problem, self, t0, y0)
    }
}

/// The state at a step boundary: `y = [q, v, lambda]` and `y' = [v, a, 0]`.
#[derive(Debug, Clone)]
struct Point {
    t: f64,
    y: Vec<f64>,
    yp: Vec<f64>,
}

/// A converged step's end: `y = [q, v, lambda]` and the accelerations.
type EndOfStep = (Vec<f64>, Vec<f64>);

/// A running ALI3-P integration.
pub struct Ali3pStepper<P> {
    problem: P,
    dt: f64,
    max_steps: usize,
    /// The penalty weight in use, and the one given (`None`: automatic).
    penalty: f64,
    given_penalty: Option<f64>,
    blocks: Blocks,
    now: Point,
    prev: Point,
    /// `M_vv` and its nonzeros `(i, j, M_ij)`.
    mass: Mat<f64>,
    mass_entries: Vec<(usize, usize, f64)>,
    /// The penalty `alpha_k` of each constraint for the Newton matrix.
    alphas: Vec<f64>,
    /// `df/dy`, the Newton matrix and its factorization of the current step.
    jac: Mat<f64>,
    newton: Mat<f64>,
    lu: Option<NewtonLu>,
    /// `Phi_q Phi_q^T` of the multipliers' least-squares solve, its factorization,
    /// and `Phi_q`'s nonzeros `(row, value)` column by column that build it.
    multiplier_gram: Mat<f64>,
    multiplier_lu: Option<NewtonLu>,
    phi_q_columns: Vec<Vec<(usize, f64)>>,
    /// The last step's Newton multipliers `lambda*` (module docs), the start of the
    /// next step's: they are the position problem's, a mean over the step, and
    /// differ from the instantaneous multipliers in the state by O(h), which the
    /// penalty iteration would take several more iterations to make up.
    step_multipliers: Vec<f64>,
    /// The step's before that (equal to the last after a start).
    earlier_multipliers: Vec<f64>,
    /// +1 where the multipliers enter the forces as `-Phi_q^T lambda`, -1 where as
    /// `+Phi_q^T lambda` (read from the Jacobian at the start): the sign of the
    /// multiplier update that makes the penalty restore the constraints.
    multiplier_sign: f64,
    /// The nonzeros of `Phi_q` at the last call of the velocity constraints.
    phi_q: Vec<(usize, usize, f64)>,
    stats: Stats,
}

/// A constraint level that the projections hold.
#[derive(Clone, Copy)]
enum Level {
    /// `Phi_q q' + Phi_t = 0`, in the velocities.
    Velocity,
    /// `Phi_q q'' - gamma = 0`, in the accelerations.
    Acceleration,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// The largest absolute value of `v`.
fn largest(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

impl<P: Problem> Ali3pStepper<P> {
    fn new(problem: P, method: &Ali3p, t0: f64, y0: &[f64]) -> Result<Self, SolverError> {
        let dim = problem.dim();
        check_initial(t0, y0, dim)?;
        let blocks = Blocks::of(
            "ali3p",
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
        };
        let mut stepper = Self {
            problem,
            dt: method.dt,
            max_steps: method.max_steps,
            penalty: method.penalty.unwrap_or(DEFAULT_PENALTY),
            given_penalty: method.penalty,
            blocks,
            prev: point.clone(),
            now: point,
            mass_entries: (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .filter(|&(i, j)| mass[(i, j)] != 0.0)
                .map(|(i, j)| (i, j, mass[(i, j)]))
                .collect(),
            mass,
            alphas: Vec::new(),
            jac: Mat::zeros(dim, dim),
            newton: Mat::zeros(n, n),
            lu: None,
            multiplier_gram: Mat::zeros(blocks.m, blocks.m),
            multiplier_lu: None,
            phi_q_columns: vec![Vec::new(); n],
            multiplier_sign: 1.0,
            step_multipliers: Vec::new(),
            earlier_multipliers: Vec::new(),
            phi_q: Vec::new(),
            stats: Stats::default(),
        };
        let mut rates = vec![0.0; blocks.m];
        if !stepper.velocity_constraints(t0, y0, &mut rates)? {
            return Err(SolverError::UnsupportedForm {
                method: "ali3p",
                form: "an index-3 DAE without its velocity constraints".into(),
                hint: "the projections need Phi_q v + Phi_t (Problem::velocity_constraints)".into(),
            });
        }
        stepper.start()?;
        stepper.stats.restarts = 0;
        Ok(stepper)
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

    /// The velocity constraints at `(t, y)` into `rates`, `Phi_q` into `phi_q`;
    /// whether the problem gives them.
    fn velocity_constraints(
        &mut self,
        t: f64,
        y: &[f64],
        rates: &mut [f64],
    ) -> Result<bool, SolverError> {
        self.problem
            .velocity_constraints(t, y, rates, &mut self.phi_q)
            .map_err(|source| SolverError::Problem { t, source })
    }

    /// `Phi_q^T c` from the nonzeros of `Phi_q`.
    fn phi_q_t(&self, c: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.blocks.n];
        for &(r, j, v) in &self.phi_q {
            out[j] += v * c[r];
        }
        out
    }

    /// `Phi_q x` from the nonzeros of `Phi_q`.
    fn phi_q_times(&self, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.blocks.m];
        for &(r, j, v) in &self.phi_q {
            out[r] += v * x[j];
        }
        out
    }

    fn refresh_jacobian(&mut self) -> Result<(), SolverError> {
        let t = self.now.t;
        self.problem
            .rhs_jacobian(t, &self.now.y, &mut self.jac)
            .map_err(|source| SolverError::Problem { t, source })?;
        self.stats.jacobian_evals += 1;
        Ok(())
    }

    /// The sign of `-sum_k sum_i (df_v/dlambda)_ik (Phi_q)_ki` in the Jacobian, +1 for
    /// forces `-Phi_q^T lambda` (the multipliers' columns against the constraint
    /// rows).
    fn read_multiplier_sign(&self) -> f64 {
        let Blocks { n, m } = self.blocks;
        let j = &self.jac;
        let dot: f64 = (0..m)
            .flat_map(|k| (0..n).map(move |i| (k, i)))
            .map(|(k, i)| j[(n + i, 2 * n + k)] * j[(2 * n + k, i)])
            .sum();
        if dot > 0.0 {
            -1.0
        } else {
            1.0
        }
    }

    /// The constraint rows of the Jacobian, each as its nonzeros `(column, value)`.
    fn constraint_rows(&self) -> Vec<Vec<(usize, f64)>> {
        let Blocks { n, m } = self.blocks;
        let j = &self.jac;
        (0..m)
            .map(|k| {
                (0..n)
                    .map(|c| (c, j[(2 * n + k, c)]))
                    .filter(|&(_, v)| v != 0.0)
                    .collect()
            })
            .collect()
    }

    /// The penalty of each constraint: `alpha_k (dt^2/4) |Phi_q,k|^2 = penalty * max
    /// diag(M)` with the nominal step `dt`, so that every constraint, whatever the
    /// size of its gradient, weighs `penalty` times the mass (a single `alpha` would
    /// leave the constraints with small gradients weakly held, and the projections
    /// would converge slowly on them). A step shortened to land on a stop keeps
    /// them: penalties for the step taken would grow as 1 / h^2, and with them the
    /// multipliers' round-off alpha Phi (on a step of 1e-9 s, by 1e12).
    fn penalties(&self, rows: &[Vec<(usize, f64)>]) -> Vec<f64> {
        let h = self.dt;
        let n = self.blocks.n;
        let mass_scale = (0..n)
            .fold(0.0f64, |a, i| a.max(self.mass[(i, i)]))
            .max(f64::MIN_POSITIVE);
        rows.iter()
            .map(|row| {
                let size: f64 = row.iter().map(|e| e.1 * e.1).sum();
                if size > 0.0 {
                    self.penalty * mass_scale / (0.25 * h * h * size)
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// `Phi_q^T diag(alphas) Phi_q` from the constraint rows.
    fn weighted_gram(&self, rows: &[Vec<(usize, f64)>], alphas: &[f64]) -> Mat<f64> {
        let n = self.blocks.n;
        let mut gram = Mat::<f64>::zeros(n, n);
        for (row, &alpha) in rows.iter().zip(alphas) {
            for &(a, va) in row {
                for &(b, vb) in row {
                    gram[(a, b)] += alpha * va * vb;
                }
            }
        }
        gram
    }

    /// The factorized Newton matrix `N` for the step `h` (module docs), with the
    /// constraints' penalties.
    fn newton_matrix(&mut self, h: f64) {
        let n = self.blocks.n;
        let rows = self.constraint_rows();
        self.alphas = self.penalties(&rows);
        let gram = self.weighted_gram(&rows, &self.alphas);
        let (c2, c1) = (0.25 * h * h, 0.5 * h);
        let (j_vq, j_vv) = (
            self.jac.submatrix(n, 0, n, n),
            self.jac.submatrix(n, n, n, n),
        );
        zip!(&mut self.newton, &self.mass, j_vq, j_vv, &gram).for_each(
            |unzip!(entry, m, j_vq, j_vv, g)| *entry = *m - c1 * *j_vv - c2 * *j_vq + c2 * *g,
        );
        self.lu = Some(NewtonLu::factor(self.newton.as_ref(), self.lu.take()));
    }

    /// Solve `N x = b` in place.
    fn solve(&mut self, b: &mut [f64]) {
        let Some(lu) = self.lu.as_mut() else {
            return;
        };
        let n = b.len();
        lu.solve(MatMut::from_column_major_slice_mut(b, n, 1));
        self.stats.linear_solves += 1;
    }

    /// The weights `B = (dt^2/4) diag(alpha_k)` at the current penalty and the
    /// factorized `M + Phi_q^T B Phi_q` (the Newton matrix as `h -> 0`).
    fn start_matrix(&self, rows: &[Vec<(usize, f64)>]) -> (Vec<f64>, NewtonLu) {
        let n = self.blocks.n;
        let c2 = 0.25 * self.dt * self.dt;
        let betas: Vec<f64> = self.penalties(rows).iter().map(|a| c2 * a).collect();
        let gram = self.weighted_gram(rows, &betas);
        let mass = &self.mass;
        let matrix = Mat::from_fn(n, n, |r, c| mass[(r, c)] + gram[(r, c)]);
        (betas, NewtonLu::factor(matrix.as_ref(), None))
    }

    /// Accelerations and multipliers at the current state, from the index-1 system
    /// by the augmented Lagrangian
    /// `(M + Phi_q^T B Phi_q) da = -[M a - f_v(q, v, lambda*) + Phi_q^T B e]`,
    /// `lambda* <- lambda* + B e` with `e = Phi_q a - gamma` and
    /// `B = (dt^2/4) diag(alpha_k)` (the penalties against the mass matrix), until the
    /// accelerations stop changing: then `M a = f_v(q, v, lambda*)` and
    /// `Phi_q a = gamma`. Unlike `M^-1 f_v` it holds where `M` is singular (massless
    /// coordinates fixed by constraints).
    fn start(&mut self) -> Result<(), SolverError> {
        let Blocks { n, m } = self.blocks;
        let t = self.now.t;
        // `Phi_q` at these positions for the pushes below (a new state may have
        // moved them; the problem's acceleration constraints do not give it).
        let y = self.now.y.clone();
        let mut rates = vec![0.0; m];
        self.velocity_constraints(t, &y, &mut rates)?;
        self.refresh_jacobian()?;
        self.multiplier_sign = self.read_multiplier_sign();
        let rows = self.constraint_rows();
        let (betas, mut lu) = self.start_matrix(&rows);
        let mut acc = vec![0.0; n];
        let mut y = y;
        for _ in 0..START_ITERATIONS {
            let f = self.evaluate(t, &y)?;
            let excess = self.acceleration_violation(t, &y, &acc)?;
            let weighted: Vec<f64> = excess.iter().zip(&betas).map(|(e, b)| e * b).collect();
            let push = self.phi_q_t(&weighted);
            let mut mv = vec![0.0; n];
            for &(i, j, mij) in &self.mass_entries {
                mv[i] += mij * acc[j];
            }
            let mut da = Mat::from_fn(n, 1, |i, _| -(mv[i] - f[n + i] + push[i]));
            lu.solve(da.as_mut());
            self.stats.linear_solves += 1;
            for (a, d) in acc.iter_mut().zip(da.col(0).iter()) {
                *a += d;
            }
            for k in 0..m {
                y[2 * n + k] += self.multiplier_sign * weighted[k];
            }
            let change = largest(&da.col(0).iter().copied().collect::<Vec<_>>());
            if change <= 1e-12 * largest(&acc).max(f64::MIN_POSITIVE) {
                break;
            }
        }
        check_finite(t, &acc)?;
        check_finite(t, &y)?;
        self.now.y = y;
        let now = &mut self.now;
        now.yp.fill(0.0);
        now.yp[..n].copy_from_slice(&now.y[n..2 * n]);
        now.yp[n..2 * n].copy_from_slice(&acc);
        self.stats.restarts += 1;
        self.step_multipliers = self.now.y[2 * n..].to_vec();
        self.earlier_multipliers = self.step_multipliers.clone();
        self.prev = self.now.clone();
        Ok(())
    }

    /// `Phi_q a - gamma` at `(t, y)` for the accelerations `a`: as the problem gives
    /// it ([`Problem::acceleration_constraints`]), or else the time derivative of the
    /// velocity constraints along `(q', v') = (v, a)` by central differences (exact
    /// for constraints bilinear in `q`, whatever the step, but for `Phi_t`).
    fn acceleration_violation(
        &mut self,
        t: f64,
        y: &[f64],
        acc: &[f64],
    ) -> Result<Vec<f64>, SolverError> {
        let Blocks { n, m } = self.blocks;
        let mut given = vec![0.0; m];
        if self
            .problem
            .acceleration_constraints(t, y, acc, &mut given)
            .map_err(|source| SolverError::Problem { t, source })?
        {
            return Ok(given);
        }
        let size = largest(&y[..n]).max(1.0);
        let speed = largest(&y[n..2 * n]);
        let s = 1e-3 * (size / speed.max(f64::MIN_POSITIVE)).min(1.0);
        let mut d = vec![0.0; m];
        for sign in [1.0, -1.0] {
            let mut shifted = y.to_vec();
            for i in 0..n {
                shifted[i] += sign * s * y[n + i];
                shifted[n + i] += sign * s * acc[i];
            }
            let mut c = vec![0.0; m];
            self.velocity_constraints(t + sign * s, &shifted, &mut c)?;
            for k in 0..m {
                d[k] += sign * c[k];
            }
        }
        // The calls above leave `phi_q` at the shifted positions: restore it.
        let mut c = vec![0.0; m];
        self.velocity_constraints(t, y, &mut c)?;
        Ok(d.into_iter().map(|v| v / (2.0 * s)).collect())
    }

    /// Newton's iteration for `(q, lambda*)` at the end of a step `h`, in the
    /// accelerations `a` (`q = q_n + h v_n + (h^2/4)(a_n + a)`, `v = v_n + (h/2)(a_n +
    /// a)`): the update of `a` solves `N da = -(M a - f_v)`, the same matrix as for
    /// `q` (module docs) without the round-off that `(4/h^2)(q - q_n)` takes on a
    /// short step landing on a stop. The end state and its accelerations; `Ok(None)`
    /// when it does not converge.
    fn solve_step(&mut self, h: f64) -> Result<Option<EndOfStep>, SolverError> {
        let Blocks { n, .. } = self.blocks;
        let (c2, c1, ts) = (0.25 * h * h, 0.5 * h, self.now.t + h);
        let (qn, vn, an) = (
            self.now.y[..n].to_vec(),
            self.now.y[n..2 * n].to_vec(),
            self.now.yp[n..2 * n].to_vec(),
        );
        let mut acc = an.clone();
        let mut stage = self.now.y.clone();
        let place = |stage: &mut [f64], acc: &[f64]| {
            for i in 0..n {
                stage[i] = qn[i] + h * vn[i] + c2 * (an[i] + acc[i]);
                stage[n + i] = vn[i] + c1 * (an[i] + acc[i]);
            }
        };
        place(&mut stage, &acc);
        // The last two steps' multipliers extrapolated: a start O(h^2) from the
        // answer, where the last step's alone is O(h).
        let mut multipliers: Vec<f64> = self
            .step_multipliers
            .iter()
            .zip(&self.earlier_multipliers)
            .map(|(last, earlier)| 2.0 * last - earlier)
            .collect();
        // The Newton matrix at the predicted end of the step: its penalty term
        // alpha Phi_q^T Phi_q outweighs the mass by `penalty` along the constraint
        // normals, so a Phi_q from the step's start, turned by omega h, would feed the
        // motion along the constraints a penalty force of order penalty * omega h
        // and Newton would diverge (on the pendulum at 10 ms, from t = 0.11 s).
        self.problem
            .rhs_jacobian(ts, &stage, &mut self.jac)
            .map_err(|source| SolverError::Problem { t: ts, source })?;
        self.stats.jacobian_evals += 1;
        self.newton_matrix(h);
        // The forces are linear in the multipliers: `df_v/dlambda` (`-Phi_q^T` at the
        // predicted end, where the Newton updates have moved `q` by far less than the
        // step) carries one evaluation's forces to the pushed multipliers.
        let coupling: Vec<(usize, usize, f64)> = (0..self.blocks.m)
            .flat_map(|k| (0..n).map(move |i| (i, k)))
            .map(|(i, k)| (i, k, self.jac[(n + i, 2 * n + k)]))
            .filter(|e| e.2 != 0.0)
            .collect();
        for it in 0..NEWTON_MAX {
            // lambda* <- lambda* + alpha Phi(q_i) after each Newton update (not before
            // the first: Newton's step already answers the penalty force of the
            // violation it starts from), and the force takes lambda* + alpha Phi.
            stage[2 * n..].copy_from_slice(&multipliers);
            let mut f = self.evaluate(ts, &stage)?;
            let mut shift = vec![0.0; self.blocks.m];
            for k in 0..self.blocks.m {
                let pushed = self.multiplier_sign * self.alphas[k] * f[2 * n + k];
                if it > 0 {
                    multipliers[k] += pushed;
                }
                shift[k] = multipliers[k] + pushed - stage[2 * n + k];
                stage[2 * n + k] = multipliers[k] + pushed;
            }
            for &(i, k, v) in &coupling {
                f[n + i] += v * shift[k];
            }
            let mut r = vec![0.0; n];
            for &(i, j, mij) in &self.mass_entries {
                r[i] += mij * acc[j];
            }
            for i in 0..n {
                r[i] = f[n + i] - r[i];
            }
            self.solve(&mut r);
            self.stats.nonlinear_iterations += 1;
            for (a, d) in acc.iter_mut().zip(&r) {
                *a += d;
            }
            place(&mut stage, &acc);
            let sum: f64 = (0..n)
                .map(|i| (c2 * r[i] / (NEWTON_ATOL + NEWTON_RTOL * stage[i].abs())).powi(2))
                .sum();
            let norm = (sum / n.max(1) as f64).sqrt();
            if !norm.is_finite() {
                return Ok(None);
            }
            if norm <= 1.0 {
                self.earlier_multipliers =
                    std::mem::replace(&mut self.step_multipliers, multipliers);
                return Ok(Some((stage, acc)));
            }
        }
        Ok(None)
    }

    /// Project the velocities, then the accelerations, of the state `y` at `t`
    /// (module docs); `acc` holds the trapezoidal accelerations on entry.
    fn project(
        &mut self,
        t: f64,
        y: &mut [f64],
        acc: &mut [f64],
        h: f64,
    ) -> Result<(), SolverError> {
        let weights: Vec<f64> = self.alphas.iter().map(|a| 0.25 * h * h * a).collect();
        self.project_level(Level::Velocity, t, y, acc, &weights)?;
        self.project_level(Level::Acceleration, t, y, acc, &weights)?;
        check_finite(t, y)?;
        check_finite(t, acc)
    }

    /// The violation of one level at `(t, y)` with the accelerations `acc`; the
    /// velocity level also refreshes `phi_q` (which the positions alone decide, and
    /// the projections keep).
    fn violation(
        &mut self,
        level: Level,
        t: f64,
        y: &[f64],
        acc: &[f64],
    ) -> Result<Vec<f64>, SolverError> {
        match level {
            Level::Velocity => {
                let mut c = vec![0.0; self.blocks.m];
                self.velocity_constraints(t, y, &mut c)?;
                Ok(c)
            }
            Level::Acceleration => self.acceleration_violation(t, y, acc),
        }
    }

    /// Project one level: the correction `x = N^-1 Phi_q^T mu` that puts its
    /// violation `c` to zero, `S mu = -c` with `S = Phi_q N^-1 Phi_q^T`, by
    /// conjugate gradients preconditioned by the weights `B` (the module docs'
    /// iteration is the same with a unit step along each residual). Each
    /// preconditioned iteration leaves `1 / (1 + x)` of a violation along the
    /// eigenvalue `x` of `Phi_q M^-1 Phi_q^T B`, which falls with the length of a
    /// chain: on the 24-body cantilever five such solves left |Phi_q q'| at 2.9e-8
    /// and |Phi_q q'' - gamma| at 3.8e-5, where conjugate gradients reach round-off.
    /// `N` is symmetric where the forces are conservative; elsewhere the best
    /// iterate is kept, so the projection never leaves more than it found.
    fn project_level(
        &mut self,
        level: Level,
        t: f64,
        y: &mut [f64],
        acc: &mut [f64],
        weights: &[f64],
    ) -> Result<(), SolverError> {
        let n = self.blocks.n;
        let store = |x: &[f64], y: &mut [f64], acc: &mut [f64]| match level {
            Level::Velocity => y[n..2 * n].copy_from_slice(x),
            Level::Acceleration => acc.copy_from_slice(x),
        };
        let c = self.violation(level, t, y, acc)?;
        let gradient = self.phi_q.iter().fold(0.0f64, |a, e| a.max(e.2.abs()));
        let mut x = match level {
            Level::Velocity => y[n..2 * n].to_vec(),
            Level::Acceleration => acc.to_vec(),
        };
        let floor = ROUNDOFF * gradient * largest(&x).max(f64::MIN_POSITIVE);
        let (mut best, mut best_size) = (x.clone(), largest(&c));
        let mut r: Vec<f64> = c.iter().map(|v| -v).collect();
        let mut z: Vec<f64> = r.iter().zip(weights).map(|(r, w)| r * w).collect();
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        for _ in 0..PROJECTION_SOLVES {
            if best_size <= floor {
                break;
            }
            let mut u = self.phi_q_t(&p);
            self.solve(&mut u);
            let sp = self.phi_q_times(&u);
            let curvature = dot(&p, &sp);
            if !(curvature > 0.0 && curvature.is_finite()) {
                break;
            }
            let step = rz / curvature;
            for (xi, ui) in x.iter_mut().zip(&u) {
                *xi += step * ui;
            }
            store(&x, y, acc);
            // The true violation, not the recursive one: it decides the stop.
            let c = self.violation(level, t, y, acc)?;
            let size = largest(&c);
            if size < best_size {
                (best, best_size) = (x.clone(), size);
            }
            r = c.iter().map(|v| -v).collect();
            z = r.iter().zip(weights).map(|(r, w)| r * w).collect();
            let rz_next = dot(&r, &z);
            let ratio = rz_next / rz;
            for (pi, zi) in p.iter_mut().zip(&z) {
                *pi = zi + ratio * *pi;
            }
            rz = rz_next;
        }
        store(&best, y, acc);
        Ok(())
    }

    /// One step towards `t_limit`.
    fn take_step(&mut self, t_limit: f64) -> Result<f64, SolverError> {
        let t = self.now.t;
        check_stop(t, t_limit)?;
        if self.stats.steps >= self.max_steps {
            return Err(SolverError::TooManySteps {
                t,
                max_steps: self.max_steps,
            });
        }
        let Some((h, last)) = next_fixed_step(t, t_limit, self.dt) else {
            return Ok(t);
        };
        // A failure inside the step reports the time reached, the step's start.
        let at_start = |e: SolverError| match e {
            SolverError::Problem { source, .. } => SolverError::Problem { t, source },
            other => other,
        };
        let solved = loop {
            match self.solve_step(h).map_err(at_start)? {
                Some(end) => break end,
                // The automatic weight fell short here (the chain turned to where
                // its slowest mode contracts less): ten times more, and again.
                None if self.given_penalty.is_none() && self.penalty < PENALTY_RANGE.1 => {
                    self.penalty = (10.0 * self.penalty).min(PENALTY_RANGE.1);
                    self.stats.nonlinear_failures += 1;
                }
                None => {
                    let hint = match self.given_penalty {
                        Some(_) => {
                            "; a larger penalty, or none for the automatic one, may converge"
                        }
                        None => "",
                    };
                    return Err(SolverError::NonlinearConvergence {
                        t,
                        detail: format!(
                            "ali3p: Newton did not converge in {NEWTON_MAX} iterations (step \
                             {h:e} s, penalty {:e}){hint}",
                            self.penalty
                        ),
                    });
                }
            }
        };
        let t_new = if last { t_limit } else { t + h };
        self.accept(h, t_new, solved).map_err(at_start)?;
        self.stats.steps += 1;
        Ok(t_new)
    }

    /// The multipliers that the projected accelerations `acc` call for at `(t, y)`:
    /// the least-squares solution of `sign Phi_q^T lambda = f_v(lambda = 0) - M a`.
    /// The Newton iteration's `lambda*` is the position problem's multiplier, a mean
    /// over the step, first order in `h` (on the conformance oscillator 1e-3 of the
    /// multiplier at h = 1e-4 s); these are the instantaneous ones.
    fn consistent_multipliers(
        &mut self,
        t: f64,
        y: &mut [f64],
        acc: &[f64],
    ) -> Result<(), SolverError> {
        let Blocks { n, m } = self.blocks;
        let mut free = y.to_vec();
        free[2 * n..].fill(0.0);
        let f = self.evaluate(t, &free)?;
        // `phi_q` is at these positions: the projections, which keep them, left it.
        let mut residual: Vec<f64> = (0..n).map(|i| f[n + i]).collect();
        for &(i, j, mij) in &self.mass_entries {
            residual[i] -= mij * acc[j];
        }
        let mut rhs = Mat::<f64>::zeros(m, 1);
        for &(r, j, v) in &self.phi_q {
            rhs[(r, 0)] += v * residual[j];
        }
        let by_column = &mut self.phi_q_columns;
        by_column.iter_mut().for_each(Vec::clear);
        for &(r, j, v) in &self.phi_q {
            by_column[j].push((r, v));
        }
        let gram = &mut self.multiplier_gram;
        gram.fill(0.0);
        for column in by_column.iter() {
            for &(r1, v1) in column {
                for &(r2, v2) in column {
                    gram[(r1, r2)] += v1 * v2;
                }
            }
        }
        // Sparse where `Phi_q Phi_q^T` is (a chain's constraints couple neighbours
        // only), on a pattern kept from step to step: the dense LU of the 24-body
        // cantilever's 180 x 180 matrix cost more than the rest of its step.
        let mut lu = NewtonLu::factor(gram.as_ref(), self.multiplier_lu.take());
        lu.solve(rhs.as_mut());
        self.multiplier_lu = Some(lu);
        for k in 0..m {
            y[2 * n + k] = self.multiplier_sign * rhs[(k, 0)];
        }
        check_finite(t, y)
    }

    /// Take the converged step's end `y` and its accelerations, projected.
    fn accept(
        &mut self,
        h: f64,
        t_new: f64,
        (mut y, mut acc): EndOfStep,
    ) -> Result<(), SolverError> {
        let n = self.blocks.n;
        self.project(t_new, &mut y, &mut acc, h)?;
        self.consistent_multipliers(t_new, &mut y, &acc)?;
        std::mem::swap(&mut self.prev, &mut self.now);
        let now = &mut self.now;
        now.t = t_new;
        now.yp.fill(0.0);
        now.yp[..n].copy_from_slice(&y[n..2 * n]);
        now.yp[n..2 * n].copy_from_slice(&acc);
        now.y = y;
        Ok(())
    }
}

impl<P: Problem> Stepper<P> for Ali3pStepper<P> {
    fn t(&self) -> f64 {
        self.now.t
    }
    fn y(&self) -> &[f64] {
        &self.now.y
    }
    fn yp(&self) -> &[f64] {
        &self.now.yp
    }

    fn step(&mut self, t_limit: f64) -> Result<f64, SolverError> {
        self.take_step(t_limit)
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

    /// Cubic Hermite in `q` (with `v`) and in `v` (with `a`), linear in `lambda`.
    fn interpolate(&self, t: f64, y: &mut [f64]) -> Result<(), SolverError> {
        let (p, c) = (&self.prev, &self.now);
        interpolate_index3((p.t, &p.y, &p.yp), (c.t, &c.y, &c.yp), self.blocks.n, t, y)
    }

    /// The accelerations and multipliers start again from the equations at the
    /// current state.
    fn restart(&mut self) -> Result<(), SolverError> {
        self.start()
    }

    fn set_state(&mut self, y: &[f64]) -> Result<(), SolverError> {
        replace_state(self.now.t, &mut self.now.y, y)?;
        self.restart()
    }

    fn reset(&mut self, t: f64, y: &[f64]) -> Result<(), SolverError> {
        check_time("t", t)?;
        self.now.t = t;
        self.set_state(y)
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
