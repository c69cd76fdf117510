//! What a sweep varies: parameters named by the dotted path of a case field, each
//! with a list or a range of values, combined as a cartesian product (the first
//! parameter varying slowest) or zipped; from `--set PATH=VALUES` or a `[sweep]`
//! table in the case (docs/sweeps.md).
use serde::{Deserialize, Serialize};
use toml::Value;

use super::SweepError;

/// More points than this need `--force`: a typo in a range (a step of 0.001 for
/// 0.1) should not start ten thousand runs.
pub const MAX_POINTS: usize = 1000;

/// The `[sweep]` table of a case file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// The parameters, in order (`[[sweep.parameter]]`).
    #[serde(default, rename = "parameter", skip_serializing_if = "Vec::is_empty")]
    pub parameters: Vec<ParameterConfig>,
    /// Pair the parameters' values (all lists of one length) instead of taking
    /// their product.
    #[serde(default)]
    pub zip: bool,
    /// With a one-minus-cosine gust: each point ends this many seconds after the
    /// gust's tail has passed the lattice's trailing edge, so the run's length
    /// follows the gradient and the speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle_after_gust: Option<f64>,
}

/// One `[[sweep.parameter]]`: a dotted path and its values, a TOML array or a range
/// string `"FIRST:LAST:STEP"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterConfig {
    /// The field, e.g. `aero.gust.gradient`.
    pub path: String,
    /// Its values.
    pub values: Value,
}

/// A parameter with its values resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// The dotted path of the case field.
    pub path: String,
    /// The values, in order.
    pub values: Vec<Value>,
}

impl Parameter {
    /// `PATH=VALUES` from the command line: VALUES is `FIRST:LAST:STEP` or a
    /// comma-separated list, each value read as TOML (a number, a boolean, a quoted
    /// or bare string).
    pub fn from_arg(arg: &str) -> Result<Self, SweepError> {
        let Some((path, values)) = arg.split_once('=') else {
            return Err(SweepError::parameter(
                arg,
                "has no '='",
                "PATH=VALUES, e.g. aero.flow.speed=100:200:10 or aero.gust.gradient=9,30",
            ));
        };
        let path = path.trim();
        check_path(path)?;
        let values = if values.contains(':') {
            range(path, values)?
        } else {
            values
                .split(',')
                .map(|v| scalar(path, v.trim()))
                .collect::<Result<_, _>>()?
        };
        Self::new(path, values)
    }

    /// A `[[sweep.parameter]]` of a case file.
    pub fn from_config(c: &ParameterConfig) -> Result<Self, SweepError> {
        check_path(&c.path)?;
        let values = match &c.values {
            Value::Array(a) => a.clone(),
            Value::String(s) if s.contains(':') => range(&c.path, s)?,
            v => vec![v.clone()],
        };
        Self::new(&c.path, values)
    }

    fn new(path: &str, values: Vec<Value>) -> Result<Self, SweepError> {
        if values.is_empty() {
            return Err(SweepError::parameter(
                path,
                "no values",
                "at least one value",
            ));
        }
        Ok(Self {
            path: path.to_string(),
            values,
        })
    }
}

fn check_path(path: &str) -> Result<(), SweepError> {
    if path.is_empty() || path.split('.').any(str::is_empty) {
        return Err(SweepError::parameter(
            path,
            "is not a dotted path",
            "the dotted path of a case field, e.g. aero.flow.speed (docs/sweeps.md)",
        ));
    }
    Ok(())
}

/// One value as TOML reads it (`100`, `1e-3`, `true`, `"a b"`), else as a bare
/// string (`free`).
fn scalar(path: &str, text: &str) -> Result<Value, SweepError> {
    if text.is_empty() {
        return Err(SweepError::parameter(
            path,
            "an empty value",
            "a value between the commas",
        ));
    }
    let doc = format!("v = {text}");
    Ok(match doc.parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or_else(|| Value::String(text.into())),
        Err(_) => Value::String(text.into()),
    })
}

/// `FIRST:LAST:STEP`: FIRST, FIRST + STEP, ... up to LAST (included when the steps
/// reach it within 1e-9 of a step); integers when all three are.
fn range(path: &str, text: &str) -> Result<Vec<Value>, SweepError> {
    let allowed = "FIRST:LAST:STEP with numbers and a step of the sign of LAST - FIRST";
    let parts: Vec<Value> = text
        .split(':')
        .map(|p| scalar(path, p.trim()))
        .collect::<Result<_, _>>()?;
    let [a, b, s] = parts.as_slice() else {
        return Err(SweepError::parameter(
            path,
            format!("range {text:?}"),
            allowed,
        ));
    };
    let ints = [a, b, s].iter().all(|v| v.is_integer());
    let num = |v: &Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    let (Some(first), Some(last), Some(step)) = (num(a), num(b), num(s)) else {
        return Err(SweepError::parameter(
            path,
            format!("range {text:?}"),
            allowed,
        ));
    };
    if !(first.is_finite() && last.is_finite() && step.is_finite()) {
        return Err(SweepError::parameter(
            path,
            format!("range {text:?}"),
            "finite numbers",
        ));
    }
    if step == 0.0 || (last - first) * step < 0.0 {
        return Err(SweepError::parameter(
            path,
            format!("range {text:?} (step {step})"),
            allowed,
        ));
    }
    let n = ((last - first) / step + 1e-9).floor() + 1.0;
    if n > MAX_POINTS as f64 * 10.0 {
        return Err(SweepError::parameter(
            path,
            format!("range {text:?} ({n} values)"),
            format!("at most {} values per parameter", MAX_POINTS * 10),
        ));
    }
    Ok((0..n as usize)
        .map(|i| {
            if ints {
                Value::Integer(a.as_integer().unwrap_or(0) + i as i64 * s.as_integer().unwrap_or(0))
            } else {
                let v = first + i as f64 * step;
                // The last value lands on LAST, not a rounding away from it.
                Value::Float(if (v - last).abs() <= 1e-9 * step.abs() {
                    last
                } else {
                    v
                })
            }
        })
        .collect())
}

/// The points of a sweep: one value per parameter each, in order.
pub fn combine(params: &[Parameter], zip: bool) -> Result<Vec<Vec<Value>>, SweepError> {
    if params.is_empty() {
        return Err(SweepError::parameter(
            "sweep",
            "no parameters",
            "--set PATH=VALUES, or [[sweep.parameter]] tables in the case",
        ));
    }
    for (i, p) in params.iter().enumerate() {
        if params[..i].iter().any(|q| q.path == p.path) {
            return Err(SweepError::parameter(
                &p.path,
                "given twice",
                "each parameter once",
            ));
        }
    }
    if zip {
        let n = params[0].values.len();
        if let Some(p) = params.iter().find(|p| p.values.len() != n) {
            return Err(SweepError::parameter(
                &p.path,
                format!("{} values with --zip", p.values.len()),
                format!("{n} values, as many as {} has", params[0].path),
            ));
        }
        return Ok((0..n)
            .map(|k| params.iter().map(|p| p.values[k].clone()).collect())
            .collect());
    }
    let mut points = vec![Vec::new()];
    for p in params {
        points = points
            .into_iter()
            .flat_map(|head| {
                p.values.iter().map(move |v| {
                    let mut point = head.clone();
                    point.push(v.clone());
                    point
                })
            })
            .collect();
    }
    Ok(points)
}

/// A value as a sweep names it: `100`, `2.5`, `free`.
pub fn show(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        v => v.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(arg: &str) -> Vec<String> {
        Parameter::from_arg(arg)
            .expect("parameter")
            .values
            .iter()
            .map(show)
            .collect()
    }

    #[test]
    fn ranges_include_their_end_and_keep_integers() {
        assert_eq!(values("a.b=100:200:50"), ["100", "150", "200"]);
        assert_eq!(values("a.b=0.1:0.3:0.1"), ["0.1", "0.2", "0.3"]);
        assert_eq!(values("a.b=3:1:-1"), ["3", "2", "1"]);
        assert_eq!(values("a.b=9,30,free"), ["9", "30", "free"]);
    }

    #[test]
    fn bad_ranges_name_the_parameter() {
        for (arg, says) in [
            ("a.b=1:2:0", "step 0"),
            ("a.b=1:2:-1", "step -1"),
            ("a.b=1:2", "range"),
            ("a.b=x:2:1", "FIRST:LAST:STEP"),
            ("a.b=1,,2", "empty value"),
            ("a..b=1", "dotted path"),
            ("a.b", "no '='"),
        ] {
            let e = Parameter::from_arg(arg).expect_err(arg).to_string();
            assert!(e.contains(says), "{arg}: {e}");
        }
    }

    #[test]
    fn product_varies_the_first_parameter_slowest_and_zip_pairs() {
        let p = [
            Parameter::from_arg("a=1,2").expect("a"),
            Parameter::from_arg("b=x,y,z").expect("b"),
        ];
        let pts = combine(&p, false).expect("product");
        let shown: Vec<String> = pts
            .iter()
            .map(|v| format!("{}{}", show(&v[0]), show(&v[1])))
            .collect();
        assert_eq!(shown, ["1x", "1y", "1z", "2x", "2y", "2z"]);
        let e = combine(&p, true)
            .expect_err("zip of unequal lengths")
            .to_string();
        assert!(e.contains("b") && e.contains("3 values"), "{e}");
    }
}
