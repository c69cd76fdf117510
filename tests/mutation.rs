//! The mutation harness (docs/cases.md, "Bad input"): variants of every bundled case,
//! shortened to a few steps, each one field set to an extreme (0, -1, NaN, inf,
//! 1e300, 1e-300, 2^62, a string), a key deleted, an unknown key added, or the text
//! cut or garbled. `wingdyn check` and `wingdyn run` run on each, under a timeout.
//!
//! Asserted for every variant: no panic, no abort, no timeout; `check` and `run`
//! agree on whether the case is valid (a valid one writes a file, an invalid one
//! does not); every written file opens, and none says `completed` with a non-finite
//! number in it.
//!
//! `cargo test --release --test mutation` runs an even sample of the variants (what
//! CI runs); `cargo test --release --test mutation -- --ignored` runs all of them.
#![cfg(all(feature = "hdf5", unix))]
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use toml::Value;

/// Variants CI runs (an even sample of all of them).
const SAMPLE: usize = 320;
/// Longest a shortened run, or a refusal, may take. The slowest shortened bundled
/// case plans and runs in about a second on one core; a variant that makes a run take
/// longer than this either hangs or does unbounded work.
const TIMEOUT: Duration = Duration::from_secs(60);

/// The values every numeric field is set to in turn.
fn numeric_extremes() -> Vec<Value> {
    vec![
        Value::Integer(0),
        Value::Integer(-1),
        Value::Float(f64::NAN),
        Value::Float(f64::INFINITY),
        Value::Float(-f64::INFINITY),
        Value::Float(1e300),
        Value::Float(1e-300),
        Value::Integer(1 << 62),
        Value::String("abc".into()),
    ]
}

/// One case file as it will be tried.
struct Variant {
    /// Which case and what was changed.
    name: String,
    text: String,
}

/// The bundled case shortened to a few steps: a run of the first few output steps
/// (a whole number of aero steps, as the original), a 4-step aero-only run, at most
/// two spin-up steps.
fn shortened(mut v: Value) -> Value {
    let Some(t) = v.as_table_mut() else { return v };
    if let Some(solver) = t.get_mut("solver").and_then(Value::as_table_mut) {
        if let Some(dt) = solver.get("output_dt").and_then(Value::as_float) {
            solver.insert("t_end".into(), Value::Float(2.0 * dt));
        }
    }
    if let Some(time) = t
        .get_mut("aero")
        .and_then(|a| a.get_mut("time"))
        .and_then(Value::as_table_mut)
    {
        if time.remove("t_end").is_some() || time.contains_key("steps") {
            time.insert("steps".into(), Value::Integer(4));
        }
    }
    if let Some(c) = t.get_mut("coupling").and_then(Value::as_table_mut) {
        if c.contains_key("spin_up") {
            c.insert("spin_up".into(), Value::Integer(2));
        }
    }
    v
}

/// Every path to a leaf (a number, string or boolean; the first element of an
/// array) and to a table, as key lists.
fn paths(
    v: &Value,
    prefix: &mut Vec<String>,
    leaves: &mut Vec<Vec<String>>,
    tables: &mut Vec<Vec<String>>,
) {
    match v {
        Value::Table(t) => {
            tables.push(prefix.clone());
            for (k, x) in t {
                prefix.push(k.clone());
                paths(x, prefix, leaves, tables);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            if let Some(first) = a.first() {
                prefix.push("0".into());
                paths(first, prefix, leaves, tables);
                prefix.pop();
            }
        }
        _ => leaves.push(prefix.clone()),
    }
}

fn at<'a>(v: &'a mut Value, path: &[String]) -> Option<&'a mut Value> {
    path.iter().try_fold(v, |v, k| match v {
        Value::Table(t) => t.get_mut(k),
        Value::Array(a) => k.parse::<usize>().ok().and_then(|i| a.get_mut(i)),
        _ => None,
    })
}

/// TOML text of `v`; NaN and infinities as TOML writes them (`nan`, `inf`).
fn text(v: &Value) -> String {
    toml::to_string(v).unwrap_or_else(|e| format!("# not serializable: {e}\n"))
}

/// All variants of one bundled case.
fn variants(case: &str, original: &str) -> Vec<Variant> {
    let base: Value = shortened(toml::from_str(original).expect("a bundled case parses"));
    let (mut leaves, mut tables) = (Vec::new(), Vec::new());
    paths(&base, &mut Vec::new(), &mut leaves, &mut tables);
    let mut out = vec![Variant {
        name: format!("{case}: shortened"),
        text: text(&base),
    }];
    let mut edit = |name: String, f: &dyn Fn(&mut Value)| {
        let mut v = base.clone();
        f(&mut v);
        out.push(Variant {
            name: format!("{case}: {name}"),
            text: text(&v),
        });
    };
    for p in &leaves {
        let dotted = p.join(".");
        let original = {
            let mut v = base.clone();
            at(&mut v, p).cloned()
        };
        let values = match original {
            Some(Value::String(_)) => vec![Value::String("abc".into()), Value::Integer(0)],
            Some(Value::Boolean(_)) => vec![Value::String("abc".into())],
            _ => numeric_extremes(),
        };
        for x in values {
            let shown = x.to_string();
            edit(format!("{dotted} = {shown}"), &|v| {
                if let Some(slot) = at(v, p) {
                    *slot = x.clone();
                }
            });
        }
    }
    for p in leaves.iter().chain(&tables).filter(|p| !p.is_empty()) {
        let (last, parent) = p.split_last().expect("non-empty");
        edit(format!("{} deleted", p.join(".")), &|v| {
            if let Some(Value::Table(t)) = at(v, parent) {
                t.remove(last);
            }
        });
    }
    for p in &tables {
        edit(format!("unknown key in [{}]", p.join(".")), &|v| {
            if let Some(Value::Table(t)) = at(v, p) {
                t.insert("unknown_field".into(), Value::Integer(1));
            }
        });
    }
    // Text corruptions of the shortened file: cut, a line lost, a line doubled, a
    // character garbled.
    let base_text = text(&base);
    let n = base_text.len();
    let lines: Vec<&str> = base_text.lines().collect();
    for k in 1..=4 {
        let cut = (n * k / 5..n)
            .find(|&i| base_text.is_char_boundary(i))
            .unwrap_or(n);
        out.push(Variant {
            name: format!("{case}: cut at byte {cut}"),
            text: base_text[..cut].to_string(),
        });
        let line = lines.len() * k / 5;
        let without: Vec<&str> = lines
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != line)
            .map(|(_, l)| *l)
            .collect();
        out.push(Variant {
            name: format!("{case}: line {line} lost"),
            text: without.join("\n"),
        });
        let mut doubled = lines.clone();
        doubled.insert(line, lines[line]);
        out.push(Variant {
            name: format!("{case}: line {line} doubled"),
            text: doubled.join("\n"),
        });
        let garbled: String = base_text
            .char_indices()
            .map(|(i, c)| {
                if i == cut.saturating_sub(1) {
                    '\u{1}'
                } else {
                    c
                }
            })
            .collect();
        out.push(Variant {
            name: format!("{case}: byte {} garbled", cut.saturating_sub(1)),
            text: garbled,
        });
    }
    out
}

fn all_variants() -> Vec<Variant> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("cases/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
        .iter()
        .flat_map(|p| {
            let name = p.file_stem().expect("stem").to_string_lossy().into_owned();
            variants(&name, &std::fs::read_to_string(p).expect("read case"))
        })
        .collect()
}

/// How one process ended.
struct Outcome {
    /// Exit code; `None` when a signal ended it (an abort) or it timed out.
    code: Option<i32>,
    timed_out: bool,
    stderr: String,
}

fn run_with_timeout(args: &[&str]) -> Outcome {
    let mut child = Command::new(env!("CARGO_BIN_EXE_wingdyn"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start wingdyn");
    let start = Instant::now();
    let mut stderr = child.stderr.take().expect("stderr");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut stderr, &mut s);
        s
    });
    let (code, timed_out) = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break (s.code(), false);
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            break (None, true);
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Outcome {
        code,
        timed_out,
        stderr: reader.join().unwrap_or_default(),
    }
}

/// The first non-finite number in a completed file's float datasets, by path.
fn non_finite(group: &hdf5::Group, prefix: &str) -> Option<String> {
    for name in group.member_names().ok()? {
        let path = format!("{prefix}/{name}");
        if let Ok(g) = group.group(&name) {
            if let Some(p) = non_finite(&g, &path) {
                return Some(p);
            }
        } else if let Ok(ds) = group.dataset(&name) {
            let is_float = ds.dtype().is_ok_and(|t| t.is::<f64>());
            if is_float {
                let v: Vec<f64> = ds.read_raw().unwrap_or_default();
                if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                    return Some(format!("{path}[{i}] = {}", v[i]));
                }
            }
        }
    }
    None
}

/// What the harness counts.
#[derive(Default, Debug)]
struct Tally {
    variants: usize,
    refused: usize,
    completed: usize,
    /// Valid cases whose run stopped with a typed error (file status `failed`).
    failed_runs: usize,
    defects: Vec<String>,
}

fn try_variant(v: &Variant, dir: &Path, k: usize, tally: &Mutex<Tally>) {
    let case = dir.join(format!("v{k}.toml"));
    let out = dir.join(format!("v{k}.h5"));
    std::fs::write(&case, &v.text).expect("write variant");
    let case_s = case.to_string_lossy().into_owned();
    let out_s = out.to_string_lossy().into_owned();
    let check = run_with_timeout(&["check", &case_s]);
    let run = run_with_timeout(&["run", &case_s, "-o", &out_s, "--force", "--quiet"]);
    let mut defects = Vec::new();
    for (what, o) in [("check", &check), ("run", &run)] {
        if o.timed_out {
            defects.push(format!("{what} timed out ({} s)", TIMEOUT.as_secs()));
        } else if o.code.is_none() || o.code == Some(134) {
            defects.push(format!("{what} aborted: {}", o.stderr.trim()));
        } else if o.code == Some(101) || o.stderr.contains("panicked at") {
            defects.push(format!("{what} panicked: {}", o.stderr.trim()));
        }
    }
    let valid = check.code == Some(0);
    let written = out.exists();
    let mut completed = false;
    if defects.is_empty() {
        if valid != written {
            defects.push(format!(
                "check says {}, run {} a file: check: {} / run: {}",
                if valid { "valid" } else { "invalid" },
                if written { "wrote" } else { "wrote no" },
                check.stderr.trim(),
                run.stderr.trim()
            ));
        }
        if written {
            match hdf5::File::open(&out) {
                Err(e) => defects.push(format!("the file does not open: {e}")),
                Ok(f) => {
                    let status = f
                        .attr("status")
                        .and_then(|a| a.read_scalar::<hdf5::types::VarLenUnicode>())
                        .map(|s| s.as_str().to_string());
                    // Aero-only files carry no status: they are written once, at the end.
                    completed = status
                        .as_deref()
                        .map_or(run.code == Some(0), |s| s == "completed");
                    if completed != (run.code == Some(0)) {
                        defects.push(format!("status {status:?} but exit code {:?}", run.code));
                    }
                    if completed {
                        if let Some(p) = non_finite(&f, "") {
                            defects.push(format!("completed with a non-finite value: {p}"));
                        }
                    }
                }
            }
        }
    }
    let _ = std::fs::remove_file(&case);
    let _ = std::fs::remove_file(&out);
    let _ = std::fs::remove_file(out.with_extension("xdmf"));
    let mut t = tally.lock().expect("tally");
    t.variants += 1;
    match (valid, completed) {
        (false, _) => t.refused += 1,
        (true, true) => t.completed += 1,
        (true, false) => t.failed_runs += 1,
    }
    for d in defects {
        t.defects.push(format!("{}: {d}", v.name));
    }
}

fn harness(sample: Option<usize>) {
    let all = all_variants();
    let chosen: Vec<&Variant> = match sample {
        Some(n) if n < all.len() => {
            let stride = all.len() as f64 / n as f64;
            (0..n).map(|i| &all[(i as f64 * stride) as usize]).collect()
        }
        _ => all.iter().collect(),
    };
    let dir = std::env::temp_dir().join(format!("wingdyn-mutation-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let tally = Mutex::new(Tally::default());
    let next = AtomicUsize::new(0);
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(v) = chosen.get(k) else { break };
                try_variant(v, &dir, k, &tally);
            });
        }
    });
    let _ = std::fs::remove_dir_all(&dir);
    let t = tally.into_inner().expect("tally");
    eprintln!(
        "mutation harness: {} of {} variants in {:.0} s: {} refused cleanly, {} runs \
         completed, {} runs stopped with a typed error, {} defects",
        t.variants,
        all.len(),
        start.elapsed().as_secs_f64(),
        t.refused,
        t.completed,
        t.failed_runs,
        t.defects.len()
    );
    assert!(
        t.defects.is_empty(),
        "{} defects:\n{}",
        t.defects.len(),
        t.defects.join("\n")
    );
    // The harness must have exercised both sides.
    assert!(t.refused > 0 && t.completed > 0, "{t:?}");
}

#[test]
fn sampled_variants_of_every_bundled_case() {
    harness(Some(SAMPLE));
}

#[test]
#[ignore = "thousands of variants: cargo test --release --test mutation -- --ignored"]
fn every_variant_of_every_bundled_case() {
    harness(None);
}
