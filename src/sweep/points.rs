//! A sweep point's case: the base case with the point's values set at their dotted
//! paths, the quantities that follow a parameter recomputed, validated by the plan
//! `wingdyn run` builds, and written out whole (every default explicit) so that the
//! point's file runs by itself.
use toml::{Table, Value};

use super::spec::{show, Parameter, SweepConfig};
use super::SweepError;
use crate::case::{CaseFile, Overrides, Plan};

/// Set through the rule of the matching `wingdyn run` flag, not as a bare value:
/// the aero step and the output schedule follow the speed (`--speed`), the ground
/// follows a `[wing]` case's height (`--height`).
const SPEED: &str = "aero.flow.speed";
const HEIGHT: &str = "wing.height";
/// `free` here removes the ground plane (`--free-air`).
const GROUND: &str = "aero.ground.height";

/// One point of a sweep, ready to run.
#[derive(Debug, Clone)]
pub struct PointCase {
    /// `path = value, ...`: the point's values.
    pub label: String,
    /// The whole case text of the point.
    pub text: String,
    /// Its planned end time (s).
    pub t_end: f64,
}

/// Build and validate the case of one point: `values[i]` for `params[i]`.
pub fn point_case(
    base: &Table,
    params: &[Parameter],
    values: &[Value],
    config: &SweepConfig,
    base_name: &str,
) -> Result<PointCase, SweepError> {
    let label = params
        .iter()
        .zip(values)
        .map(|(p, v)| format!("{} = {}", p.path, show(v)))
        .collect::<Vec<_>>()
        .join(", ");
    let mut table = base.clone();
    table.remove("sweep");
    let mut overrides = Overrides::default();
    let mut created = Vec::new();
    for (p, v) in params.iter().zip(values) {
        match (p.path.as_str(), v) {
            (SPEED, v) => overrides.speed = Some(number(&p.path, v)?),
            (HEIGHT, v) => overrides.height = Some(number(&p.path, v)?),
            (GROUND, Value::String(s)) if s == "free" => overrides.free_air = true,
            _ => {
                if set_path(&mut table, &p.path, v)? {
                    created.push(p.path.clone());
                }
            }
        }
    }
    let text = toml::to_string(&table).map_err(|e| SweepError::parameter(&label, e, "TOML"))?;
    let explain = |e: crate::case::CaseError| match created.first() {
        Some(path) => SweepError::parameter(
            path,
            format!("names no field the case has; set, it reads: {e}"),
            "the dotted path of a field the case's schema takes (docs/cases.md)",
        ),
        None => SweepError::Point {
            label: label.clone(),
            message: e.to_string(),
        },
    };
    let mut file = CaseFile::parse(&text).map_err(explain)?;
    let point_err = |e: crate::case::CaseError| SweepError::Point {
        label: label.clone(),
        message: e.to_string(),
    };
    overrides.apply(&mut file).map_err(point_err)?;
    set_name(&mut file, base_name, &label);
    if let Some(settle) = config.settle_after_gust {
        follow_gust(&mut file, settle).map_err(|m| SweepError::Point {
            label: label.clone(),
            message: m,
        })?;
    }
    let text = whole_text(&file, &label).map_err(point_err)?;
    let plan = Plan::build(CaseFile::parse(&text).map_err(point_err)?, &text, base_name)
        .map_err(point_err)?;
    Ok(PointCase {
        label,
        t_end: plan.t_end(),
        text,
    })
}

fn number(path: &str, v: &Value) -> Result<f64, SweepError> {
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .ok_or_else(|| SweepError::parameter(path, show(v), "a number"))
}

/// Set `value` at the dotted `path` of `table` (array elements by index: `system.
/// bodies.0.mass`). A value replacing one of another type is refused (an integer
/// where a float was is taken as that float). Returns whether the path was new.
fn set_path(table: &mut Table, path: &str, value: &Value) -> Result<bool, SweepError> {
    let segments: Vec<&str> = path.split('.').collect();
    let Some((last, inner)) = segments.split_last() else {
        return Err(SweepError::parameter(
            path,
            "an empty path",
            "a dotted path",
        ));
    };
    let mut root = Value::Table(std::mem::take(table));
    let mut created = false;
    let set = walk(&mut root, inner, path, &mut created)
        .and_then(|parent| set_leaf(parent, last, path, value, &mut created));
    if let Value::Table(t) = root {
        *table = t;
    }
    set.map(|()| created)
}

/// The value at `segments` below `root`, creating missing tables on the way.
fn walk<'a>(
    root: &'a mut Value,
    segments: &[&str],
    path: &str,
    created: &mut bool,
) -> Result<&'a mut Value, SweepError> {
    let mut here = root;
    for seg in segments {
        here = match here {
            Value::Table(t) => {
                *created |= !t.contains_key(*seg);
                t.entry(seg.to_string())
                    .or_insert_with(|| Value::Table(Table::new()))
            }
            Value::Array(a) => element(a, seg, path)?,
            _ => return Err(not_a_table(path, seg)),
        };
    }
    Ok(here)
}

fn element<'a>(a: &'a mut [Value], seg: &str, path: &str) -> Result<&'a mut Value, SweepError> {
    let n = a.len();
    seg.parse::<usize>()
        .ok()
        .and_then(|i| a.get_mut(i))
        .ok_or_else(|| {
            SweepError::parameter(
                path,
                format!("index {seg} of an array of {n}"),
                "an index within the array",
            )
        })
}

fn not_a_table(path: &str, seg: &str) -> SweepError {
    SweepError::parameter(
        path,
        format!("{seg} inside a value that is not a table"),
        "the dotted path of a case field",
    )
}

fn set_leaf(
    parent: &mut Value,
    last: &str,
    path: &str,
    value: &Value,
    created: &mut bool,
) -> Result<(), SweepError> {
    let slot = match parent {
        Value::Table(t) => {
            if !t.contains_key(last) {
                *created = true;
                t.insert(last.to_string(), value.clone());
                return Ok(());
            }
            t.get_mut(last).ok_or_else(|| not_a_table(path, last))?
        }
        Value::Array(a) => element(a, last, path)?,
        _ => return Err(not_a_table(path, last)),
    };
    *slot = match (&*slot, value) {
        (Value::Float(_), Value::Integer(i)) => Value::Float(*i as f64),
        (old, new) if old.type_str() == new.type_str() => new.clone(),
        (old, new) => {
            return Err(SweepError::parameter(
                path,
                format!("{} ({})", show(new), new.type_str()),
                format!("{}, as the case has ({})", old.type_str(), show(old)),
            ))
        }
    };
    Ok(())
}

/// Append the point's values to the case's name (the base's name, else its file's).
fn set_name(file: &mut CaseFile, base_name: &str, label: &str) {
    let name = match file {
        CaseFile::Structure(c) => &mut c.name,
        CaseFile::Aerodynamic(c) => &mut c.name,
    };
    if name.is_empty() {
        *name = base_name.to_string();
    }
    name.push_str(&format!(" [{label}]"));
}

/// End the run `settle` seconds after a one-minus-cosine gust's tail has passed
/// the lattice's last trailing-edge point (as `[aero.surface]` places it).
fn follow_gust(file: &mut CaseFile, settle: f64) -> Result<(), String> {
    if !(settle.is_finite() && settle >= 0.0) {
        return Err(format!(
            "sweep.settle_after_gust = {settle}: allowed a finite time >= 0 s"
        ));
    }
    let aero = match file {
        CaseFile::Structure(c) => c.aero.as_ref(),
        CaseFile::Aerodynamic(c) => Some(&c.aero),
    };
    let Some(aero) = aero else {
        return Err("sweep.settle_after_gust is given, but the case has no [aero]".into());
    };
    let wingdyn_aero::GustConfig::OneMinusCosine { gradient, x0, .. } = aero.gust else {
        return Err(
            "sweep.settle_after_gust is given, but the case's aero.gust is not a \
             one-minus-cosine gust"
                .into(),
        );
    };
    let mesh = wingdyn_aero::geometry::build_mesh(aero).map_err(|e| e.to_string())?;
    let x_te = mesh
        .nodes
        .iter()
        .map(|n| n[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let passed = (x_te + 2.0 * gradient - x0) / aero.flow.speed;
    let t_end = passed.max(0.0) + settle;
    match file {
        CaseFile::Structure(c) => {
            // Whole output intervals, so the records stay evenly spaced.
            let every = c.solver.output_dt;
            c.solver.t_end = (t_end / every).ceil().max(1.0) * every;
        }
        CaseFile::Aerodynamic(c) => {
            c.aero.time.t_end = Some(t_end);
            c.aero.time.steps = None;
        }
    }
    Ok(())
}

/// The case as TOML with every field written, headed by the point's values.
fn whole_text(file: &CaseFile, label: &str) -> Result<String, crate::case::CaseError> {
    let body = match file {
        CaseFile::Structure(c) => toml::to_string(c),
        CaseFile::Aerodynamic(c) => toml::to_string(c),
    }
    .map_err(|e| crate::case::CaseError::Parse(e.to_string()))?;
    Ok(format!(
        "# A wingdyn sweep point: {label}. Every field is written out; `wingdyn run` \
         runs this file by itself.\n{body}"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::CaseFile;

    fn bundled(name: &str) -> String {
        let p = format!("{}/cases/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        std::fs::read_to_string(p).expect("bundled case")
    }

    fn point(name: &str, args: &[&str], config: &SweepConfig) -> Result<PointCase, SweepError> {
        let base: Table = bundled(name).parse().expect("toml");
        let params: Vec<Parameter> = args
            .iter()
            .map(|a| Parameter::from_arg(a).expect("parameter"))
            .collect();
        let values: Vec<Value> = params.iter().map(|p| p.values[0].clone()).collect();
        point_case(&base, &params, &values, config, name)
    }

    fn structure(p: &PointCase) -> crate::case::Case {
        match CaseFile::parse(&p.text).expect("point parses") {
            CaseFile::Structure(c) => c,
            CaseFile::Aerodynamic(_) => panic!("a structure case"),
        }
    }

    /// Every bundled case written out whole reads back as the same case: the point
    /// files run what the sweep validated (written again, the text is unchanged).
    #[test]
    fn every_bundled_case_written_whole_reads_back_the_same() {
        let dir = format!("{}/cases", env!("CARGO_MANIFEST_DIR"));
        let mut n = 0;
        for entry in std::fs::read_dir(dir).expect("cases") {
            let path = entry.expect("entry").path();
            let text = std::fs::read_to_string(&path).expect("read");
            let file = CaseFile::parse(&text).expect("bundled case parses");
            let once = whole_text(&file, "x").expect("write");
            let again = whole_text(&CaseFile::parse(&once).expect("reparse"), "x").expect("write");
            assert_eq!(once, again, "{}", path.display());
            n += 1;
        }
        assert!(n >= 20, "{n} cases");
    }

    /// The speed carries the aero step and the output interval with it (the wake
    /// panels keep their length, the records fall on aero steps), as `--speed` does.
    #[test]
    fn the_aero_step_follows_the_speed() {
        let p = point(
            "paper-wing-gust",
            &["aero.flow.speed=140"],
            &SweepConfig::default(),
        )
        .expect("point");
        let c = structure(&p);
        let a = c.aero.as_ref().expect("aero");
        assert_eq!(a.flow.speed, 140.0);
        assert_eq!(a.time.dt, Some(0.0125), "0.025 s at 70 m/s");
        assert_eq!(c.solver.output_dt, 0.0125);
        assert!(c.name.ends_with("[aero.flow.speed = 140]"), "{}", c.name);
    }

    /// `settle_after_gust`: the run ends when the gust's tail (x0 + U t - 2 H) has
    /// passed the lattice's trailing edge (root chord 7.7 m from x = -1.925 m) plus
    /// the settling time, rounded up to whole output intervals (0.025 s).
    #[test]
    fn the_run_length_follows_the_gust() {
        let config = SweepConfig {
            settle_after_gust: Some(1.0),
            ..SweepConfig::default()
        };
        for h in [9.0_f64, 107.0] {
            let p = point(
                "paper-wing-gust",
                &[&format!("aero.gust.gradient={h}")],
                &config,
            )
            .expect("point");
            let passed = (5.775 + 2.0 * h + 40.0) / 70.0;
            let want = ((passed + 1.0) / 0.025).ceil() * 0.025;
            assert!(
                (p.t_end - want).abs() < 1e-9,
                "H = {h}: {} vs {want}",
                p.t_end
            );
        }
        let e = point("cantilever", &["solver.t_end=1"], &config).expect_err("no gust");
        assert!(e.to_string().contains("no [aero]"), "{e}");
    }

    /// `free` removes the ground, `wing.height` moves the wing and its ground.
    #[test]
    fn ground_values_follow_the_run_flags() {
        let free = point(
            "paper-wing-gust",
            &["aero.ground.height=free"],
            &SweepConfig::default(),
        )
        .expect("free");
        assert!(structure(&free).aero.expect("aero").ground.is_none());
        let high = point(
            "paper-wing-gust",
            &["wing.height=5"],
            &SweepConfig::default(),
        )
        .expect("height");
        let c = structure(&high);
        assert_eq!(c.wing.as_ref().expect("wing").height, 5.0);
        assert_eq!(c.aero.expect("aero").ground.expect("ground").height, 5.0);
    }

    /// An array element by index; a wrong type and an index past the end named.
    #[test]
    fn paths_reach_array_elements() {
        let p = point(
            "paper-wing-gust",
            &["wing.mass.mass.2=1500"],
            &SweepConfig::default(),
        )
        .expect("element");
        match structure(&p).wing.expect("wing").mass {
            crate::case::MassConfig::Table { mass, .. } => assert_eq!(mass[2], 1500.0),
            other => panic!("{other:?}"),
        }
        let e = point(
            "paper-wing-gust",
            &["wing.mass.mass.9=1"],
            &SweepConfig::default(),
        )
        .expect_err("past the end");
        assert!(e.to_string().contains("index 9 of an array of 6"), "{e}");
        let e =
            point("paper-wing-gust", &["wing.root=3"], &SweepConfig::default()).expect_err("type");
        assert!(e.to_string().contains("allowed: string"), "{e}");
    }
}
