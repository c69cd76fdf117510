//! `wingdyn stability`: the linear aeroelastic stability of a coupled case over a
//! speed sweep, at one or more heights above the ground: a table (or JSON), an HDF5
//! file and the V-g / V-f plots.
use wingdyn::analysis::stability::{
    parse_densities, parse_heights, parse_speeds, sweep, ModelBuilder, Models, Place, Sweep,
    DEFAULT_WAKE_CHORDS,
};
use wingdyn::case::{Overrides, Plan};

use super::Failure;

/// What `wingdyn stability` was asked.
pub(crate) struct StabilityArgs {
    pub speed: Option<String>,
    pub modes: Option<usize>,
    pub density: Option<String>,
    pub wake_rows: Option<usize>,
    pub heights: Option<String>,
    pub json: bool,
    pub output: Option<String>,
    pub plot: Option<String>,
    pub force: bool,
    pub quiet: bool,
}

/// Default number of modes (fewer where the structure has fewer).
const DEFAULT_MODES: usize = 6;

/// The command-line overrides of a place.
fn overrides_of(place: Place) -> Overrides {
    match place {
        Place::AsWritten => Overrides::default(),
        Place::FreeAir => Overrides {
            free_air: true,
            ..Overrides::default()
        },
        Place::Height(h) => Overrides {
            height: Some(h),
            ..Overrides::default()
        },
    }
}

/// What to sweep: the flags, else the case's `[stability]` table, else defaults.
struct Wanted {
    places: Vec<Place>,
    densities: Option<Vec<f64>>,
    speeds: Option<Vec<f64>>,
    modes: Option<usize>,
    wake_rows: Option<usize>,
}

fn wanted(case_path: &str, args: &StabilityArgs) -> Result<Wanted, Failure> {
    let plan = super::run::plan(case_path, &Overrides::default())?;
    let table = plan
        .structure()
        .and_then(|s| s.case.stability.clone())
        .unwrap_or_default();
    Ok(Wanted {
        places: match &args.heights {
            Some(h) => parse_heights(h)?,
            None => table.places()?,
        },
        densities: match &args.density {
            Some(d) => Some(parse_densities(d)?),
            None => table.densities()?,
        },
        speeds: match &args.speed {
            Some(s) => Some(parse_speeds(s)?),
            None => table.speeds()?,
        },
        modes: args.modes.or(table.modes),
        wake_rows: args.wake_rows.or(table.wake_rows),
    })
}

/// A finished sweep with what produced it.
struct Done {
    /// The place, and the density where several are swept.
    label: String,
    plan_name: String,
    sweep: Sweep,
    models: Models,
    height: Option<f64>,
}

pub(crate) fn stability(case_path: &str, args: &StabilityArgs) -> Result<(), Failure> {
    if let Some(path) = &args.output {
        super::check_output(path, case_path, args.force)?;
    }
    let want = wanted(case_path, args)?;
    let mut done = Vec::new();
    let mut text = String::new();
    for &place in &want.places {
        let plan = super::run::plan(case_path, &overrides_of(place))?;
        text.clone_from(&plan.text);
        let densities = match &want.densities {
            Some(d) => d.iter().map(|v| Some(*v)).collect(),
            None => vec![None],
        };
        for density in densities {
            done.push(one_sweep(
                &plan,
                place,
                density,
                &want,
                args.quiet || args.json,
            )?);
        }
    }
    if args.json {
        out!("{}", json(&done));
    } else if !args.quiet {
        for d in &done {
            table(d);
        }
    }
    if let Some(path) = &args.output {
        write_file(path, args.force, &text, &done)?;
    }
    if let Some(path) = &args.plot {
        draw(path, &done)?;
    }
    Ok(())
}

fn one_sweep(
    plan: &Plan,
    place: Place,
    density: Option<f64>,
    want: &Wanted,
    quiet: bool,
) -> Result<Done, Failure> {
    let (Some(structure), Some(aero)) = (plan.structure(), plan.coupled_aero()) else {
        return Err("wingdyn stability needs a coupled case (a structure with [aero])".into());
    };
    let modes = want
        .modes
        .unwrap_or_else(|| DEFAULT_MODES.min(structure.model.ndof()));
    let builder = ModelBuilder::new(structure, aero, modes, want.wake_rows)?;
    let (u_case, rho_case) = builder.case_flow();
    let speeds = match &want.speeds {
        Some(s) => s.clone(),
        // Half to one and a half times the case's speed, in 20 steps.
        None => (0..=20).map(|k| u_case * (0.5 + 0.05 * k as f64)).collect(),
    };
    let density = density.unwrap_or(rho_case);
    let bar = progress(quiet, speeds.len(), &place.label());
    let tick = || {
        if let Some(b) = &bar {
            b.inc(1);
        }
    };
    let (result, models) = sweep(&builder, &speeds, density, &tick)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let height = aero.config.ground.as_ref().map(|g| g.height);
    let label = match want.densities {
        Some(_) => format!("{}, rho = {density} kg/m^3", place.label()),
        None => place.label(),
    };
    Ok(Done {
        label,
        plan_name: plan.name.clone(),
        sweep: result,
        models,
        height,
    })
}

fn progress(hidden: bool, n: usize, what: &str) -> Option<indicatif::ProgressBar> {
    if hidden {
        return None;
    }
    let b = indicatif::ProgressBar::with_draw_target(
        Some(n as u64),
        indicatif::ProgressDrawTarget::stderr(),
    );
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} linear models, {msg}")
    {
        b.set_style(style);
    }
    b.set_message(what.to_string());
    Some(b)
}

fn table(d: &Done) {
    let sw = &d.sweep;
    out!(
        "{} ({}): {} modes, {} wake rows, {} aero states, density {} kg/m^3; {}",
        d.plan_name,
        d.label.clone(),
        sw.structural_hz.len(),
        d.models.get(0).wake_rows,
        d.models.get(0).aero_states,
        sw.density,
        if sw.per_speed_reference {
            "reference: the static aeroelastic shape at each speed"
        } else {
            "reference: no steady air load (one model for every speed)"
        }
    );
    let mut head = format!("{:>10}", "U (m/s)");
    for (b, l) in sw.labels.iter().enumerate() {
        head.push_str(&format!(
            " | {:>7} {:>8}",
            format!("zeta{}", b + 1),
            format!("f{} Hz", b + 1)
        ));
        let _ = l;
    }
    out!("{head}");
    for p in &sw.points {
        let mut row = format!("{:>10.3}", p.speed);
        for r in &p.roots {
            let mark = if r.converged { ' ' } else { '?' };
            row.push_str(&format!(
                " | {:>7.4} {:>8.3}{mark}",
                r.damping_ratio(),
                r.frequency_hz()
            ));
        }
        out!("{row}");
    }
    if sw.crossings.is_empty() {
        out!(
            "no flutter or divergence between {} and {} m/s",
            sw.points[0].speed,
            sw.points[sw.points.len() - 1].speed
        );
    }
    for c in &sw.crossings {
        let which = sw.labels.get(c.branch).copied().unwrap_or("");
        let dir = if c.onset { "onset" } else { "end" };
        out!(
            "{} {dir}: branch {} ({which}) at {:.4} m/s, {:.4} Hz",
            c.kind.name(),
            c.branch + 1,
            c.speed,
            c.frequency_hz
        );
    }
}

fn json(done: &[Done]) -> serde_json::Value {
    let sweeps: Vec<serde_json::Value> = done
        .iter()
        .map(|d| {
            let sw = &d.sweep;
            let branches: Vec<serde_json::Value> = (0..sw.structural_hz.len())
                .map(|b| {
                    let col = |f: &dyn Fn(&wingdyn::analysis::stability::Root) -> f64| -> Vec<f64> {
                        sw.points.iter().map(|p| f(&p.roots[b])).collect()
                    };
                    serde_json::json!({
                        "mode": b + 1,
                        "label": sw.labels.get(b),
                        "structural_hz": sw.structural_hz[b],
                        "damping_ratio": col(&|r| r.damping_ratio()),
                        "frequency_hz": col(&|r| r.frequency_hz()),
                        "growth_rate": col(&|r| r.lambda.re),
                        "converged": sw.points.iter().map(|p| p.roots[b].converged).collect::<Vec<_>>(),
                    })
                })
                .collect();
            let crossings: Vec<serde_json::Value> = sw
                .crossings
                .iter()
                .map(|c| {
                    serde_json::json!({
                        "kind": c.kind.name(), "branch": c.branch + 1, "speed": c.speed,
                        "frequency_hz": c.frequency_hz, "onset": c.onset,
                    })
                })
                .collect();
            serde_json::json!({
                "place": d.label.clone(),
                "height": d.height,
                "density": sw.density,
                "wake_rows": d.models.get(0).wake_rows,
                "aero_states": d.models.get(0).aero_states,
                "speeds": sw.points.iter().map(|p| p.speed).collect::<Vec<_>>(),
                "branches": branches,
                "crossings": crossings,
            })
        })
        .collect();
    serde_json::json!({ "sweeps": sweeps, "default_wake_chords": DEFAULT_WAKE_CHORDS })
}

#[cfg(feature = "hdf5")]
fn write_file(path: &str, force: bool, text: &str, done: &[Done]) -> Result<(), Failure> {
    use wingdyn::io::stability_file::{write_stability, SweepOutput};
    let outs: Vec<SweepOutput> = done
        .iter()
        .map(|d| SweepOutput {
            label: d.label.clone(),
            height: d.height,
            sweep: &d.sweep,
            model: d.models.get(0),
        })
        .collect();
    wingdyn::io::partial::write_whole(std::path::Path::new(path), force, |written| {
        write_stability(written, text, &outs)
    })?;
    Ok(())
}

#[cfg(not(feature = "hdf5"))]
fn write_file(path: &str, _force: bool, _text: &str, _done: &[Done]) -> Result<(), Failure> {
    Err(format!("cannot write {path}: built without the hdf5 feature").into())
}

#[cfg(feature = "plot")]
fn draw(path: &str, done: &[Done]) -> Result<(), Failure> {
    let sweeps: Vec<(String, &Sweep)> = done.iter().map(|d| (d.label.clone(), &d.sweep)).collect();
    wingdyn::io::plot::plot_stability(std::path::Path::new(path), &sweeps)?;
    Ok(())
}

#[cfg(not(feature = "plot"))]
fn draw(path: &str, _done: &[Done]) -> Result<(), Failure> {
    Err(format!("cannot draw {path}: built without the plot feature").into())
}
