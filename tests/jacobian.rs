//! The analytic Jacobians `df/dy` of the GGL and index-3 DAEs and of the index-1 ODE
//! (with Baumgarte terms) against central finite
//! differences of the whole right-hand side `f(t, y)`, on the paper wing (universal
//! joints with springs; dampers added here), the double pendulum (revolute joints;
//! springs, dampers and a joint torque added here) and the slider (prismatic joint,
//! point-to-point spring-damper, step force; a rail spring-damper added here).
//!
//! The states are generic: `q` is the reference configuration deflected by a few
//! percent (off the constraint manifold, which the Jacobian does not need), with
//! nonzero velocities and multipliers. Tolerance: 1e-6 of each column's largest
//! entry (so that the small damping columns are held to their own scale), after
//! subtracting the round-off floor `10 eps |f_i| / h` of the difference itself. In
//! `v`, `lambda`, `mu` the right-hand side is affine (joint rates, spring rates and
//! `Phi_q v` are linear in `v`) or, for index-1, quadratic (`gamma`) then linear
//! through the solve, so a central unit step is exact up to round-off. In `q`, a
//! central difference with step `h = 1e-5 max(1, |y_j|)` has truncation error
//! `h^2 |f'''| / 6`, with the joint-angle and spring terms smooth on the scale of the
//! slot coordinates (0.1 .. 1 m) about 1e-9 of the scale. Measured: 2e-9 or less; a
//! wrong or missing term is O(1) of its entries.
use wingdyn::case::Case;
use wingdyn::formulation::{Ggl, Index1, Index3};
use wingdyn::model::{Load, LoadTarget, Model, TimeFn};
use wingdyn::solver::{DenseMatrix, Problem};

fn model(name: &str) -> Model {
    let path = format!("{}/cases/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path).expect("case file");
    let case = Case::from_toml(&text).expect("case");
    case.model().expect("model").0
}

/// A deterministic pseudo-random sequence in (-1, 1).
fn noise(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
        .collect()
}

/// State `[q, v, multipliers...]` with `extra` multiplier blocks of size `nc`.
fn state(model: &Model, extra: usize) -> Vec<f64> {
    let (n, m) = (model.nq(), model.nc());
    let dq = noise(1, n);
    let q: Vec<f64> = model
        .q_ref
        .iter()
        .zip(&dq)
        .map(|(x, d)| x + 0.03 * d)
        .collect();
    let v = noise(2, n);
    let mut y = q;
    y.extend(v);
    for k in 0..extra {
        y.extend(noise(3 + k as u64, m).iter().map(|x| 10.0 * x));
    }
    y
}

/// Largest difference between the analytic and the central-difference Jacobian,
/// column by column relative to the column's largest analytic entry (so that the
/// small damping columns are checked on their own scale, not on the stiffness's),
/// and the largest entry overall.
fn compare<P: Problem>(p: &mut P, nq: usize, t: f64, y: &[f64]) -> (f64, f64) {
    let n = p.dim();
    let mut jac = DenseMatrix::zeros(n, n);
    p.rhs_jacobian(t, y, &mut jac).expect("jacobian");
    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
    let mut yy = y.to_vec();
    let mut worst: f64 = 0.0;
    let mut overall: f64 = 0.0;
    for j in 0..n {
        // f is affine in v, lambda and mu: a unit step is exact there and keeps the
        // round-off eps |f| / h small next to the small damping entries.
        let h = if j < nq {
            1e-5 * y[j].abs().max(1.0)
        } else {
            1.0
        };
        yy[j] = y[j] + h;
        p.rhs(t, &yy, &mut fp).expect("rhs");
        yy[j] = y[j] - h;
        p.rhs(t, &yy, &mut fm).expect("rhs");
        yy[j] = y[j];
        let (mut scale, mut err): (f64, f64) = (0.0, 0.0);
        for i in 0..n {
            scale = scale.max(jac[(i, j)].abs());
        }
        for i in 0..n {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            // Less the round-off floor of the difference itself, 10 eps |f_i| / h:
            // the stiff joint springs of the paper wing make |f_i| ~ 5e7 in rows
            // whose entries in some columns are O(1).
            let floor = 10.0 * f64::EPSILON * fp[i].abs().max(fm[i].abs()) / h;
            err = err.max((fd - jac[(i, j)]).abs() - floor);
        }
        overall = overall.max(scale);
        if scale > 0.0 {
            worst = worst.max(err / scale);
        } else {
            assert!(
                err < 1e-9,
                "column {j}: zero analytically, {err:.2e} by differences"
            );
        }
    }
    (worst, overall)
}

/// `index1`: also check the index-1 form (off the slider, whose augmented matrix is
/// singular at these states: its right-hand side itself fails there).
fn check(name: &str, model: &Model, t: f64, index1: bool) {
    let mut i3 = Index3::new(model.clone());
    let y3 = state(model, 1);
    let (e3, s3) = compare(&mut i3, model.nq(), t, &y3);
    let mut g = Ggl::new(model.clone());
    let yg = state(model, 2);
    let (eg, sg) = compare(&mut g, model.nq(), t, &yg);
    // Index-1 with Baumgarte terms, which add their own derivatives.
    let (e1, s1) = if index1 {
        let mut i1 = Index1::new(model.clone(), 5.0, 10.0, false);
        compare(&mut i1, model.nq(), t, &state(model, 0))
    } else {
        (0.0, 0.0)
    };
    println!(
        "{name}: index-3 rel err {e3:.2e} (scale {s3:.2e}), GGL {eg:.2e} (scale {sg:.2e}), \
         index-1 {e1:.2e} (scale {s1:.2e})"
    );
    assert!(e1 < 1e-6, "{name}: index-1 Jacobian off by {e1:.2e}");
    assert!(e3 < 1e-6, "{name}: index-3 Jacobian off by {e3:.2e}");
    assert!(eg < 1e-6, "{name}: GGL Jacobian off by {eg:.2e}");
}

#[test]
fn paper_wing() {
    let mut m = model("paper-wing.toml");
    let mut any = false;
    for (i, j) in m.joints.iter_mut().enumerate() {
        for (a, c) in j.damping.iter_mut().enumerate() {
            *c = 0.01 * (1 + i + a) as f64;
            any = true;
        }
        for r in j.rest.iter_mut() {
            *r = 0.05;
        }
    }
    assert!(any, "the paper wing has joint coordinates");
    check("paper wing", &m, 0.3, true);
    // Dampers only: the terms tau Hess(theta) and -c grad (Hess(theta) q')^T are
    // then not hidden behind the much larger stiffness terms.
    for j in m.joints.iter_mut() {
        j.stiffness.fill(0.0);
    }
    check("paper wing, dampers only", &m, 0.3, true);
}

#[test]
fn double_pendulum() {
    let mut m = model("double-pendulum.toml");
    for (i, j) in m.joints.iter_mut().enumerate() {
        j.stiffness[0] = 3.0 + i as f64;
        j.damping[0] = 0.2;
        j.rest[0] = 0.1;
    }
    m.loads.push(Load {
        name: "torque".into(),
        target: LoadTarget::JointTorque {
            joint: 1,
            dof: 0,
            torque: 2.0,
        },
        time: TimeFn::Sine {
            amplitude: 1.0,
            frequency: 1.0,
            phase: 0.3,
        },
    });
    check("double pendulum", &m, 0.2, true);
}

#[test]
fn slider_spring() {
    let mut m = model("slider-spring.toml");
    assert!(!m.springs.is_empty(), "the slider has a point spring");
    for j in m.joints.iter_mut() {
        j.stiffness[0] = 50.0;
        j.damping[0] = 0.3;
        j.rest[0] = 0.02;
    }
    // After the step force has switched on.
    check("slider", &m, 1.0, false);
}

/// Springs, dampers and a joint torque on the three Cardan angles of a spherical
/// joint (the conical pendulum, tilted): the Hessians of `atan2(-(a . b), c . d)` and
/// `asin(a . b)`.
#[test]
fn spherical_joint_springs() {
    let mut m = model("spherical-pendulum.toml");
    for j in m.joints.iter_mut() {
        j.stiffness.copy_from_slice(&[30.0, 20.0, 10.0]);
        j.damping.copy_from_slice(&[0.3, 0.2, 0.1]);
        j.rest.copy_from_slice(&[0.05, -0.1, 0.2]);
    }
    m.loads.push(Load {
        name: "twist".into(),
        target: LoadTarget::JointTorque {
            joint: 0,
            dof: 1,
            torque: 1.5,
        },
        time: TimeFn::Constant { value: 1.0 },
    });
    check("spherical springs", &m, 0.2, true);
}

/// A driven point (cases/driven-cart-pendulum.toml): the drive row is linear in `q`
/// with a time-dependent right-hand side, so it adds constant `Phi_q` entries and
/// nothing to the Hessian terms; springs and dampers on both joints added here.
#[test]
fn driven_point() {
    let mut m = model("driven-cart-pendulum.toml");
    assert_eq!(m.drives.len(), 1, "the cart is driven");
    for j in m.joints.iter_mut() {
        j.stiffness[0] = 40.0;
        j.damping[0] = 0.5;
        j.rest[0] = 0.1;
    }
    check("driven cart", &m, 0.4, true);
}
