//! Every number of the training configuration has a declared range: the configuration's
//! fields, found in every preset as written and each probed through the reader (so a field added
//! to any config struct is seen), each name a path in `config::schema::FIELDS` or `config::schema::LIMITS`, with matching kind (whole
//! numbers as integers, optional as `Option`, lists as lists).
#![cfg(not(target_arch = "wasm32"))]

use ensemble_racer::config::json::read_value;
use ensemble_racer::config::schema::{set_at, FieldSpec, FIELDS, LIMITS};
use ensemble_racer::config::{Method, TrainConfig};
use ensemble_racer::json::to_value;
use serde_json::{json, Value};

/// A number the configuration holds: its path and what kind it is.
#[derive(Debug)]
struct Number {
    path: Vec<String>,
    int: bool,
    optional: bool,
    list: bool,
}

/// Whether the configuration `v` with the node at `path` set to `x` reads as a [`TrainConfig`].
fn reads(v: &Value, path: &[String], x: Value) -> bool {
    let mut v = v.clone();
    let keys: Vec<&str> = path.iter().map(String::as_str).collect();
    set_at(&mut v, &keys, x);
    read_value::<TrainConfig>(&v).is_ok()
}

/// The numbers under `v` (a preset as JSON, every field written), each probed through the
/// reader: a node is a number if it reads as `1`, a list of numbers if as `[1]`, whole if it
/// refuses `0.5`, optional if it takes `null`.
fn numbers(preset: &Value, v: &Value, path: &mut Vec<String>, out: &mut Vec<Number>) {
    if let Value::Object(m) = v {
        for (k, x) in m {
            path.push(k.clone());
            numbers(preset, x, path, out);
            path.pop();
        }
        return;
    }
    let (list, one, half) = if reads(preset, path, json!(1)) {
        (false, json!(1), json!(0.5))
    } else if reads(preset, path, json!([1])) {
        (true, json!([1]), json!([0.5]))
    } else {
        return;
    };
    assert!(reads(preset, path, one), "{path:?}");
    out.push(Number {
        path: path.clone(),
        int: !reads(preset, path, half),
        optional: reads(preset, path, Value::Null),
        list,
    });
}

/// Every number of every method's configuration, once.
fn traced() -> Vec<Number> {
    let mut out: Vec<Number> = Vec::new();
    for m in Method::ALL {
        let preset = to_value(&TrainConfig::preset(m));
        let mut found = Vec::new();
        numbers(&preset, &preset, &mut Vec::new(), &mut found);
        for n in found {
            if !out.iter().any(|o| o.path == n.path) {
                out.push(n);
            }
        }
    }
    out
}

fn spec(path: &[String]) -> Option<&'static FieldSpec> {
    FIELDS
        .iter()
        .chain(LIMITS)
        .find(|f| f.path.iter().copied().eq(path.iter().map(String::as_str)))
}

#[test]
fn every_number_of_the_configuration_has_a_range_of_its_kind() {
    let found = traced();
    assert!(found.len() > 30, "the trace found {} numbers", found.len());
    let mut missing = Vec::new();
    for n in &found {
        let name = n.path.join(".");
        let Some(f) = spec(&n.path) else {
            missing.push(name);
            continue;
        };
        assert_eq!(f.int, n.int, "{name}: whole-number flag");
        assert_eq!(f.each, n.list, "{name}: list flag");
        assert!(
            f.min <= f.max && f.min.is_finite() && f.max.is_finite(),
            "{name}"
        );
        // An optional number's range starts at 0 (its "off"); a required one may not be
        // optional in the schema.
        assert!(
            !f.optional || n.optional,
            "{name}: optional in the schema only"
        );
    }
    assert!(missing.is_empty(), "numbers without a range: {missing:?}");
    // And the lists name nothing the configuration does not have.
    for f in FIELDS.iter().chain(LIMITS) {
        assert!(
            found
                .iter()
                .any(|n| n.path.iter().map(String::as_str).eq(f.path.iter().copied())),
            "the schema names {:?}, which the configuration does not have",
            f.path
        );
    }
}
