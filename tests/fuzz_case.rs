//! Property-based fuzzing of case parsing, validation and plan building, in process:
//! random numbers (any bit pattern of an f64, any i64) in random fields of the
//! bundled cases, and random bytes spliced into their text. Whatever the input,
//! `CaseFile::parse` and `Plan::build` return a value or an error with a message;
//! they never panic (proptest reports a panic as a failure, with the input shrunk).
//! The mutation harness (tests/mutation.rs) runs the whole program on the classes
//! of values a user writes; this explores the space between them.
use proptest::prelude::*;
use toml::Value;
use wingdyn::case::{CaseFile, Plan};

/// The bundled cases' text, by file name.
fn cases() -> Vec<(String, String)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases");
    let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
        .expect("cases/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("read");
            (p.display().to_string(), text)
        })
        .collect();
    v.sort();
    v
}

/// Paths of the numeric leaves of `v`.
fn numeric_leaves(v: &Value, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Table(t) => {
            for (k, x) in t {
                prefix.push(k.clone());
                numeric_leaves(x, prefix, out);
                prefix.pop();
            }
        }
        Value::Integer(_) | Value::Float(_) => out.push(prefix.clone()),
        _ => {}
    }
}

fn set(v: &mut Value, path: &[String], x: Value) {
    let mut cur = v;
    for k in path {
        match cur.get_mut(k) {
            Some(next) => cur = next,
            None => return,
        }
    }
    *cur = x;
}

/// Parse and plan `text`: a plan or an error whose message is not empty.
fn plan_or_error(text: &str) -> Result<(), String> {
    match CaseFile::parse(text) {
        Err(e) => {
            if e.to_string().trim().is_empty() {
                return Err("a parse error without a message".into());
            }
            Ok(())
        }
        Ok(file) => match Plan::build(file, text, "fuzz") {
            Ok(_) => Ok(()),
            Err(e) if e.to_string().trim().is_empty() => {
                Err("a plan error without a message".into())
            }
            Err(_) => Ok(()),
        },
    }
}

fn number() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<u64>().prop_map(|b| Value::Float(f64::from_bits(b))),
        any::<i64>().prop_map(Value::Integer),
        (-1e3..1e3f64).prop_map(Value::Float),
        (-100i64..100).prop_map(Value::Integer),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// A random number in a random numeric field of a random bundled case.
    #[test]
    fn any_number_in_any_field(case in any::<prop::sample::Index>(), field in any::<prop::sample::Index>(), x in number()) {
        let all = cases();
        let (_, text) = &all[case.index(all.len())];
        let mut v: Value = toml::from_str(text).expect("bundled case");
        let mut leaves = Vec::new();
        numeric_leaves(&v, &mut Vec::new(), &mut leaves);
        prop_assume!(!leaves.is_empty());
        set(&mut v, &leaves[field.index(leaves.len())], x);
        let mutated = toml::to_string(&v).expect("serializable");
        prop_assert_eq!(plan_or_error(&mutated), Ok(()));
    }

    /// Random bytes spliced into a random place of a random bundled case's text.
    #[test]
    fn any_bytes_anywhere(case in any::<prop::sample::Index>(), at in any::<prop::sample::Index>(), bytes in prop::collection::vec(any::<u8>(), 0..16)) {
        let all = cases();
        let (_, text) = &all[case.index(all.len())];
        let mut b = text.as_bytes().to_vec();
        let i = at.index(b.len() + 1);
        b.splice(i..i, bytes);
        let mutated = String::from_utf8_lossy(&b).into_owned();
        prop_assert_eq!(plan_or_error(&mutated), Ok(()));
    }
}
