//! `wingdyn stability`: the linear aeroelastic stability of a coupled case over a
//! speed sweep, at one or more heights above the ground: a table (or JSON), an HDF5
//! file and the V-g / V-f plots.
use wingdyn::analysis::stability::{
    parse_speeds, sweep, ModelBuilder, Models, Sweep, DEFAULT_WAKE_CHORDS,
};
use wingdyn::case::{Overrides, Plan};

use super::Failure;

/// What `wingdyn stability` was asked.
pub(crate) struct StabilityArgs {
    pub speed: Option<String>,
    pub modes: Option<usize>,
    pub density: Option<f64>,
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

/// One sweep's place: free air, the case as written, or a height above the ground.
#[derive(Clone, Copy)]
enum Place {
    AsWritten,
    FreeAir,
    Height(f64),
}

impl Place {
    fn label(self) -> String {
        match self {
            Place::AsWritten => "as written".into(),
            Place::FreeAir => "free air".into(),
            Place::Height(h) => format!("h = {h} m"),
        }
    }
    fn overrides(self) -> Overrides {
        match self {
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
}

fn places(spec: &Option<String>) -> Result<Vec<Place>, Failure> {
    let Some(spec) = spec else {
        return Ok(vec![Place::AsWritten]);
    };
    spec.split(',')
        .map(|s| match s.trim() {
            "free" => Ok(Place::FreeAir),
            v => match v.parse::<f64>() {
                Ok(h) if h.is_finite() && h > 0.0 => Ok(Place::Height(h)),
                _ => Err(Failure::from(format!(
                    "invalid --height = {v}: allowed heights > 0 m or \"free\", comma-separated"
                ))),
            },
        })
        .collect()
}

/// A finished sweep with what produced it.
struct Done {
    place: Place,
    plan_name: String,
    sweep: Sweep,
    models: Models,
    height: Option<f64>,
}

pub(crate) fn stability(case_path: &str, args: &StabilityArgs) -> Result<(), Failure> {
    if let Some(path) = &args.output {
        super::check_output(path, case_path, args.force)?;
    }
    let mut done = Vec::new();
    let mut text = String::new();
    for place in places(&args.heights)? {
        let plan = super::run::plan(case_path, &place.overrides())?;
        text.clone_from(&plan.text);
        done.push(one_sweep(&plan, place, args)?);
    }
    if args.json {
        out!("{}", json(&done));
    } else if !args.quiet {
        for d in &done {
            table(d);
        }
    }
    if let Some(path) = &args.output {
        write_file(path, &text, &done)?;
    }
    if let Some(path) = &args.plot {
        draw(path, &done)?;
    }
    Ok(())
}

fn one_sweep(plan: &Plan, place: Place, args: &StabilityArgs) -> Result<Done, Failure> {
    let (Some(structure), Some(aero)) = (plan.structure(), plan.coupled_aero()) else {
        return Err("wingdyn stability needs a coupled case (a structure with [aero])".into());
    };
    let modes = args
        .modes
        .unwrap_or_else(|| DEFAULT_MODES.min(structure.model.ndof()));
    let builder = ModelBuilder::new(structure, aero, modes, args.wake_rows)?;
    let (u_case, rho_case) = builder.case_flow();
    let speeds = match &args.speed {
        Some(s) => parse_speeds(s)?,
        // Half to one and a half times the case's speed, in 20 steps.
        None => (0..=20).map(|k| u_case * (0.5 + 0.05 * k as f64)).collect(),
    };
    let density = args.density.unwrap_or(rho_case);
    let bar = progress(args.quiet || args.json, speeds.len(), &place.label());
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
    Ok(Done {
        place,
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
        d.place.label(),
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
                "place": d.place.label(),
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
fn write_file(path: &str, text: &str, done: &[Done]) -> Result<(), Failure> {
    use wingdyn::io::stability_file::{write_stability, SweepOutput};
    let outs: Vec<SweepOutput> = done
        .iter()
        .map(|d| SweepOutput {
            label: d.place.label(),
            height: d.height,
            sweep: &d.sweep,
            model: d.models.get(0),
        })
        .collect();
    write_stability(path, text, &outs)
        .map_err(|e| Failure::from(format!("cannot write {path}: {e}")))
}

#[cfg(not(feature = "hdf5"))]
fn write_file(path: &str, _text: &str, _done: &[Done]) -> Result<(), Failure> {
    Err(format!("cannot write {path}: built without the hdf5 feature").into())
}

#[cfg(feature = "plot")]
fn draw(path: &str, done: &[Done]) -> Result<(), Failure> {
    let sweeps: Vec<(String, &Sweep)> = done.iter().map(|d| (d.place.label(), &d.sweep)).collect();
    wingdyn::io::plot::plot_stability(std::path::Path::new(path), &sweeps)?;
    Ok(())
}

#[cfg(not(feature = "plot"))]
fn draw(path: &str, _done: &[Done]) -> Result<(), Failure> {
    Err(format!("cannot draw {path}: built without the plot feature").into())
}
