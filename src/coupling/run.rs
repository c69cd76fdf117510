//! The partitioned aeroelastic step loop (loose coupling): with the structure at
//! `t_n`, move the lattice to the bodies, solve the circulations, shed and convect the
//! wake, map the node forces to generalized forces, and advance the structure to
//! `t_n+1` with those loads held (the integrator stops exactly on every aero time and
//! restarts there, since its inputs jump).
use std::time::Instant;

use wingdyn_aero::{AeroError, UvlmSolver};
use wingdyn_solver::{Method, Stepper};

use super::LatticeMap;
use crate::formulation::Structural;
use crate::sim::{constraint_norms, AeroSample, Record, RunError, Sink, Summary};

/// A coupled run failed in the aerodynamics.
#[derive(Debug, thiserror::Error)]
#[error("aerodynamics failed at t = {t}: {source}")]
pub struct AeroFailure {
    /// Time reached.
    pub t: f64,
    /// Cause.
    #[source]
    pub source: AeroError,
}

/// Run a loosely coupled simulation: `t_out` must be multiples of the aero step.
#[allow(clippy::too_many_arguments)]
pub fn run_loose<P: Structural, M: Method>(
    method: &M,
    problem: P,
    y0: &[f64],
    aero: &mut UvlmSolver,
    map: &LatticeMap,
    t_end: f64,
    output_every: usize,
    sink: &mut dyn Sink,
) -> Result<Summary, RunError> {
    let start = Instant::now();
    let dt = aero.dt();
    let steps = (t_end / dt).round() as usize;
    if steps == 0 || (steps as f64 * dt - t_end).abs() > 1e-9 * t_end.max(dt) {
        return Err(RunError::Solver(wingdyn_solver::SolverError::invalid(
            "t_end",
            t_end,
            format!("a positive multiple of the aero step dt = {dt} s"),
        )));
    }
    let mut stepper = method.init(problem, 0.0, y0)?;
    let n = stepper.problem().model().nq();
    let nn = map.nodes.len();
    let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
    let (mut nodes, mut vel) = (vec![[0.0; 3]; nn], vec![[0.0; 3]; nn]);
    let mut q_aero = vec![0.0; n];
    let mut q_prev = vec![0.0; n];
    let mut work = 0.0;
    let mut dissipated = 0.0;
    let mut last_power: Option<(f64, f64)> = None;
    let mut records = 0;
    let aero_err = |t: f64, source: AeroError| RunError::Aero(AeroFailure { t, source });
    for k in 0..=steps {
        let t = if k == steps { t_end } else { k as f64 * dt };
        if k > 0 {
            stepper.advance_to(t)?;
        }
        let y = stepper.y().to_vec();
        let p = stepper.problem_mut();
        p.natural(t, &y, &mut q, &mut qd);
        if k > 0 {
            // Work of the loads held over the step: Q . (q_n+1 - q_n), exact.
            work += q_aero
                .iter()
                .zip(q.iter().zip(&q_prev))
                .map(|(f, (a, b))| f * (a - b))
                .sum::<f64>();
        }
        q_prev.copy_from_slice(&q);
        let model = p.model();
        let power = model.damping_power(&q, &qd);
        if let Some((tp, pp)) = last_power {
            dissipated += 0.5 * (power + pp) * (t - tp);
        }
        last_power = Some((t, power));
        map.positions(&q, &mut nodes);
        map.positions(&qd, &mut vel);
        let loads = aero.step(t, &nodes, &vel).map_err(|e| aero_err(t, e))?;
        if loads.node_forces.iter().flatten().any(|f| !f.is_finite()) {
            return Err(aero_err(
                t,
                AeroError::NonFinite {
                    field: "node_forces".into(),
                    time: t,
                },
            ));
        }
        q_aero.fill(0.0);
        map.add_forces(&loads.node_forces, &mut q_aero);
        if k % output_every == 0 || k == steps {
            let (phi_norm, phid_norm) = constraint_norms(model, t, &q, &qd);
            let r = Record {
                t,
                angles: model.joint_angles(&q),
                rates: model.joint_rates(&q, &qd),
                energy: model.energy(&q, &qd),
                q: q.clone(),
                qd: qd.clone(),
                phi_norm,
                phid_norm,
                dissipated,
                wall: start.elapsed().as_secs_f64(),
                aero: Some(AeroSample {
                    lift: loads.lift,
                    induced_drag: loads.induced_drag,
                    pitching_moment: loads.pitching_moment,
                    cl: loads.cl,
                    cdi: loads.cdi,
                    cm: loads.cm,
                    work,
                    wake_rings: (0..aero.dims().len())
                        .map(|s| aero.wake_rows(s) * aero.dims()[s].ns)
                        .sum(),
                }),
            };
            records += 1;
            sink.record(&r)
                .map_err(|message| RunError::Output { t, message })?;
        }
        if k < steps {
            let p = stepper.problem_mut();
            p.model_mut().external.copy_from_slice(&q_aero);
            stepper.restart()?;
        }
    }
    Ok(Summary {
        stats: stepper.stats(),
        wall: start.elapsed().as_secs_f64(),
        records,
    })
}
