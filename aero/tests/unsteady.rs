//! Time-domain validation: impulsive start (Wagner), harmonic heave (Theodorsen), sharp-
//! edged gust (Kussner), free against prescribed wake, wake roll-up, and the solver's
//! work-saving paths.

mod common;

use common::{harmonic_fit, rect, steady};
use wingdyn_aero::theory::{kussner, theodorsen_heave, wagner};
use wingdyn_aero::{
    build_mesh, run_prescribed, GroundConfig, GustConfig, MotionConfig, SolverSettings,
    SummationConfig, SurfaceDims, UvlmSolver, WakeConfig,
};

const U: f64 = 10.0;

#[test]
fn impulsive_start_rises_to_the_steady_value() {
    // Reference: Kelvin's theorem / Wagner: after an impulsive start the lift grows
    // monotonically (after the added-mass spike of the first step) to the steady
    // vortex-lattice value. After 160 steps (40 chords) the starting vortex is 40 c away;
    // its effect on a wing of span 4 c is O((b/2L)^2) ~ 0.3 %, so 0.5 %.
    let cfg = {
        let mut c = rect(4.0, 4, 16, 5.0);
        c.time.steps = Some(160);
        c
    };
    let h = run_prescribed(&cfg).unwrap();
    let cl_ss = steady(&cfg).cl;
    assert!(
        h.cl[0] > cl_ss,
        "first step carries the impulsive added mass"
    );
    for n in 3..h.cl.len() {
        assert!(
            h.cl[n] >= h.cl[n - 1] - 1e-12,
            "CL not monotonic at step {n}"
        );
    }
    let last = *h.cl.last().unwrap();
    assert!(
        (last / cl_ss - 1.0).abs() < 5e-3,
        "CL {last} vs steady {cl_ss}"
    );
    // The rigid wing never moves: one influence matrix, all wake rows from the age cache.
    assert_eq!(h.stats.matrix_builds, 1);
    assert_eq!(h.stats.direct_rows, 0);
}

fn wagner_ratio(ar: f64, nc: usize, ns: usize, steps: usize) -> Vec<(f64, f64)> {
    let mut cfg = rect(ar, nc, ns, 1.0);
    cfg.time.steps = Some(steps);
    let h = run_prescribed(&cfg).unwrap();
    let l = steady(&cfg);
    let mid = ns / 2;
    h.time
        .iter()
        .zip(&h.strips)
        .map(|(t, st)| (2.0 * U * t, st[mid].cl / l.strips[mid].cl))
        .collect()
}

#[test]
fn impulsive_start_follows_wagner_in_the_two_dimensional_limit() {
    // Reference: Wagner's function, R.T. Jones' approximation (references.md). At A = 1000
    // the mid-span strip is 2-D; after the first chord of travel (s >= 2 semichords) the
    // lattice (nc = 16, the starting vortex resolved to 1/16 chord) stays within 3 % —
    // the discrete starting-vortex position (the first wake line at 1/4 of a step) gives
    // +2.5 % at s = 2, decaying to 0.1 % by s = 6.
    let mut worst: f64 = 0.0;
    for (s, r) in wagner_ratio(1000.0, 16, 8, 100) {
        if (2.0..=12.0).contains(&s) {
            let e = (r - wagner(s)).abs();
            worst = worst.max(e);
        }
    }
    eprintln!("Wagner, A = 1000: max |CL/CL_ss - phi| for 2 <= s <= 12 = {worst:.4}");
    assert!(worst < 0.03, "{worst}");
}

#[test]
fn finite_wing_lift_builds_up_faster_than_wagner() {
    // Reference: R.T. Jones (NACA Rep. 681, 1940): relative to its own (lower) steady lift,
    // a finite wing reaches steady lift sooner than the 2-D wing, because the trailing
    // vortices that set the 3-D steady value form with the wake. At A = 20 the mid-span
    // strip therefore lies above phi(s); the gap must shrink as the span grows (A = 100).
    let r20 = wagner_ratio(20.0, 8, 20, 48);
    let r100 = wagner_ratio(100.0, 8, 20, 48);
    let mut gap20: f64 = 0.0;
    let mut gap100: f64 = 0.0;
    for ((s, a), (_, b)) in r20.iter().zip(&r100) {
        if (2.0..=12.0).contains(s) {
            assert!(*a > wagner(*s), "A = 20 below Wagner at s = {s}");
            gap20 = gap20.max(a - wagner(*s));
            gap100 = gap100.max(b - wagner(*s));
        }
    }
    eprintln!(
        "Wagner gap (max CL/CL_ss - phi, 2 <= s <= 12): A = 20 {gap20:.4}, A = 100 {gap100:.4}"
    );
    assert!(gap100 < gap20);
}

fn heave_run(
    ar: f64,
    nc: usize,
    ns: usize,
    k: f64,
    ground: Option<f64>,
) -> ((f64, f64), (f64, f64)) {
    let mut cfg = rect(ar, nc, ns, 0.0);
    let h0 = 0.05;
    cfg.motion = MotionConfig::Harmonic {
        heave_amplitude: h0,
        pitch_amplitude_deg: 0.0,
        pitch_phase_deg: 0.0,
        omega: None,
        reduced_frequency: Some(k),
        pivot: None,
    };
    cfg.ground = ground.map(|height| GroundConfig { height });
    let omega = 2.0 * U * k; // c = 1 m
    let period = 2.0 * std::f64::consts::PI / omega;
    // Two periods, and at least 4 s (40 chords) so the impulsive-start transient (the
    // slow Wagner term e^(-0.0455 s)) has decayed below 1 % before the fitted period.
    cfg.time.t_end = Some((2.0 * period).max(4.0 + period));
    let h = run_prescribed(&cfg).unwrap();
    let nper = (period / h.dt).round() as usize;
    let strip: Vec<f64> = h.strips.iter().map(|s| s[ns / 2].cl).collect();
    (
        harmonic_fit(&h.time, &h.cl, omega, nper),
        harmonic_fit(&h.time, &strip, omega, nper),
    )
}

#[test]
fn harmonic_heave_tends_to_theodorsen() {
    // Reference: Theodorsen, CL = -2 pi C(k) h'/U - pi b h''/U^2 (references.md), with
    // C(k) from A&S 9.4 Bessel fits. At A = 1000 (2-D) the error comes from the time
    // discretization (dGamma/dt by second-order differences, wake panels U dt long): it
    // must fall when nc (and dt = c/(nc U)) is halved, and at nc = 8 stay below 5 % in
    // amplitude and 3 degrees in phase (measured: 0.6-3.8 %, 0.7-2.1 degrees).
    for k in [0.1, 0.3, 0.5] {
        let (ta, tp) = theodorsen_heave(0.05, 1.0, U, k);
        let (_, s4) = heave_run(1000.0, 4, 8, k, None);
        let (_, s8) = heave_run(1000.0, 8, 8, k, None);
        let e4 = (s4.0 / ta - 1.0).abs();
        let e8 = (s8.0 / ta - 1.0).abs();
        let p8 = (s8.1 - tp).to_degrees().abs();
        eprintln!(
            "Theodorsen k = {k}: amplitude error nc=4 {:.2} %, nc=8 {:.2} %; phase error nc=8 {p8:.2} deg",
            100.0 * e4,
            100.0 * e8
        );
        assert!(e8 < 0.05, "k = {k}: amplitude error {e8}");
        assert!(p8 < 3.0, "k = {k}: phase error {p8} deg");
        if k > 0.2 {
            assert!(e8 < e4, "k = {k}: no convergence ({e4} -> {e8})");
        }
    }
}

#[test]
fn aspect_ratio_four_lowers_and_ground_magnifies_the_heave_lift() {
    // References: the seed paper's figure 6 (AR 4 wing heaving far from and at h/c = 0.25
    // above the ground: the ground magnifies the amplitude) and lifting-line theory (a
    // finite wing's lift amplitude is below the 2-D Theodorsen value). Qualitative: strict
    // inequalities.
    for k in [0.1, 0.3, 0.5] {
        let (ta, _) = theodorsen_heave(0.05, 1.0, U, k);
        let (free, _) = heave_run(4.0, 4, 16, k, None);
        let (near, _) = heave_run(4.0, 4, 16, k, Some(0.25));
        eprintln!(
            "AR 4 heave k = {k}: CL amplitude free {:.4}, h/c 0.25 {:.4}, Theodorsen 2-D {ta:.4}",
            free.0, near.0
        );
        assert!(free.0 < ta, "k = {k}");
        assert!(near.0 > free.0, "k = {k}");
    }
}

#[test]
fn sharp_edged_gust_follows_kussner_in_the_two_dimensional_limit() {
    // Reference: Kussner's function, two-term approximation (references.md), s counted
    // from the gust front reaching the leading edge. The two-term fit itself is ~1-2 % off
    // the exact function, and while the front crosses the chord (s < 2) the lattice sees
    // it at discrete collocation points; from s = 3 on the mid-span strip of an A = 1000
    // wing stays within 3 % (absolute) of psi.
    let w0 = 0.1;
    let mut cfg = rect(1000.0, 16, 8, 0.0);
    cfg.gust = GustConfig::SharpEdged {
        amplitude: w0,
        x0: 0.0,
    };
    cfg.time.t_end = Some(0.65);
    let h = run_prescribed(&cfg).unwrap();
    // Steady reference: the same wing at alpha = atan(w0/U) (same normal wash).
    let l = steady(&rect(1000.0, 16, 8, (w0 / U).atan().to_degrees()));
    let mut worst: f64 = 0.0;
    for (t, st) in h.time.iter().zip(&h.strips) {
        let s = 2.0 * U * t;
        if (3.0..=12.0).contains(&s) {
            worst = worst.max((st[4].cl / l.strips[4].cl - kussner(s)).abs());
        }
    }
    eprintln!("Kussner, A = 1000: max |cl/cl_ss - psi| for 3 <= s <= 12 = {worst:.4}");
    assert!(worst < 0.03, "{worst}");
}

fn heave_cfg(k: f64, h0: f64, wake: WakeConfig, periods: f64) -> wingdyn_aero::AeroConfig {
    let mut cfg = rect(4.0, 4, 8, 0.0);
    cfg.motion = MotionConfig::Harmonic {
        heave_amplitude: h0,
        pitch_amplitude_deg: 0.0,
        pitch_phase_deg: 0.0,
        omega: None,
        reduced_frequency: Some(k),
        pivot: None,
    };
    cfg.wake = wake;
    cfg.time.t_end = Some(periods * 2.0 * std::f64::consts::PI / (2.0 * U * k));
    cfg
}

#[test]
fn free_and_prescribed_wakes_agree_for_small_amplitude() {
    // Reference: linear theory — for small motion the wake's self-induced deformation is
    // second order, so free and prescribed wakes give the same lift to O(amplitude).
    // h0 = 0.01 c: the difference must stay below 3 % of the lift amplitude, and not be
    // exactly zero (the free wake does move).
    let free = WakeConfig::default();
    let presc = WakeConfig::Prescribed {
        max_rows: None,
        shed_fraction: 0.25,
    };
    let a = run_prescribed(&heave_cfg(0.3, 0.01, free, 1.5)).unwrap();
    let b = run_prescribed(&heave_cfg(0.3, 0.01, presc, 1.5)).unwrap();
    let amp = b.cl.iter().skip(5).fold(0.0f64, |m, c| m.max(c.abs()));
    let diff =
        a.cl.iter()
            .zip(&b.cl)
            .skip(5)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    eprintln!(
        "free vs prescribed heave, h0 = 0.01c: max dCL / amplitude = {:.2e}",
        diff / amp
    );
    assert!(diff / amp < 0.03);
    assert!(diff > 0.0);
}

#[test]
fn free_wake_rolls_up_at_the_tips() {
    // Reference: roll-up of the trailing vortex sheet into tip vortices (Katz & Plotkin
    // sec. 13.12, free-wake examples; Betz): the free wake's tip lines wind inboard behind
    // a lifting wing while the prescribed wake stays at y = +-b/2. After 60 steps (15
    // chords) at alpha = 10 deg the tip nodes of rows 20.. lie on average more than 1 % of
    // the semi-span inboard (measured 10 %), a margin far above round-off.
    let mut cfg = rect(4.0, 4, 16, 10.0);
    cfg.wake = WakeConfig::default();
    cfg.time.steps = Some(60);
    let h = run_prescribed(&cfg).unwrap();
    let w = h.wake.last().unwrap();
    let nn = w.ns + 1;
    let mut inboard = 0.0;
    let mut count = 0.0;
    for line in 20..=w.rows {
        let left = w.nodes[line * nn];
        let right = w.nodes[line * nn + w.ns];
        inboard += (2.0 - right[1]) + (left[1] + 2.0);
        count += 2.0;
    }
    let mean = inboard / count;
    eprintln!("free-wake tip lines moved inboard by {mean:.4} m on average (semi-span 2 m)");
    assert!(mean > 0.02, "{mean}");
}

#[test]
fn far_wake_freezing_and_truncation() {
    // Freezing rows older than 20 steps changes the lift by < 1 % (the far wake's
    // deformation hardly affects the wing) but does change it (the option is active);
    // truncation keeps exactly max_rows rows. Reference: the solver's own definitions.
    let mut cfg = rect(4.0, 4, 8, 8.0);
    cfg.time.steps = Some(50);
    cfg.wake = WakeConfig::default();
    let full = run_prescribed(&cfg).unwrap();
    cfg.wake = WakeConfig::Free {
        max_rows: None,
        freeze_after: Some(20),
        shed_fraction: 0.25,
    };
    let frozen = run_prescribed(&cfg).unwrap();
    let a = full.cl.last().unwrap();
    let b = frozen.cl.last().unwrap();
    assert!((a / b - 1.0).abs() < 1e-2);
    assert!(a != b);
    cfg.wake = WakeConfig::Free {
        max_rows: Some(12),
        freeze_after: None,
        shed_fraction: 0.25,
    };
    let trunc = run_prescribed(&cfg).unwrap();
    assert_eq!(trunc.wake.last().unwrap().rows, 12);
}

#[test]
fn age_cache_equals_direct_evaluation() {
    // The age cache must reproduce the direct Biot-Savart sums to round-off (1e-10
    // relative): same physics, different summation order. Direct sums, not the
    // treecode's (whose direct fallback runs at its near field's 28 bits).
    let cfg = {
        let mut c = rect(4.0, 4, 8, 5.0);
        c.ground = Some(GroundConfig { height: 0.5 });
        c.summation = SummationConfig::Direct {};
        c
    };
    let mesh = build_mesh(&cfg).unwrap();
    let vel = vec![[0.0; 3]; mesh.nodes.len()];
    let mut s1 = UvlmSolver::from_config(&cfg).unwrap();
    let mut set = SolverSettings::from_config(&cfg).unwrap();
    set.age_cache = false;
    let mut s2 = UvlmSolver::new(set, vec![SurfaceDims { nc: 4, ns: 8 }]).unwrap();
    let dt = s1.dt();
    for n in 0..40 {
        let t = n as f64 * dt;
        let a = s1.step(t, &mesh.nodes, &vel).unwrap();
        let b = s2.step(t, &mesh.nodes, &vel).unwrap();
        assert!(
            (a.cl - b.cl).abs() <= 1e-10 * a.cl.abs(),
            "step {n}: {} vs {}",
            a.cl,
            b.cl
        );
        assert!((a.cdi - b.cdi).abs() <= 1e-10 * a.cdi.abs().max(1e-6));
    }
    assert!(s1.stats().cached_rows > 0 && s1.stats().direct_rows == 0);
    assert!(s2.stats().cached_rows == 0 && s2.stats().direct_rows > 0);
}

#[test]
fn node_forces_preserve_force_and_moment_and_strips_sum_to_totals() {
    // Exact identities of the load distribution (bilinear weights at the force point):
    // sum of node forces = total force, sum r x F over nodes = total moment; strips add up
    // to the totals. Tolerance: round-off relative to the totals.
    let mut cfg = heave_cfg(0.3, 0.05, WakeConfig::default(), 0.5);
    cfg.surface.incidence_deg = 4.0;
    cfg.surface.sweep_deg = 20.0;
    cfg.surface.dihedral_deg = 5.0;
    let mesh = build_mesh(&cfg).unwrap();
    let mut solver = UvlmSolver::from_config(&cfg).unwrap();
    let motion = wingdyn_aero::motion::RigidMotion::new(
        &cfg.motion,
        U,
        cfg.ref_chord(),
        wingdyn_aero::geometry::root_pitch_point(&cfg),
    );
    let r0 = solver.settings().moment_ref;
    let dt = solver.dt();
    for n in 0..12 {
        let t = n as f64 * dt;
        let (nodes, vel) = motion.apply(&mesh.nodes, t);
        let l = solver.step(t, &nodes, &vel).unwrap();
        let mut f = [0.0; 3];
        let mut m = [0.0; 3];
        for (p, q) in nodes.iter().zip(&l.node_forces) {
            let r = [p[0] - r0[0], p[1] - r0[1], p[2] - r0[2]];
            let c = [
                r[1] * q[2] - r[2] * q[1],
                r[2] * q[0] - r[0] * q[2],
                r[0] * q[1] - r[1] * q[0],
            ];
            for k in 0..3 {
                f[k] += q[k];
                m[k] += c[k];
            }
        }
        let scale = l.force.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for k in 0..3 {
            assert!((f[k] - l.force[k]).abs() < 1e-10 * scale);
            assert!((m[k] - l.moment[k]).abs() < 1e-10 * scale * 4.0);
        }
        let lift: f64 = l.strips.iter().map(|s| s.lift).sum();
        let drag: f64 = l.strips.iter().map(|s| s.induced_drag).sum();
        let pm: f64 = l.strips.iter().map(|s| s.pitching_moment).sum();
        assert!((lift - l.lift).abs() < 1e-10 * scale);
        assert!((drag - l.induced_drag).abs() < 1e-10 * scale);
        assert!((pm - l.pitching_moment).abs() < 1e-10 * scale * 4.0);
    }
}

#[test]
fn symmetry_plane_reproduces_the_full_span_wing() {
    // Reference: mirror symmetry — a half wing with an image across y = 0 is the full
    // wing (same lattice lines for uniform spacing), in ground effect and with a free
    // wake. Tolerance 1e-9 relative: only the summation order differs.
    let mut full = rect(4.0, 4, 16, 6.0);
    full.wake = WakeConfig::default();
    full.ground = Some(GroundConfig { height: 0.6 });
    full.time.steps = Some(25);
    let mut half = full.clone();
    half.surface.symmetry = true;
    half.surface.ns = 8;
    let a = run_prescribed(&full).unwrap();
    let b = run_prescribed(&half).unwrap();
    for n in 0..25 {
        assert!(
            (a.cl[n] / b.cl[n] - 1.0).abs() < 1e-9,
            "step {n}: {} vs {}",
            a.cl[n],
            b.cl[n]
        );
        assert!(
            (a.cdi[n] / b.cdi[n] - 1.0).abs() < 1e-7,
            "step {n}: {} vs {}",
            a.cdi[n],
            b.cdi[n]
        );
        assert!((a.cm[n] - b.cm[n]).abs() < 1e-9 * a.cm[n].abs().max(1e-3));
    }
}

#[test]
fn pitch_and_heave_tables_drive_the_lattice() {
    // A heave table equal to the harmonic heave at its samples gives the same lift to
    // within the interpolation error (positions O((omega dt_table)^2), rates from central
    // differences O((omega dt_table)^2 / 6): 200 samples per period give ~1e-4 of the
    // amplitudes; 1 % of the lift amplitude leaves room for the added-mass term, which
    // differentiates the rate once more), and a pitch table moves
    // the lattice (rebuilding the influence matrix every step).
    let k = 0.3;
    let omega = 2.0 * U * k;
    let harm = heave_cfg(
        k,
        0.05,
        WakeConfig::Prescribed {
            max_rows: None,
            shed_fraction: 0.25,
        },
        1.0,
    );
    let tend = harm.time.t_end.unwrap();
    let times: Vec<f64> = (0..=201).map(|i| i as f64 * tend / 200.0).collect();
    let mut table = harm.clone();
    table.motion = MotionConfig::Table {
        time: times.clone(),
        heave: times.iter().map(|t| 0.05 * (omega * t).sin()).collect(),
        pitch_deg: vec![],
        pivot: None,
    };
    let a = run_prescribed(&harm).unwrap();
    let b = run_prescribed(&table).unwrap();
    let amp = a.cl.iter().skip(5).fold(0.0f64, |m, c| m.max(c.abs()));
    let diff =
        a.cl.iter()
            .zip(&b.cl)
            .skip(5)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(diff / amp < 0.01, "{}", diff / amp);
    let mut pitch = harm.clone();
    pitch.motion = MotionConfig::Table {
        time: vec![0.0, tend],
        heave: vec![0.0, 0.0],
        pitch_deg: vec![0.0, 5.0],
        pivot: None,
    };
    let p = run_prescribed(&pitch).unwrap();
    assert_eq!(p.stats.matrix_builds, p.time.len());
    assert!(p.cl.last().unwrap() > &0.1);
}

#[test]
fn harmonic_pitch_tends_to_theodorsen() {
    // Reference: Theodorsen's pitching plate about the quarter chord (a = -1/2),
    // CL = pi b alpha'/U - pi a b^2 alpha''/U^2 + 2 pi C(k)(alpha + b (1/2 - a) alpha'/U)
    // (wingdyn_aero::theory::theodorsen_pitch). This exercises rotating lattices (node
    // velocities omega x r, rotating normals, matrix rebuilt every step). A = 1000, mid-span
    // strip, 1 deg amplitude, k = 0.3: the same discretization errors as heave, so the
    // same bounds — amplitude within 5 % and phase within 3 degrees at nc = 8.
    let k = 0.3;
    let alpha0 = 1.0f64.to_radians();
    let mut cfg = rect(1000.0, 8, 8, 0.0);
    cfg.motion = MotionConfig::Harmonic {
        heave_amplitude: 0.0,
        pitch_amplitude_deg: 1.0,
        pitch_phase_deg: 0.0,
        omega: None,
        reduced_frequency: Some(k),
        pivot: None,
    };
    let omega = 2.0 * U * k;
    let period = 2.0 * std::f64::consts::PI / omega;
    cfg.time.t_end = Some(4.0 + period);
    let h = run_prescribed(&cfg).unwrap();
    let nper = (period / h.dt).round() as usize;
    let strip: Vec<f64> = h.strips.iter().map(|s| s[4].cl).collect();
    let (amp, ph) = harmonic_fit(&h.time, &strip, omega, nper);
    let (ta, tp) = wingdyn_aero::theory::theodorsen_pitch(alpha0, k, -0.5);
    let ea = (amp / ta - 1.0).abs();
    let ep = (ph - tp).to_degrees().abs();
    eprintln!("Theodorsen pitch k = {k}: amplitude {amp:.5} vs {ta:.5} ({:.2} %), phase error {ep:.2} deg", 100.0 * ea);
    assert!(ea < 0.05, "{ea}");
    assert!(ep < 3.0, "{ep}");
}

/// The heaving surface of the trial-step tests: its mesh, its motion and two
/// solvers from the same configuration.
fn two_heaving_solvers() -> (
    wingdyn_aero::Mesh,
    wingdyn_aero::motion::RigidMotion,
    UvlmSolver,
    UvlmSolver,
) {
    let cfg = heave_cfg(0.3, 0.05, WakeConfig::default(), 0.5);
    let mesh = build_mesh(&cfg).unwrap();
    let motion = wingdyn_aero::motion::RigidMotion::new(
        &cfg.motion,
        U,
        cfg.ref_chord(),
        wingdyn_aero::geometry::root_pitch_point(&cfg),
    );
    let a = UvlmSolver::from_config(&cfg).unwrap();
    let b = UvlmSolver::from_config(&cfg).unwrap();
    (mesh, motion, a, b)
}

#[test]
fn trial_steps_do_not_advance_the_solver() {
    // A trial step returns the loads `step` would return and leaves the state alone:
    // trial, trial with other nodes, then the real step give the same loads as a solver
    // that only stepped (exact: same arithmetic).
    let (mesh, motion, mut a, mut b) = two_heaving_solvers();
    let dt = a.dt();
    for n in 0..10 {
        let t = n as f64 * dt;
        let (nodes, vel) = motion.apply(&mesh.nodes, t);
        let (other, _) = motion.apply(&mesh.nodes, t + 0.3 * dt);
        let trial = a.trial_step(t, &nodes, &vel).unwrap();
        a.trial_step(t, &other, &vel).unwrap();
        let la = a.step(t, &nodes, &vel).unwrap();
        let lb = b.step(t, &nodes, &vel).unwrap();
        assert_eq!(la.cl, lb.cl);
        assert_eq!(trial.cl, la.cl);
        assert_eq!(a.stats().steps, n + 1);
    }
}

#[test]
fn a_step_takes_over_the_trial_solve_of_the_same_lattice() {
    // The converged iterate of a strongly coupled step: `step` with the inputs of the
    // last trial reuses its solve instead of repeating it, and gives exactly the loads,
    // circulations and wake a solver that only stepped gives; with other inputs it
    // solves again.
    let (mesh, motion, mut a, mut b) = two_heaving_solvers();
    let dt = a.dt();
    for n in 0..10 {
        let t = n as f64 * dt;
        let (nodes, vel) = motion.apply(&mesh.nodes, t);
        let (other, _) = motion.apply(&mesh.nodes, t + 0.3 * dt);
        if n % 2 == 0 {
            a.trial_step(t, &nodes, &vel).unwrap();
        } else {
            // The last trial is of another lattice: no reuse.
            a.trial_step(t, &other, &vel).unwrap();
        }
        let la = a.step(t, &nodes, &vel).unwrap();
        let lb = b.step(t, &nodes, &vel).unwrap();
        assert_eq!(la, lb, "step {n}");
        assert_eq!(a.wake_snapshot(0), b.wake_snapshot(0), "step {n}");
    }
}

/// The kernel-evaluation counts (`SolverStats::kernel_evaluations`, written to
/// `/diagnostics/kernel_evaluations`) measure the direct sum's cost: with a free wake
/// every wake node is convected by every segment, so a step's count grows with the
/// square of the wake's rows (measured: step 40 costs 3.1 times step 20, the lattice's
/// own share being linear); with a prescribed wake the rows convect rigidly and the age
/// cache reuses their influence on the lattice, so a step costs the same at any wake
/// length (measured 1.00).
#[test]
fn kernel_evaluations_grow_as_the_direct_sum_does() {
    let per_step = |free: bool| -> Vec<u64> {
        let mut cfg = common::rect(4.0, 4, 8, 5.0);
        if free {
            cfg.wake = wingdyn_aero::WakeConfig::Free {
                max_rows: None,
                freeze_after: None,
                shed_fraction: 0.25,
            };
        }
        cfg.time.t_end = None;
        cfg.time.steps = Some(41);
        let h = wingdyn_aero::run_prescribed(&cfg).expect("run");
        let k = &h.kernel_evaluations;
        assert!(k.windows(2).all(|w| w[1] > w[0]), "counts grow every step");
        k.windows(2).map(|w| w[1] - w[0]).collect()
    };
    let free = per_step(true);
    let prescribed = per_step(false);
    let (rf, rp) = (
        free[39] as f64 / free[19] as f64,
        prescribed[39] as f64 / prescribed[19] as f64,
    );
    eprintln!("step 40 / step 20 evaluations: free wake {rf:.2}, prescribed {rp:.2}");
    assert!((2.8..4.2).contains(&rf), "free wake: {rf}");
    assert!((0.9..1.2).contains(&rp), "prescribed wake: {rp}");
}
