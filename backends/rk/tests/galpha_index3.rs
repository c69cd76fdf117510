//! The index-3 methods, generalized-alpha (Arnold & Bruls 2007) and ALI3-P (Bayo &
//! Ledesma 1996), on the pendulum in natural (Cartesian) coordinates: one point of mass m on a massless rod of length l,
//! `y = [x, z, u, w, lambda]`, `m u' = -2 x lambda`, `m w' = -m g - 2 z lambda`,
//! `0 = x^2 + z^2 - l^2`. The reference is the angle's ODE `theta'' = -(g/l) sin
//! theta` by Dopri5 at rtol 1e-12 (1e-10 m on the positions, far below the errors
//! measured).
use wingdyn_rk::{Ali3p, Dopri5, GeneralizedAlpha};
use wingdyn_solver::{solve, Form, Method, Problem, ProblemError, Stepper};

const G: f64 = 9.81;
const L: f64 = 1.0;
const M: f64 = 2.0;
const THETA0: f64 = 1.0;

struct Pendulum {
    mass: wingdyn_solver::DenseMatrix,
}

impl Pendulum {
    fn new() -> Self {
        let d = [1.0, 1.0, M, M, 0.0];
        Self {
            mass: wingdyn_solver::DenseMatrix::from_fn(
                5,
                5,
                |i, j| if i == j { d[i] } else { 0.0 },
            ),
        }
    }

    /// At rest at `THETA0` from the hanging position, with the consistent multiplier
    /// (from the second derivative of the constraint at rest: lambda = -m g z / (2 l^2)).
    fn y0() -> Vec<f64> {
        let (x, z) = (L * THETA0.sin(), -L * THETA0.cos());
        vec![x, z, 0.0, 0.0, -M * G * z / (2.0 * L * L)]
    }

    fn energy(y: &[f64]) -> f64 {
        0.5 * M * (y[2] * y[2] + y[3] * y[3]) + M * G * y[1]
    }
}

impl Problem for Pendulum {
    fn dim(&self) -> usize {
        5
    }
    fn form(&self) -> Form {
        Form::Mass { index: 3 }
    }
    fn mass(&self) -> Option<&wingdyn_solver::DenseMatrix> {
        Some(&self.mass)
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        let (x, z, u, w, lam) = (y[0], y[1], y[2], y[3], y[4]);
        f[0] = u;
        f[1] = w;
        f[2] = -2.0 * x * lam;
        f[3] = -M * G - 2.0 * z * lam;
        f[4] = x * x + z * z - L * L;
        Ok(())
    }
    fn velocity_constraints(
        &mut self,
        _t: f64,
        y: &[f64],
        rates: &mut [f64],
        phi_q: &mut Vec<(usize, usize, f64)>,
    ) -> Result<bool, ProblemError> {
        rates[0] = 2.0 * (y[0] * y[2] + y[1] * y[3]);
        *phi_q = vec![(0, 0, 2.0 * y[0]), (0, 1, 2.0 * y[1])];
        Ok(true)
    }
    /// `Phi_q a - gamma = 2 (x a_x + z a_z) + 2 (u^2 + w^2)`.
    fn acceleration_constraints(
        &mut self,
        _t: f64,
        y: &[f64],
        acc: &[f64],
        out: &mut [f64],
    ) -> Result<bool, ProblemError> {
        out[0] = 2.0 * (y[0] * acc[0] + y[1] * acc[1]) + 2.0 * (y[2] * y[2] + y[3] * y[3]);
        Ok(true)
    }
}

/// The angle's ODE, for the reference.
struct Angle;
impl Problem for Angle {
    fn dim(&self) -> usize {
        2
    }
    fn form(&self) -> Form {
        Form::Explicit
    }
    fn rhs(&mut self, _t: f64, y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
        f[0] = y[1];
        f[1] = -(G / L) * y[0].sin();
        Ok(())
    }
}

/// Positions (x, z) of the reference at `times`.
fn reference(times: &[f64]) -> Vec<[f64; 2]> {
    let sol = solve(
        &Dopri5::new(1e-12, 1e-14),
        Angle,
        0.0,
        &[THETA0, 0.0],
        times,
        false,
    )
    .expect("reference");
    sol.y
        .iter()
        .map(|y| [L * y[0].sin(), -L * y[0].cos()])
        .collect()
}

fn fitted_order(h: &[f64], err: &[f64]) -> f64 {
    let x: Vec<f64> = h.iter().map(|v| v.ln()).collect();
    let y: Vec<f64> = err.iter().map(|v| v.ln()).collect();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

/// Position error at t = 2 s (about 1.0 periods) for each step.
fn position_errors(rho: f64, hs: &[f64]) -> Vec<f64> {
    let t_end = 2.0;
    let exact = reference(&[t_end])[0];
    hs.iter()
        .map(|&h| {
            let mut s = GeneralizedAlpha::new(h, rho)
                .init(Pendulum::new(), 0.0, &Pendulum::y0())
                .expect("init");
            s.advance_to(t_end).expect("advance");
            let y = s.y();
            (y[0] - exact[0]).abs().max((y[1] - exact[1]).abs())
        })
        .collect()
}

/// Arnold & Bruls (2007, theorem 1) prove second order for the positions of the
/// index-3 scheme whatever rho_inf, given the second-order condition gamma = 1/2 +
/// alpha_f - alpha_m (Chung & Hulbert's coefficients satisfy it). The issue asks for
/// a fitted slope within 0.1 of 2 on a pendulum (measured 2.000, 2.001, 2.009).
#[test]
fn positions_converge_at_second_order() {
    let hs = [0.01, 0.005, 0.0025, 0.00125];
    for rho in [0.95, 0.8, 0.5] {
        let errs = position_errors(rho, &hs);
        let p = fitted_order(&hs, &errs);
        println!("rho_inf {rho}: errors {errs:?}, slope {p:.3}");
        assert!(
            (p - 2.0).abs() < 0.1,
            "rho_inf {rho}: slope {p}, errors {errs:?}"
        );
    }
}

/// At the least damping the index-3 form allows (rho_inf = 0.95: the accelerations'
/// and multipliers' errors are multiplied by -rho_inf per step, so at 1 they never
/// decay; measured at 1 and 0.99, the multiplier grows to 200 x its physical value and
/// Newton fails at 7.9 s and 19.1 s) the energy error on the undamped pendulum stays
/// bounded, oscillating with the motion, instead of drifting. Over 200 s (about 100
/// periods) at h = 5 ms the largest error after 100 s is no larger than 1.5 x the
/// largest in the first 40 s, and below 2e-4 of the energy in play (m g l (1 - cos
/// theta0) = 9.0 J; measured 8.5e-5 in both). The position constraint holds at
/// every step to Newton's tolerance; the velocity constraint, which index-3 does not
/// enforce, drifts by O(h^2) and stays bounded too.
#[test]
fn energy_and_drift_stay_bounded_at_low_damping() {
    let h = 0.005;
    let mut s = GeneralizedAlpha::new(h, 0.95)
        .init(Pendulum::new(), 0.0, &Pendulum::y0())
        .expect("init");
    let e0 = Pendulum::energy(&Pendulum::y0());
    let scale = M * G * L * (1.0 - THETA0.cos());
    let (mut early, mut late, mut position, mut velocity) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    for k in 1..=40_000 {
        s.advance_to(k as f64 * h).expect("advance");
        let y = s.y();
        let de = (Pendulum::energy(y) - e0).abs() / scale;
        if k as f64 * h <= 40.0 {
            early = early.max(de);
        } else if k as f64 * h >= 100.0 {
            late = late.max(de);
        }
        position = position.max((y[0] * y[0] + y[1] * y[1] - L * L).abs());
        velocity = velocity.max((2.0 * (y[0] * y[2] + y[1] * y[3])).abs());
    }
    println!(
        "energy error / scale: first 40 s {early:.2e}, last 100 s {late:.2e}; \
         drift |Phi| {position:.1e} m^2, |Phi_q v| {velocity:.1e} m^2/s"
    );
    assert!(late <= 1.5 * early, "{late} against {early}");
    assert!(late < 2e-4, "{late}");
    assert!(position < 1e-8, "{position}");
    assert!(velocity < 1e-3, "{velocity}");
}

/// The velocity drift falls with the step as h^2 (Arnold & Bruls 2007: the index-3
/// scheme's velocities are second order but not on the velocity constraint's
/// manifold): halving h divides the largest |Phi_q v| over 2 s by more than 3
/// (measured 4.0: 8.9e-4 and 2.2e-4 m^2/s).
#[test]
fn velocity_drift_falls_with_the_step() {
    let drift = |h: f64| {
        let mut s = GeneralizedAlpha::new(h, 0.5)
            .init(Pendulum::new(), 0.0, &Pendulum::y0())
            .expect("init");
        let mut d = 0.0_f64;
        let n = (2.0 / h).round() as usize;
        for k in 1..=n {
            s.advance_to(k as f64 * h).expect("advance");
            let y = s.y();
            d = d.max((2.0 * (y[0] * y[2] + y[1] * y[3])).abs());
        }
        d
    };
    let (d1, d2) = (drift(0.01), drift(0.005));
    println!("velocity drift: {d1:.2e} at 10 ms, {d2:.2e} at 5 ms");
    assert!(d1 / d2 > 3.0, "{d1} / {d2}");
}

/// The pendulum over `t_end` at the step `h`, with or without the velocity
/// projection: the largest |Phi| and |Phi_q v| at the step ends, the position error
/// at `t_end` against the angle ODE, and the largest energy error / m g l (1 - cos
/// theta0).
fn projected_run(h: f64, rho: f64, project: bool, t_end: f64) -> [f64; 4] {
    projected_run_split(h, rho, project, t_end, t_end).0
}

/// [`projected_run`], with the largest energy error before `t_split` and after it.
fn projected_run_split(
    h: f64,
    rho: f64,
    project: bool,
    t_end: f64,
    t_split: f64,
) -> ([f64; 4], f64, f64) {
    let mut s = GeneralizedAlpha::new(h, rho)
        .with_velocity_projection(project)
        .init(Pendulum::new(), 0.0, &Pendulum::y0())
        .expect("init");
    let e0 = Pendulum::energy(&Pendulum::y0());
    let scale = M * G * L * (1.0 - THETA0.cos());
    let (mut position, mut velocity) = (0.0_f64, 0.0_f64);
    let (mut before, mut after) = (0.0_f64, 0.0_f64);
    let n = (t_end / h).round() as usize;
    for k in 1..=n {
        s.advance_to(k as f64 * h).expect("advance");
        let y = s.y();
        position = position.max((y[0] * y[0] + y[1] * y[1] - L * L).abs());
        velocity = velocity.max((2.0 * (y[0] * y[2] + y[1] * y[3])).abs());
        let de = (Pendulum::energy(y) - e0).abs() / scale;
        if k as f64 * h <= t_split {
            before = before.max(de);
        } else {
            after = after.max(de);
        }
    }
    let exact = reference(&[t_end])[0];
    let y = s.y();
    let error = (y[0] - exact[0]).abs().max((y[1] - exact[1]).abs());
    (
        [position, velocity, error, before.max(after)],
        before,
        after,
    )
}

/// With the velocity projection the velocity constraint holds at every step to
/// round-off (bound 1e-9 m^2/s; measured 4e-16 to 1.6e-15, against 8.9e-4 m^2/s
/// without at 10 ms), the position constraint
/// as before, and the method stays second order on the positions (Arnold & Bruls'
/// order is that of the positions; the projection moves the velocities by their
/// O(h^2) drift): the fitted slope within 0.1 of 2, as the issue asks of the method.
#[test]
fn velocity_projection_holds_the_velocity_constraint_at_second_order() {
    let hs = [0.01, 0.005, 0.0025, 0.00125];
    let runs: Vec<[f64; 4]> = hs
        .iter()
        .map(|&h| projected_run(h, 0.5, true, 2.0))
        .collect();
    let plain = projected_run(0.01, 0.5, false, 2.0);
    for (h, r) in hs.iter().zip(&runs) {
        println!(
            "h {h}: |Phi| {:.1e}, |Phi_q v| {:.1e}, error {:.2e} (without: |Phi_q v| {:.1e}, error {:.2e} at 10 ms)",
            r[0], r[1], r[2], plain[1], plain[2]
        );
        assert!(r[0] < 1e-8, "h {h}: |Phi| {}", r[0]);
        assert!(r[1] < 1e-9, "h {h}: |Phi_q v| {}", r[1]);
    }
    let errs: Vec<f64> = runs.iter().map(|r| r[2]).collect();
    let p = fitted_order(&hs, &errs);
    println!("slope with the projection {p:.3}");
    assert!((p - 2.0).abs() < 0.1, "slope {p}, errors {errs:?}");
    assert!(
        plain[1] > 1e-5,
        "the drift without projection: {}",
        plain[1]
    );
}

/// The projected method on the undamped pendulum at its least damping (rho_inf
/// 0.95, 5 ms, 200 s, as in the test without projection above). Each projection
/// takes out the kinetic energy of the velocity it removes, `c^T (Phi_q M^-1
/// Phi_q^T)^-1 c / 2` for a violation `c`, so the energy falls slowly instead of
/// oscillating about its start: measured 1.2e-4 of the energy in play in the first
/// 40 s and 2.6e-4 by 200 s (without projection 8.5e-5, bounded). The bound, 5e-4,
/// is twice that; a projection whose `Phi_q` is kept from an old Jacobian moves the
/// velocity along the constraints too and gave 7.1e-3, and one kept while it
/// contracts, with no bound on how far `Phi_q` moved, created 1e-3 J. The energy at
/// the end is below the start's (the projection never creates energy), and both
/// constraints hold.
#[test]
fn velocity_projection_takes_energy_out_slowly_and_never_creates_it() {
    let ([position, velocity, _, energy], early, late) =
        projected_run_split(0.005, 0.95, true, 200.0, 40.0);
    println!(
        "200 s: |Phi| {position:.1e}, |Phi_q v| {velocity:.1e}, energy error first 40 s \
         {early:.2e}, after {late:.2e}"
    );
    assert!(energy < 5e-4, "{energy}");
    assert!(position < 1e-8 && velocity < 1e-9, "{position} {velocity}");
    let mut s = GeneralizedAlpha::new(0.005, 0.95)
        .with_velocity_projection(true)
        .init(Pendulum::new(), 0.0, &Pendulum::y0())
        .expect("init");
    s.advance_to(200.0).expect("advance");
    let change = Pendulum::energy(s.y()) - Pendulum::energy(&Pendulum::y0());
    assert!(change < 0.0, "energy created: {change} J");
}

/// An explicit ODE has no constraints to project onto: the option is refused
/// there, naming it.
#[test]
fn velocity_projection_on_an_ode_is_refused() {
    let err = GeneralizedAlpha::new(0.01, 0.5)
        .with_velocity_projection(true)
        .init(Angle, 0.0, &[THETA0, 0.0])
        .err()
        .expect("refused");
    assert!(err.to_string().contains("project_velocities"), "{err}");
}

/// Dense output between steps: cubic Hermite in the positions, whose error at the
/// midpoints of 10 ms steps stays within 3 x the error at the step ends (both
/// O(h^2) against the reference; measured 5.28e-4 at both).
#[test]
fn interpolation_between_steps_is_as_accurate_as_the_steps() {
    let h = 0.01;
    let mut s = GeneralizedAlpha::new(h, 0.5)
        .init(Pendulum::new(), 0.0, &Pendulum::y0())
        .expect("init");
    let n = 100;
    let mids: Vec<f64> = (0..n).map(|k| (k as f64 + 0.5) * h).collect();
    let ends: Vec<f64> = (1..=n).map(|k| k as f64 * h).collect();
    let (rm, re) = (reference(&mids), reference(&ends));
    let (mut at_mid, mut at_end) = (0.0_f64, 0.0_f64);
    let mut y = vec![0.0; 5];
    for k in 0..n {
        s.step(ends[n - 1]).expect("step");
        s.interpolate(mids[k], &mut y).expect("interpolate");
        at_mid = at_mid.max((y[0] - rm[k][0]).abs().max((y[1] - rm[k][1]).abs()));
        let e = s.y();
        at_end = at_end.max((e[0] - re[k][0]).abs().max((e[1] - re[k][1]).abs()));
    }
    println!("position error: midpoints {at_mid:.2e}, step ends {at_end:.2e}");
    assert!(at_mid <= 3.0 * at_end, "{at_mid} against {at_end}");
}

/// rho_inf above the index-3 form's limit is refused, naming it.
#[test]
fn undamped_index_3_is_refused() {
    let err = GeneralizedAlpha::new(0.01, 1.0)
        .init(Pendulum::new(), 0.0, &Pendulum::y0())
        .err()
        .expect("refused");
    assert!(err.to_string().contains("rho_inf"), "{err}");
}

/// A DAE that is not in second-order form is refused with the reason.
#[test]
fn other_index_3_forms_are_refused() {
    struct Scrambled(wingdyn_solver::DenseMatrix);
    impl Problem for Scrambled {
        fn dim(&self) -> usize {
            3
        }
        fn form(&self) -> Form {
            Form::Mass { index: 3 }
        }
        fn mass(&self) -> Option<&wingdyn_solver::DenseMatrix> {
            Some(&self.0)
        }
        fn rhs(&mut self, _t: f64, _y: &[f64], f: &mut [f64]) -> Result<(), ProblemError> {
            f.fill(0.0);
            Ok(())
        }
    }
    let mass =
        wingdyn_solver::DenseMatrix::from_fn(3, 3, |i, j| if i == j && i < 2 { 2.0 } else { 0.0 });
    let err = GeneralizedAlpha::new(0.01, 0.5)
        .init(Scrambled(mass), 0.0, &[0.0; 3])
        .err()
        .expect("refused");
    let text = err.to_string();
    assert!(text.contains("diag(I, M, 0)"), "{text}");
}

/// Position error at t = 2 s and the steps taken by the adaptive step at `rtol`
/// (atol = rtol / 100), first step `first` or guessed.
fn adaptive_run(rtol: f64, first: Option<f64>) -> (f64, wingdyn_solver::Stats) {
    let t_end = 2.0;
    let exact = reference(&[t_end])[0];
    let m = GeneralizedAlpha::adaptive(rtol, rtol * 1e-2, 0.8);
    let m = first.map_or(m, |h| m.with_first_step(h));
    let mut s = m.init(Pendulum::new(), 0.0, &Pendulum::y0()).expect("init");
    s.advance_to(t_end).expect("advance");
    let y = s.y();
    let err = (y[0] - exact[0]).abs().max((y[1] - exact[1]).abs());
    (err, s.stats())
}

/// With the step chosen from the local error (C h^3 q''' per step, at most rtol |q|
/// plus atol), the step goes as rtol^(1/3) and a second-order method's global error
/// as h^2, that is as rtol^(2/3). On the Cartesian pendulum (with its constraint)
/// from rtol 1e-4 to 1e-7, the fitted slopes of the error and of the number of steps
/// against rtol are within 0.1 of 2/3 and -1/3 (measured 0.669 and -0.332).
#[test]
fn adaptive_error_follows_the_tolerance() {
    let rtols = [1e-4, 1e-5, 1e-6, 1e-7];
    let (mut errs, mut steps) = (vec![], vec![]);
    for &rtol in &rtols {
        let (err, st) = adaptive_run(rtol, None);
        println!(
            "rtol {rtol:e}: error {err:.3e}, {} steps, {} rejected, {} Jacobians",
            st.steps, st.rejected_steps, st.jacobian_evals
        );
        errs.push(err);
        steps.push(st.steps as f64);
    }
    let (pe, ps) = (fitted_order(&rtols, &errs), fitted_order(&rtols, &steps));
    println!("slopes: error {pe:.3}, steps {ps:.3}");
    assert!((pe - 2.0 / 3.0).abs() < 0.1, "error slope {pe}: {errs:?}");
    assert!((ps + 1.0 / 3.0).abs() < 0.1, "steps slope {ps}: {steps:?}");
}

/// A first step far too large (0.5 s, a quarter of the swing) is rejected and cut
/// until its error passes, and the run ends as accurate as from the guessed start:
/// within 2 x its error at rtol 1e-6 (measured 1.313e-4 against 1.298e-4).
#[test]
fn a_first_step_too_large_is_rejected_and_recovered() {
    let (guessed, gs) = adaptive_run(1e-6, None);
    let (large, ls) = adaptive_run(1e-6, Some(0.5));
    println!(
        "guessed first step: error {guessed:.3e} ({} steps, {} rejected); 0.5 s: error \
         {large:.3e} ({} steps, {} rejected)",
        gs.steps, gs.rejected_steps, ls.steps, ls.rejected_steps
    );
    assert!(
        ls.rejected_steps > gs.rejected_steps,
        "{ls:?} against {gs:?}"
    );
    assert!(large <= 2.0 * guessed, "{large} against {guessed}");
}

/// The pendulum by ALI3-P at the step `h` over `t_end`: the largest |Phi|,
/// |Phi_q v| and |Phi_q a - gamma| at the step ends (`gamma = -2 (u^2 + w^2)`), and
/// the position error at `t_end` against the angle ODE.
fn ali3p_run(h: f64, t_end: f64) -> [f64; 4] {
    let mut s = Ali3p::new(h)
        .init(Pendulum::new(), 0.0, &Pendulum::y0())
        .expect("init");
    let (mut position, mut velocity, mut acceleration) = (0.0_f64, 0.0_f64, 0.0_f64);
    let n = (t_end / h).round() as usize;
    for k in 1..=n {
        s.advance_to(k as f64 * h).expect("advance");
        let (y, yp) = (s.y(), s.yp());
        position = position.max((y[0] * y[0] + y[1] * y[1] - L * L).abs());
        velocity = velocity.max((2.0 * (y[0] * y[2] + y[1] * y[3])).abs());
        let rate = 2.0 * (y[0] * yp[2] + y[1] * yp[3]) + 2.0 * (y[2] * y[2] + y[3] * y[3]);
        acceleration = acceleration.max(rate.abs());
    }
    let exact = reference(&[t_end])[0];
    let y = s.y();
    let error = (y[0] - exact[0]).abs().max((y[1] - exact[1]).abs());
    [position, velocity, acceleration, error]
}

/// ALI3-P is the trapezoidal rule on the positions (Bayo & Ledesma 1996): second
/// order, the fitted slope within 0.1 of 2 as asked of generalized-alpha. Its
/// projections hold all three levels of the constraint at every step: positions to
/// Newton's tolerance (1e-9 relative on q, so |Phi| = |x^2 + z^2 - l^2| up to about
/// 2e-9 m^2; bound 5e-9, measured up to 7.5e-10), velocities and
/// accelerations to round-off (bounds 1e-13 m^2/s and 1e-12 m^2/s^2, the latter
/// against accelerations of 10 m/s^2; measured 8.9e-16 and 7.1e-15 with the
/// projections' conjugate gradients, 1.3e-13 and 2.6e-11 with five fixed-point
/// solves).
#[test]
fn ali3p_is_second_order_with_every_constraint_level_held() {
    let hs = [0.01, 0.005, 0.0025, 0.00125];
    let runs: Vec<[f64; 4]> = hs.iter().map(|&h| ali3p_run(h, 2.0)).collect();
    for (h, r) in hs.iter().zip(&runs) {
        println!(
            "ali3p h {h}: |Phi| {:.1e}, |Phi'| {:.1e}, |Phi''| {:.1e}, error {:.2e}",
            r[0], r[1], r[2], r[3]
        );
        assert!(r[0] < 5e-9, "h {h}: |Phi| {}", r[0]);
        assert!(r[1] < 1e-13, "h {h}: |Phi'| {}", r[1]);
        assert!(r[2] < 1e-12, "h {h}: |Phi''| {}", r[2]);
    }
    let errs: Vec<f64> = runs.iter().map(|r| r[3]).collect();
    let p = fitted_order(&hs, &errs);
    println!("ali3p slope {p:.3}");
    assert!((p - 2.0).abs() < 0.1, "slope {p}, errors {errs:?}");
}

fn sci(v: &[f64]) -> Vec<String> {
    v.iter().map(|x| format!("{x:.2e}")).collect()
}

/// The energy of the undamped pendulum by ALI3-P over 200 s at the step `h`: the
/// largest energy error / m g l (1 - cos theta0) in each tenth of the run.
fn ali3p_energy_by_tenth(h: f64) -> Vec<f64> {
    let mut s = Ali3p::new(h)
        .init(Pendulum::new(), 0.0, &Pendulum::y0())
        .expect("init");
    let e0 = Pendulum::energy(&Pendulum::y0());
    let scale = M * G * L * (1.0 - THETA0.cos());
    let n = (200.0 / h).round() as usize;
    let mut tenths = vec![0.0f64; 10];
    for k in 1..=n {
        s.advance_to(k as f64 * h).expect("advance");
        let de = ((Pendulum::energy(s.y()) - e0) / scale).abs();
        let tenth = &mut tenths[(k - 1) * 10 / n];
        *tenth = tenth.max(de);
    }
    tenths
}

/// The trapezoidal rule alone keeps a linear system's energy; ALI3-P's projections
/// onto the velocity and acceleration constraints, made in the metric of the Newton
/// matrix rather than the mass matrix, take a little energy out at every step
/// (Cuadrado et al. 2000 describe the method as slightly dissipative). The loss must
/// be a consistent one: a steady drift (the error in the last tenth of a 200 s run
/// minus the first, over 180 s) that falls as h^3, the order of the velocity
/// violation each projection removes (measured 1.38e-3, 1.67e-4, 2.13e-5 at 10, 5
/// and 2.5 ms; fitted slope 3.01, bound within 0.3 of 3), and small at 5 ms (under
/// 3e-4 of the energy in play over 200 s; measured 2.4e-4). A first-order defect in
/// a projection would give a slope near 1 or 2.
#[test]
fn ali3p_loses_energy_only_at_third_order_in_the_step() {
    let hs = [0.01, 0.005, 0.0025];
    let drift: Vec<f64> = hs
        .iter()
        .map(|&h| {
            let tenths = ali3p_energy_by_tenth(h);
            println!("ali3p h {h}: energy error by tenth {:?}", sci(&tenths));
            tenths[9] - tenths[0]
        })
        .collect();
    let p = fitted_order(&hs, &drift);
    println!("ali3p energy drift {:?}, slope {p:.3}", sci(&drift));
    assert!((p - 3.0).abs() < 0.3, "slope {p}, drift {drift:?}");
    assert!(ali3p_energy_by_tenth(0.005)[9] < 3e-4);
}

/// ALI3-P takes the index-3 form only; an explicit ODE is refused with the reason.
#[test]
fn ali3p_on_an_ode_is_refused() {
    let err = Ali3p::new(0.01)
        .init(Angle, 0.0, &[THETA0, 0.0])
        .err()
        .expect("refused");
    assert!(err.to_string().contains("index-3"), "{err}");
}

/// `reset` on the pendulum from a state whose constraint gradient differs from the
/// one the run had reached (the pendulum has swung through 0.7 s) must start again
/// from the equations at the new positions: the run then repeats a fresh one to
/// round-off (bound 1e-12 m; a start with the old `Phi_q` gives wrong accelerations
/// and multipliers and departs at once).
#[test]
fn ali3p_reset_repeats_a_fresh_run() {
    let fresh = {
        let mut s = Ali3p::new(0.005)
            .init(Pendulum::new(), 0.0, &Pendulum::y0())
            .expect("init");
        s.advance_to(1.0).expect("advance");
        s.y().to_vec()
    };
    let mut s = Ali3p::new(0.005)
        .init(Pendulum::new(), 0.0, &Pendulum::y0())
        .expect("init");
    s.advance_to(0.7).expect("advance");
    s.reset(0.0, &Pendulum::y0()).expect("reset");
    s.advance_to(1.0).expect("advance");
    let gap = (s.y()[0] - fresh[0]).abs().max((s.y()[1] - fresh[1]).abs());
    println!("ali3p reset: {gap:.1e} m from a fresh run");
    assert!(gap < 1e-12, "{gap:e}");
}
