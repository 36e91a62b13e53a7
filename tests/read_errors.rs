//! Every way a typed read can fail says where and what in the words it always has: each node of
//! every method's configuration and of two agent files (a DDPG one and a TD3 one) given a value
//! of each wrong kind, or left out, is read and its error (or its acceptance) compared with the
//! one recorded in `tests/data/read_errors.jsonl`. The record was made by serde's derived readers
//! (checked then against `serde_path_to_error`), before the project's own reader replaced them;
//! `RECORD_READ_ERRORS=1 cargo test --test read_errors` writes it again, which only a deliberate
//! change of wording should need. The one change so far: inside an agent file's weights, serde
//! read a struct from an array (`[1]` as the first field's value, through its buffered copy of
//! the tagged weights); the project's reader refuses a struct given as an array there as it
//! does everywhere else ("invalid type: sequence, expected struct …").
#![cfg(not(target_arch = "wasm32"))]

use ensemble_racer::agent::AgentFile;
use ensemble_racer::config::json::read_value;
use ensemble_racer::config::{Method, TrainConfig};
use serde_json::{json, Value};

const RECORD: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/read_errors.jsonl");

/// The nodes of `v` (objects, arrays and leaves), each by its keys and indices from the root;
/// an array is entered at its first element only (the others read alike).
fn nodes(v: &Value, at: &mut Vec<Value>, out: &mut Vec<Vec<Value>>) {
    if !at.is_empty() {
        out.push(at.clone());
    }
    match v {
        Value::Object(m) => m.iter().for_each(|(k, x)| {
            at.push(k.as_str().into());
            nodes(x, at, out);
            at.pop();
        }),
        Value::Array(a) => {
            if let Some(x) = a.first() {
                at.push(0.into());
                nodes(x, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

/// `good` with the node at `path` set to `wrong`, or left out when `wrong` is `None`.
fn mutated(good: &Value, path: &[Value], wrong: Option<&Value>) -> Value {
    let mut v = good.clone();
    let (last, parents) = path.split_last().expect("a node below the root");
    let mut at = &mut v;
    for key in parents {
        at = match key {
            Value::Number(i) => &mut at[i.as_u64().unwrap() as usize],
            k => &mut at[k.as_str().unwrap()],
        };
    }
    match (wrong, last) {
        (Some(w), Value::Number(i)) => at[i.as_u64().unwrap() as usize] = w.clone(),
        (Some(w), k) => at[k.as_str().unwrap()] = w.clone(),
        (None, Value::Number(i)) => {
            at.as_array_mut()
                .unwrap()
                .remove(i.as_u64().unwrap() as usize);
        }
        (None, k) => {
            at.as_object_mut().unwrap().remove(k.as_str().unwrap());
        }
    }
    v
}

/// Every case: what was read, where it was changed, to what, and the outcome.
fn cases() -> Vec<Value> {
    let wrongs = [
        json!("x"),
        json!(-1),
        json!(0.5),
        json!(null),
        json!([1]),
        json!({"a": 1}),
    ];
    let mut sources: Vec<(String, Value, bool)> = Method::ALL
        .iter()
        .map(|&m| {
            let good = ensemble_racer::json::to_value(&TrainConfig::preset(m));
            (format!("config {}", m.name()), good, false)
        })
        .collect();
    for name in ["sensor", "laps"] {
        let path = format!("{}/www/agents/{name}.json", env!("CARGO_MANIFEST_DIR"));
        let good = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        sources.push((format!("agent {name}"), good, true));
    }
    let mut out = Vec::new();
    for (source, good, is_agent) in &sources {
        let mut paths = Vec::new();
        nodes(good, &mut Vec::new(), &mut paths);
        for path in paths {
            for wrong in wrongs.iter().map(Some).chain([None]) {
                let v = mutated(good, &path, wrong);
                let got = if *is_agent {
                    AgentFile::from_json(&v.to_string())
                        .map(|_| ())
                        .map_err(|e| e.to_string())
                } else {
                    read_value::<TrainConfig>(&v).map(|_| ())
                };
                out.push(json!({
                    "source": source,
                    "at": path,
                    "set": wrong.map_or("left out".into(), Value::to_string),
                    "got": got.err().unwrap_or_else(|| "read".into()),
                }));
            }
        }
    }
    out
}

#[test]
fn every_wrong_or_missing_field_is_refused_in_the_recorded_words() {
    let got = cases();
    if std::env::var_os("RECORD_READ_ERRORS").is_some() {
        let text: String = got.iter().map(|c| format!("{c}\n")).collect();
        std::fs::write(RECORD, text).unwrap();
        return;
    }
    let want: Vec<Value> = std::fs::read_to_string(RECORD)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(got.len(), want.len(), "the number of cases");
    let differ: Vec<String> = got
        .iter()
        .zip(&want)
        .filter(|(g, w)| g != w)
        .map(|(g, w)| format!("got  {g}\nwant {w}"))
        .collect();
    assert!(
        differ.is_empty(),
        "{} of {} cases differ:\n{}",
        differ.len(),
        got.len(),
        differ[..differ.len().min(20)].join("\n")
    );
    assert!(got.len() > 3000, "{} cases", got.len());
}
