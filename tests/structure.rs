//! Validation of the natural-coordinate multibody model and its formulations.
use approx::assert_relative_eq;
use faer::Mat;
use nalgebra::{Matrix3, Rotation3, Vector3};
use wingdyn::formulation::modes::modes;
use wingdyn::formulation::{Index1, JointCoordinates, Structural};
use wingdyn::model::wing::{build_chain, uniform_cantilever};
use wingdyn::model::{Body, SlotKind};

/// Phi_q against central differences of Phi, and gamma against the directional
/// derivative of Phi_q q' along q' (gamma = -(Phi_q q')_q q' for the bilinear rows,
/// whose constraints do not depend on time). Differences of quadratics are exact up
/// to round-off, hence 1e-7.
#[test]
fn constraint_jacobian_and_velocity_terms_match_finite_differences() {
    let (model, _) = build_chain(&uniform_cantilever(4, 2.0, 1e4, 1e4, 3.0, 0.1)).unwrap();
    let (n, m) = (model.nq(), model.nc());
    let q: Vec<f64> = model
        .q_ref
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.05 * ((i * 7919 % 13) as f64 / 13.0 - 0.5))
        .collect();
    let qd: Vec<f64> = (0..n)
        .map(|i| (i * 104729 % 17) as f64 / 17.0 - 0.5)
        .collect();
    let mut jac = Mat::zeros(m, n);
    model.phi_q(&q, &mut jac);
    let h = 1e-6;
    let (mut p1, mut p2) = (vec![0.0; m], vec![0.0; m]);
    for j in 0..n {
        let mut qp = q.clone();
        qp[j] += h;
        model.phi(&qp, 0.0, &mut p1);
        qp[j] -= 2.0 * h;
        model.phi(&qp, 0.0, &mut p2);
        for r in 0..m {
            assert!(
                (jac[(r, j)] - (p1[r] - p2[r]) / (2.0 * h)).abs() < 1e-7,
                "Phi_q[{r},{j}]"
            );
        }
    }
    let mut gamma = vec![0.0; m];
    model.gamma(&q, &qd, 0.0, &mut gamma);
    let (mut ja, mut jb) = (Mat::zeros(m, n), Mat::zeros(m, n));
    let qa: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
    let qb: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
    model.phi_q(&qa, &mut ja);
    model.phi_q(&qb, &mut jb);
    let nb = model.bilinear.len();
    for r in 0..nb {
        let d: f64 = (0..n)
            .map(|j| (ja[(r, j)] - jb[(r, j)]) / (2.0 * h) * qd[j])
            .sum();
        assert!(
            (gamma[r] + d).abs() < 1e-7,
            "gamma[{r}] = {} vs {}",
            gamma[r],
            -d
        );
    }
}

/// Kinetic energy from the constant mass matrix, 1/2 q'^T M q', equals
/// 1/2 m v_G^2 + 1/2 w^T I_G w for rigid motions of bodies of random shape and
/// inertia (Garcia de Jalon & Bayo, ch. 5: M is exact for rigid motion), to
/// round-off amplified by the conditioning of the random generator matrix X0
/// (measured up to 6e-12 relative), hence 1e-9.
#[test]
fn mass_matrix_kinetic_energy_matches_rigid_body() {
    let mut seed = 12345u64;
    let mut rnd = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    for _ in 0..20 {
        let r0 = Vector3::new(rnd(), rnd(), rnd());
        let r1 = r0 + Vector3::new(1.0 + rnd(), rnd(), rnd());
        let u = Vector3::new(rnd(), 1.0, rnd()).normalize();
        let v = u.cross(&Vector3::new(rnd(), rnd(), 1.0)).normalize();
        let q: Vec<f64> = [r0, r1, u, v]
            .iter()
            .flat_map(|x| x.iter().copied())
            .collect();
        let kinds = [
            SlotKind::Point,
            SlotKind::Point,
            SlotKind::Vector,
            SlotKind::Vector,
        ];
        let mass = 2.0 + rnd();
        let rot = Rotation3::from_euler_angles(rnd(), rnd(), rnd());
        let ip = Matrix3::from_diagonal(&Vector3::new(1.0, 1.3, 1.8));
        let inertia = rot.matrix() * ip * rot.matrix().transpose();
        let cg = r0 + Vector3::new(rnd(), rnd(), rnd());
        let b = Body::new("b", 0, [1, 2, 3], &kinds, &q, mass, cg, inertia).unwrap();
        let w = Vector3::new(rnd(), rnd(), rnd()) * 3.0;
        let vo = Vector3::new(rnd(), rnd(), rnd()) * 2.0;
        let qd: Vec<f64> = [vo, vo + w.cross(&(r1 - r0)), w.cross(&u), w.cross(&v)]
            .iter()
            .flat_map(|x| x.iter().copied())
            .collect();
        let mut t_nat = 0.0;
        for i in 0..4 {
            for j in 0..4 {
                for k in 0..3 {
                    t_nat += 0.5 * qd[3 * i + k] * b.g[(i, j)] * qd[3 * j + k];
                }
            }
        }
        let vg = vo + w.cross(&(cg - r0));
        let t_ref = 0.5 * mass * vg.norm_squared() + 0.5 * w.dot(&(inertia * w));
        assert_relative_eq!(t_nat, t_ref, max_relative = 1e-9);
    }
}

const BL: [f64; 3] = [
    1.875_104_068_711_961,
    4.694_091_132_974_175,
    7.854_757_438_237_613,
];

/// Uniform cantilever chains against Euler-Bernoulli bending,
/// omega_n = (beta_n L)^2 sqrt(EI / (m L^4)) (references.md), and St Venant torsion,
/// omega_n = (2n - 1) pi / (2 L) sqrt(GJ / I_p). With the clamp spring 2 EI / h the
/// Hencky chain converges at second order: the observed order between N = 24 and
/// N = 48 must be 2 +/- 0.2 for every mode, and at N = 48 every error is below the
/// issue's 0.5 %.
#[test]
fn cantilever_chain_converges_to_beam_theory_at_second_order() {
    let (l, ei, gj, m, ip): (f64, f64, f64, f64, f64) = (10.0, 2.0e6, 1.0e6, 50.0, 4.0);
    let exact_b: Vec<f64> = BL
        .iter()
        .map(|b| b * b * (ei / (m * l.powi(4))).sqrt() / (2.0 * std::f64::consts::PI))
        .collect();
    let exact_t: Vec<f64> = (1..=2)
        .map(|n| {
            (2 * n - 1) as f64 * std::f64::consts::PI / (2.0 * l) * (gj / ip).sqrt()
                / (2.0 * std::f64::consts::PI)
        })
        .collect();
    let mut errs: Vec<Vec<f64>> = vec![];
    for n in [6usize, 12, 24, 48] {
        let (model, _) = build_chain(&uniform_cantilever(n, l, ei, gj, m, ip)).unwrap();
        let mut jc = JointCoordinates::new(model).unwrap();
        let md = modes(&mut jc, 10).unwrap();
        let bend: Vec<f64> = md
            .frequencies_hz
            .iter()
            .zip(&md.labels)
            .filter(|(_, l)| **l == "bending")
            .map(|(f, _)| *f)
            .collect();
        let tors: Vec<f64> = md
            .frequencies_hz
            .iter()
            .zip(&md.labels)
            .filter(|(_, l)| **l == "torsion")
            .map(|(f, _)| *f)
            .collect();
        let mut e = vec![];
        for i in 0..3 {
            e.push((bend[i] - exact_b[i]).abs() / exact_b[i]);
        }
        for i in 0..2 {
            e.push((tors[i] - exact_t[i]).abs() / exact_t[i]);
        }
        println!(
            "N = {n}: bending {:?} torsion {:?} rel errors {e:?}",
            &bend[..3],
            &tors[..2]
        );
        errs.push(e);
    }
    for (k, (e24, e48)) in errs[2].iter().zip(&errs[3]).enumerate() {
        let order = (e24 / e48).log2();
        assert!(
            (order - 2.0).abs() < 0.2,
            "mode {k}: observed order {order}"
        );
        assert!(*e48 < 5e-3, "mode {k}: error {e48} at N = 48");
    }
}

/// The joint-coordinate and the index-1 (projected) formulations integrate the same
/// motion: a cantilever released from rest at a bent configuration, 1 s with Dopri5 at
/// rtol 1e-10; tip positions agree to 1e-6 relative to the tip deflection.
#[test]
fn joint_coordinates_and_index1_agree() {
    use wingdyn::run::{run_problem as run, Record};
    use wingdyn_rk::Dopri5;
    let (model, slots) = build_chain(&uniform_cantilever(4, 4.0, 2.0e5, 1.0e5, 20.0, 1.0)).unwrap();
    let tip = *slots.points.last().unwrap();
    let d = model.ndof();
    let theta0: Vec<f64> = (0..d)
        .map(|i| if i % 2 == 0 { 0.05 } else { 0.02 })
        .collect();
    let zero = vec![0.0; d];
    let mut jc = JointCoordinates::new(model.clone()).unwrap();
    let k = jc.kinematics(&theta0, &zero, 0.0).clone();
    let y_jc = jc.state_from(0.0, &theta0, &zero, &k.q, &k.qd);
    let mut i1 = Index1::new(model, 0.0, 0.0, true);
    let y_i1 = i1.state_from(0.0, &theta0, &zero, &k.q, &k.qd);
    let t_out: Vec<f64> = (1..=20).map(|i| i as f64 * 0.05).collect();
    let m = Dopri5::new(1e-10, 1e-12);
    let mut a: Vec<Record> = vec![];
    let mut b: Vec<Record> = vec![];
    run(&m, jc, 0.0, &y_jc, &t_out, &mut a)
        .into_result()
        .unwrap();
    run(&m, i1, 0.0, &y_i1, &t_out, &mut b)
        .into_result()
        .unwrap();
    let deflection0 = (k.q[3 * tip + 2]).abs();
    for (ra, rb) in a.iter().zip(&b) {
        let dz = (ra.q[3 * tip + 2] - rb.q[3 * tip + 2]).abs();
        assert!(dz < 1e-6 * deflection0, "t = {}: {dz:e}", ra.t);
        assert!(rb.phi_norm < 1e-9, "index-1 drift {}", rb.phi_norm);
        assert!(
            ra.phi_norm < 1e-12,
            "joint coordinates cannot drift: {}",
            ra.phi_norm
        );
    }
    let e0 = a[0].energy.total();
    let e1 = a.last().unwrap().energy.total();
    assert!(
        ((e1 - e0) / e0).abs() < 1e-7,
        "energy drift {}",
        (e1 - e0) / e0
    );
}

/// Complete elliptic integral of the first kind by the arithmetic-geometric mean:
/// K(k) = pi / (2 AGM(1, sqrt(1 - k^2))) (Abramowitz & Stegun 17.6).
fn ellip_k(k: f64) -> f64 {
    let (mut a, mut b) = (1.0f64, (1.0 - k * k).sqrt());
    while (a - b).abs() > 1e-15 * a {
        let an = 0.5 * (a + b);
        b = (a * b).sqrt();
        a = an;
    }
    std::f64::consts::PI / (2.0 * a)
}

/// A rigid rod on a free universal joint under gravity (a compound pendulum) released
/// from rest at 60 degrees: its period is T = 4 sqrt(l_eq / g) K(sin(theta0 / 2)) with
/// l_eq = I_O / (m d) = 2 h / 3 for a uniform rod of length h (references.md; exact for
/// any amplitude). The period is taken from interpolated zero crossings over three
/// periods; at rtol 1e-10 every formulation reproduces it to 1e-9 relative (global
/// error of order rtol; measured 4e-15 to 3e-14), and keeps the energy and the
/// constraints to 1e-10 (measured: drift up to 2e-12, |Phi| up to 4e-13 with
/// Baumgarte stabilization alone).
#[test]
fn large_amplitude_pendulum_period_and_energy_per_formulation() {
    use wingdyn::run::{run_problem as run, Record};
    use wingdyn_rk::Dopri5;
    let g = 9.81;
    let h = 2.0;
    let mut spec = uniform_cantilever(1, h, 0.0, 0.0, 3.0, 0.01);
    spec.gravity = nalgebra::Vector3::new(0.0, g, 0.0); // hangs along +y
    let (model, _) = build_chain(&spec).unwrap();
    let theta0 = 60f64.to_radians();
    let l_eq = 2.0 * h / 3.0;
    let period = 4.0 * (l_eq / g).sqrt() * ellip_k((theta0 / 2.0).sin());
    let th = [theta0, 0.0];
    let zero = [0.0, 0.0];
    let t_out: Vec<f64> = (1..=4000).map(|i| i as f64 * 1e-3 * period).collect();
    let crossings = |recs: &[Record]| -> Vec<f64> {
        recs.windows(2)
            .filter(|w| w[0].angles[0] > 0.0 && w[1].angles[0] <= 0.0)
            .map(|w| {
                let (a, b) = (w[0].angles[0], w[1].angles[0]);
                w[0].t + (w[1].t - w[0].t) * a / (a - b)
            })
            .collect()
    };
    let m = Dopri5::new(1e-10, 1e-12);
    let mut jc = JointCoordinates::new(model.clone()).unwrap();
    let k = jc.kinematics(&th, &zero, 0.0).clone();
    let cases: Vec<(&str, Vec<Record>)> = vec![
        ("joint-coordinates", {
            let y0 = jc.state_from(0.0, &th, &zero, &k.q, &k.qd);
            let mut r = vec![];
            run(&m, jc, 0.0, &y0, &t_out, &mut r).into_result().unwrap();
            r
        }),
        ("index-1 projected", {
            let mut p = Index1::new(model.clone(), 0.0, 0.0, true);
            let y0 = p.state_from(0.0, &th, &zero, &k.q, &k.qd);
            let mut r = vec![];
            run(&m, p, 0.0, &y0, &t_out, &mut r).into_result().unwrap();
            r
        }),
        ("index-1 Baumgarte", {
            let mut p = Index1::new(model.clone(), 5.0, 5.0, false);
            let y0 = p.state_from(0.0, &th, &zero, &k.q, &k.qd);
            let mut r = vec![];
            run(&m, p, 0.0, &y0, &t_out, &mut r).into_result().unwrap();
            r
        }),
    ];
    for (name, recs) in &cases {
        let c = crossings(recs);
        assert!(c.len() >= 4, "{name}: {} crossings", c.len());
        let measured = (c[3] - c[0]) / 3.0;
        let err = (measured / period - 1.0).abs();
        println!("{name}: period {measured:.9} s vs {period:.9} s (rel. error {err:.2e})");
        assert!(err < 1e-9, "{name}: period error {err:e}");
        let e0 = recs[0].energy.total();
        let drift = recs
            .iter()
            .map(|r| ((r.energy.total() - e0) / e0).abs())
            .fold(0.0, f64::max);
        let viol = recs.iter().map(|r| r.phi_norm).fold(0.0, f64::max);
        println!("{name}: max energy drift {drift:.2e}, max |Phi| {viol:.2e}");
        assert!(drift < 1e-10, "{name}: energy drift {drift:e}");
        assert!(viol < 1e-10, "{name}: constraint violation {viol:e}");
    }
}

/// The seed's wing released from a static tip load: joint coordinates against the
/// index-1 formulation with projection over 2 s (the cross-formulation check),
/// both with Dopri5 at rtol 1e-10. Tip displacement agrees to 1e-6 relative to the
/// initial tip deflection at every output step.
#[test]
fn paper_wing_released_tip_load_joint_vs_index1() {
    use wingdyn::case::Case;
    use wingdyn::formulation::FormulationKind;
    use wingdyn::run::run_case;
    use wingdyn::run::Record;
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/cases/paper-wing.toml"
    ))
    .unwrap();
    let mut case = Case::from_toml(&text).unwrap();
    case.solver.t_end = 2.0;
    case.solver.output_dt = 0.02;
    case.solver.backend = wingdyn::case::BackendConfig::Dopri5 {
        rtol: 1e-10,
        atol: 1e-12,
    };
    let (_, slots) = case.model().unwrap();
    let tip = 3 * slots.points.last().unwrap() + 2;
    let mut a: Vec<Record> = vec![];
    run_case(&case, &mut a).unwrap();
    case.solver.formulation = FormulationKind::Index1 {
        alpha: 0.0,
        beta: 0.0,
        projection: true,
    };
    let mut b: Vec<Record> = vec![];
    run_case(&case, &mut b).unwrap();
    let z0 = case.wing.as_ref().unwrap().height;
    let defl = (a[0].q[tip] - z0).abs();
    assert!(defl > 0.01, "tip deflection {defl}");
    let worst = a
        .iter()
        .zip(&b)
        .map(|(ra, rb)| (ra.q[tip] - rb.q[tip]).abs() / defl)
        .fold(0.0, f64::max);
    println!("paper wing: initial tip deflection {defl:.4} m, max relative difference {worst:.2e}");
    assert!(worst < 1e-6, "joint vs index-1: {worst:e}");
}

/// Lattice nodes ride on the bodies: node velocities from the map and q' equal the
/// time derivative of node positions (central differences of the recursive
/// kinematics, error O(h^2) ~ 1e-9 here), and the generalized forces of node forces
/// do the same virtual work as the forces themselves (exact: C is linear).
#[test]
fn lattice_map_velocities_and_virtual_work() {
    use wingdyn::coupling::{LatticeMap, SurfaceBodies};
    let (model, _) = build_chain(&uniform_cantilever(3, 3.0, 1e5, 1e5, 10.0, 0.5)).unwrap();
    // Nodes on a chordwise x spanwise grid, including joint lines y = 1, 2.
    let mut nodes = vec![];
    for i in 0..3 {
        for j in 0..7 {
            nodes.push([-0.3 + 0.4 * i as f64, 0.5 * j as f64, 0.05]);
        }
    }
    let chain = SurfaceBodies::chain(vec![0, 1, 2], vec![0.0, 1.0, 2.0, 3.0], "stations").unwrap();
    let map = LatticeMap::new(&model, &chain, &nodes).unwrap();
    let mut jc = JointCoordinates::new(model.clone()).unwrap();
    let th = [0.1, -0.05, 0.2, 0.1, -0.1, 0.05];
    let thd = [0.3, 0.2, -0.1, 0.4, 0.2, -0.3];
    let k = jc.kinematics(&th, &thd, 0.0).clone();
    let n = nodes.len();
    let mut v = vec![[0.0; 3]; n];
    map.positions(&k.qd, &mut v);
    let h = 1e-5;
    let shift = |s: f64| -> Vec<f64> { th.iter().zip(&thd).map(|(a, b)| a + s * b).collect() };
    let (mut pp, mut pm) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
    let zero = [0.0; 6];
    let kp = jc.kinematics(&shift(h), &zero, 0.0).clone();
    map.positions(&kp.q, &mut pp);
    let km = jc.kinematics(&shift(-h), &zero, 0.0).clone();
    map.positions(&km.q, &mut pm);
    for a in 0..n {
        for c in 0..3 {
            let fd = (pp[a][c] - pm[a][c]) / (2.0 * h);
            assert!(
                (v[a][c] - fd).abs() < 1e-8,
                "node {a} comp {c}: {} vs {fd}",
                v[a][c]
            );
        }
    }
    let forces: Vec<[f64; 3]> = (0..n)
        .map(|a| [a as f64, 1.0 - a as f64 * 0.1, 2.0])
        .collect();
    let mut q_f = vec![0.0; model.nq()];
    map.add_forces(&forces, &mut q_f);
    let w_gen: f64 = q_f.iter().zip(&k.qd).map(|(a, b)| a * b).sum();
    let w_nodes: f64 = forces
        .iter()
        .zip(&v)
        .map(|(f, u)| f[0] * u[0] + f[1] * u[1] + f[2] * u[2])
        .sum();
    assert_relative_eq!(w_gen, w_nodes, max_relative = 1e-12);
}
