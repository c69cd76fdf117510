//! `wingdyn check`: build the plan `wingdyn run` would build, stop before the first
//! step, and summarize it.
use wingdyn::case::{Plan, PlanKind, StructurePlan};

use super::Failure;

pub(crate) fn check(case_path: &str) -> Result<(), Failure> {
    let plan = super::run::plan(case_path, &Default::default())?;
    match &plan.kind {
        PlanKind::Prescribed(p) => {
            let s = &p.case.aero.surface;
            out!(
                "{}: valid aerodynamics-only case ({} x {} panels, {} steps of {} s)",
                plan.name,
                s.nc,
                s.ns,
                p.steps,
                p.dt
            );
        }
        PlanKind::Structure(s) | PlanKind::Coupled(s, _) => structure(&plan, s),
    }
    Ok(())
}

fn structure(plan: &Plan, s: &StructurePlan) {
    let (case, model) = (&s.case, &s.model);
    let mass: f64 = model.bodies.iter().map(|b| b.mass).sum();
    out!("{}: valid", plan.name);
    out!(
        "  bodies {}, joints {}, natural coordinates {}, constraints {}, degrees of freedom {}{}",
        model.bodies.len(),
        model.joints.len(),
        model.nq(),
        model.nc(),
        model.ndof(),
        if model.drives.is_empty() {
            String::new()
        } else {
            format!(
                " of the joints, {} driven coordinates (run with index-1, ggl or index-3)",
                model.drives.len()
            )
        }
    );
    out!(
        "  total mass {mass:.1} kg; formulation {}, backend {}, t_end {} s, output every {} s",
        case.solver.formulation.name(),
        case.solver.backend.name(),
        case.solver.t_end,
        case.solver.output_dt
    );
    if !case.motion.is_fixed() {
        out!("  root motion: {}", case.motion.describe());
    }
    for d in &model.drives {
        out!(
            "  drive {}: {} {}",
            d.name,
            ["x", "y", "z"][d.axis],
            d.signal.describe()
        );
    }
    for j in &model.joints {
        match j.stiffness[..] {
            [kb, kt] if case.wing.is_some() => out!(
                "  {}: bending k = {kb:.4e} N m/rad, torsion k = {kt:.4e} N m/rad",
                j.name
            ),
            _ => out!(
                "  {}: {} joint, stiffness {:?}, damping {:?}",
                j.name,
                j.kind.name(),
                j.stiffness,
                j.damping
            ),
        }
    }
    if let Some(ap) = plan.coupled_aero() {
        let (a, dt, steps) = (&ap.config, ap.dt, ap.steps);
        out!(
            "  coupled: UVLM {} x {} panels{}, {} wake, {} m/s, aero step {dt} s ({steps} steps), {:?} coupling{}, ground {}",
            a.surface.nc,
            a.surface.ns,
            if a.surface.symmetry { " (half, mirrored)" } else { "" },
            match a.wake {
                wingdyn::aero::WakeConfig::Free { .. } => "free",
                wingdyn::aero::WakeConfig::Prescribed { .. } => "prescribed",
            },
            a.flow.speed,
            case.coupling.scheme,
            if case.coupling.spin_up > 0 {
                format!(", {} spin-up steps", case.coupling.spin_up)
            } else {
                String::new()
            },
            a.ground
                .as_ref()
                .map_or_else(|| "none".to_string(), |g| format!("{} m below", g.height))
        );
        let ny = &ap.nyquist;
        if !ny.modes_above.is_empty() {
            let list: Vec<String> = ny.modes_above.iter().map(|f| format!("{f:.1}")).collect();
            out!(
                "  {} structural modes above the aero step's Nyquist frequency {:.1} Hz: {} Hz (the coupling guard watches them)",
                ny.modes_above.len(),
                ny.frequency,
                list.join(", ")
            );
        }
    }
}
