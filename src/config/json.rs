//! Reading a training configuration from JSON, strictly, and bounding what it may ask for.
//!
//! [`config_from_json`] is the one way the CLI (`racer train --config`) and the web facade
//! (`new WasmTrainer(json)`) turn a partial JSON object plus a method into a full
//! [`TrainConfig`]: fields the object leaves out come from the method's preset, a key the
//! configuration does not have is refused with the nearest known key, and the result is
//! validated, memory budget included ([`super::budget`]).

use serde_json::Value;

use super::error::TrainError;

use super::preset::{Method, TrainConfig};
use super::stages::StageConfig;

/// The learner's own size bounds (`rl::ddpg`, which every learner's config checks), named here
/// for the schema and the memory budget.
pub use crate::rl::ddpg::{MAX_BATCH, MAX_LAYERS, MAX_LAYER_WIDTH};
/// Longest configuration or agent file the CLI and the facade read, bytes.
pub const MAX_JSON_BYTES: usize = 64 << 20;

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// Edit distance between two keys (for "did you mean").
fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// The key of `known` nearest to the unknown `key`: the fewest edits, a key that contains the
/// one typed or is contained in it counting its edits half (`batch` → `batch_size`, while
/// `stage_rewrd` → `stage_reward`, not `stage`).
fn nearest<'a>(key: &str, known: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    known.min_by_key(|k| {
        let d = distance(key, k);
        if k.contains(key) || key.contains(k) {
            d
        } else {
            2 * d
        }
    })
}

/// Every key of `given` must be a key of `known` (recursively where both hold objects).
fn check_keys(
    given: &serde_json::Map<String, Value>,
    known: &serde_json::Map<String, Value>,
    path: &str,
) -> Result<(), TrainError> {
    for (key, value) in given {
        let here = if path.is_empty() {
            key.clone()
        } else {
            format!("{path}.{key}")
        };
        match known.get(key) {
            None => {
                let hint =
                    nearest(key, known.keys().map(String::as_str)).map_or(String::new(), |k| {
                        let full = if path.is_empty() {
                            k.to_string()
                        } else {
                            format!("{path}.{k}")
                        };
                        format!(" (did you mean '{full}'?)")
                    });
                return Err(TrainError::Config(format!("unknown key '{here}'{hint}")));
            }
            Some(Value::Object(inner)) => match value {
                Value::Object(v) => check_keys(v, inner, &here)?,
                other => {
                    return Err(TrainError::Config(format!(
                        "'{here}' must be an object, got {}",
                        kind(other)
                    )))
                }
            },
            Some(_) => {}
        }
    }
    Ok(())
}

/// How a key given twice in one object is refused: in this module's words ("key 'x' is given
/// twice", configurations and stage settings) or in serde's, as a typed read words a struct field
/// given twice ("duplicate field `x`", agent files and episode logs).
#[derive(Clone, Copy)]
enum Twice {
    Key,
    Field,
}

/// A JSON value that refuses a key given twice in one object, at any depth (`serde_json::Value`
/// keeps the last one silently).
struct Strict(Twice);

impl<'de> serde::de::DeserializeSeed<'de> for Strict {
    type Value = Value;

    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        d.deserialize_any(StrictVisitor(self.0))
    }
}

struct StrictVisitor(Twice);

impl<'de> serde::de::Visitor<'de> for StrictVisitor {
    type Value = Value;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(v.into())
    }
    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(v.into())
    }
    fn visit_f64<E>(self, v: f64) -> Result<Value, E> {
        Ok(v.into())
    }
    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.into()))
    }
    fn visit_string<E>(self, v: String) -> Result<Value, E> {
        Ok(Value::String(v))
    }
    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut items = Vec::new();
        while let Some(v) = seq.next_element_seed(Strict(self.0))? {
            items.push(v);
        }
        Ok(Value::Array(items))
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut out = serde_json::Map::new();
        while let Some(key) = map.next_key::<String>()? {
            let v = map.next_value_seed(Strict(self.0))?;
            if out.contains_key(&key) {
                let key = crate::text::excerpt(&key);
                return Err(serde::de::Error::custom(match self.0 {
                    Twice::Key => format!("key '{key}' is given twice"),
                    Twice::Field => format!("duplicate field `{key}`"),
                }));
            }
            out.insert(key, v);
        }
        Ok(Value::Object(out))
    }
}

fn parse(text: &str, twice: Twice) -> Result<Value, String> {
    if text.len() > MAX_JSON_BYTES {
        return Err(format!(
            "{} bytes is longer than the {MAX_JSON_BYTES} this reads",
            text.len()
        ));
    }
    let mut de = serde_json::Deserializer::from_str(text);
    let value = serde::de::DeserializeSeed::deserialize(Strict(twice), &mut de)
        .map_err(|e| e.to_string())?;
    de.end().map_err(|e| e.to_string())?;
    Ok(value)
}

/// JSON text as a value, strictly: a key given twice in one object is refused (the error says
/// which and where), as are text past [`MAX_JSON_BYTES`] and anything after the value.
pub fn strict_value(text: &str) -> Result<Value, String> {
    parse(text, Twice::Key)
}

/// [`strict_value`] for text a typed read follows ([`read_strict`], agent files): a key given
/// twice is worded as serde words a struct field given twice, "duplicate field `x`".
pub fn strict_fields(text: &str) -> Result<Value, String> {
    parse(text, Twice::Field)
}

/// Reads `text` as a `T`, strictly: a key given twice at any depth is refused ([`strict_value`]),
/// and every struct it reaches refuses unknown fields (`deny_unknown_fields`), which this names
/// with the nearest known one. The error names the field's path.
pub fn read_strict<T: crate::json::FromJson>(text: &str) -> Result<T, String> {
    read_value(&strict_fields(text)?)
}

/// [`read_strict`] for a value already parsed.
pub fn read_value<T: crate::json::FromJson>(value: &Value) -> Result<T, String> {
    crate::json::from_value(value).map_err(|e| {
        if let Some(hint) = did_you_mean(&e.message, &e.path) {
            return hint;
        }
        if e.path == "." {
            e.message
        } else {
            format!("{}: {}", e.path, e.message)
        }
    })
}

/// serde's "unknown field `x`, expected one of `a`, `b`" for the field at `path` as "unknown
/// key 'path' (did you mean 'a'?)", naming the nearest known key the way [`config_from_json`]
/// does.
fn did_you_mean(message: &str, path: &str) -> Option<String> {
    let rest = message.strip_prefix("unknown field `")?;
    let (key, rest) = rest.split_once('`')?;
    let known: Vec<&str> = rest.split('`').skip(1).step_by(2).collect();
    let parent = path
        .strip_suffix(key)
        .map_or("", |p| p.strip_suffix('.').unwrap_or(p));
    let full = |k: &str| {
        if parent.is_empty() || parent == "." {
            k.to_string()
        } else {
            format!("{parent}.{k}")
        }
    };
    let here = crate::text::excerpt(&full(key));
    Some(match nearest(key, known.into_iter()) {
        Some(k) => format!("unknown key '{here}' (did you mean '{}'?)", full(k)),
        None => format!("unknown key '{here}'"),
    })
}

fn merge(value: &mut Value, defaults: &Value) {
    if let (Value::Object(v), Value::Object(d)) = (value, defaults) {
        for (key, default) in d {
            match v.get_mut(key) {
                Some(existing) => merge(existing, default),
                None => {
                    v.insert(key.clone(), default.clone());
                }
            }
        }
    }
}

/// A full, validated configuration from a partial JSON object: `method` if given, else the
/// object's own `"method"`; every field left out comes from that method's preset. Refuses text
/// that is not a JSON object, unknown keys (naming the nearest known one), a `"method"` that
/// contradicts `method`, wrong types, out-of-range values and sizes past the memory budget.
pub fn config_from_json(text: &str, method: Option<Method>) -> Result<TrainConfig, TrainError> {
    config_from_value(json_object(text)?, method)
}

/// The JSON object in `text`: refuses text past [`MAX_JSON_BYTES`], text that is not JSON and
/// JSON that is not an object.
pub fn json_object(text: &str) -> Result<Value, TrainError> {
    if text.len() > MAX_JSON_BYTES {
        return Err(TrainError::Config(format!(
            "a configuration of {} bytes is longer than the {MAX_JSON_BYTES} this reads",
            text.len()
        )));
    }
    let value =
        strict_value(text).map_err(|e| TrainError::Config(format!("not valid JSON: {e}")))?;
    if !value.is_object() {
        return Err(TrainError::Config(format!(
            "a training configuration must be a JSON object, got {}",
            kind(&value)
        )));
    }
    Ok(value)
}

/// [`config_from_json`] for a partial configuration already parsed: the one function the CLI
/// (a `--config` file with its options set on top) and the facade both turn a partial
/// configuration into a full one with.
pub fn config_from_value(
    mut value: Value,
    method: Option<Method>,
) -> Result<TrainConfig, TrainError> {
    let Value::Object(given) = &value else {
        return Err(TrainError::Config(format!(
            "a training configuration must be a JSON object, got {}",
            kind(&value)
        )));
    };
    let named = match given.get("method") {
        None => None,
        Some(m) => Some(crate::json::from_value::<Method>(m).map_err(|_| {
            TrainError::Config(format!(
                "'method' must be one of {}, got {m}",
                Method::ALL.map(Method::name).join(", ")
            ))
        })?),
    };
    let method = match (method, named) {
        (Some(a), Some(b)) if a != b => {
            return Err(TrainError::Config(format!(
                "the configuration says method '{}' but '{}' was asked for",
                b.name(),
                a.name()
            )))
        }
        (Some(m), _) | (None, Some(m)) => m,
        (None, None) => {
            return Err(TrainError::Config(
                "the configuration needs a 'method' (one of the presets)".into(),
            ))
        }
    };
    let preset = crate::json::to_value(&TrainConfig::preset(method));
    if let Value::Object(known) = &preset {
        check_keys(given, known, "")?;
    }
    merge(&mut value, &preset);
    value["method"] = crate::json::to_value(&method);
    // The path names the field a wrong type or an out-of-range integer is in.
    let cfg: TrainConfig = crate::json::from_value(&value)
        .map_err(|e| TrainError::Config(format!("{}: {}", e.path, e.message)))?;
    cfg.validate()?;
    Ok(cfg)
}

/// The stage settings `current` with the partial object in `text` set on top (the running
/// trainer's `setStages`): a field the object leaves out keeps its current value, and keys that
/// are unknown or given twice are refused by name, so a misspelt key cannot reset the others.
pub fn stages_from_json(current: &StageConfig, text: &str) -> Result<StageConfig, TrainError> {
    let bad = |m: String| TrainError::Config(format!("stage configuration: {m}"));
    let mut given = strict_value(text).map_err(|e| bad(format!("not valid JSON: {e}")))?;
    let known = crate::json::to_value(current);
    let (Value::Object(g), Value::Object(k)) = (&given, &known) else {
        return Err(bad(format!("must be a JSON object, got {}", kind(&given))));
    };
    check_keys(g, k, "").map_err(|e| match e {
        TrainError::Config(m) => bad(m),
        other => other,
    })?;
    merge(&mut given, &known);
    crate::json::from_value(&given).map_err(|e| bad(format!("{}: {}", e.path, e.message)))
}

/// Fills in the settings of a partial configuration whose defaults follow other settings: the
/// first training track, `track_seed`, is `seed` + 1, and [`Method::Multistage`] switches stage
/// half-way through its `episodes`. The presets hold both for their own seed and episode count;
/// `racer train` fills them after setting its options, so that `--seed` and `--episodes` carry
/// them along. A value the configuration gives (a `null` switch included) is kept.
pub fn fill_dependent_defaults(partial: &mut Value, method: Method) {
    let seed = partial["seed"]
        .as_u64()
        .unwrap_or(0)
        .min(super::schema::MAX_SEED);
    if partial.get("track_seed").is_none() {
        // The next seed, wrapping within the seeds' range (0 to 2^53 − 1).
        partial["track_seed"] = ((seed + 1) & super::schema::MAX_SEED).into();
    }
    let switch_given = partial
        .get("stages")
        .and_then(|s| s.get("stage_switch"))
        .is_some();
    if method == Method::Multistage && !switch_given {
        let episodes = partial["episodes"].as_u64().unwrap_or(0);
        super::schema::set_at(partial, &["stages", "stage_switch"], (episodes / 2).into());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::budget::MEMORY_BUDGET_BYTES;

    fn err(text: &str) -> String {
        config_from_json(text, Some(Method::Sensor))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_partial_object_takes_the_rest_from_the_methods_preset() {
        let cfg = config_from_json(r#"{"episodes": 7}"#, Some(Method::Ensemble)).unwrap();
        let mut want = TrainConfig::preset(Method::Ensemble);
        want.episodes = 7;
        assert_eq!(cfg, want);
        let named = config_from_json(r#"{"method": "laps", "seed": 3}"#, None).unwrap();
        assert_eq!(named.policy, TrainConfig::preset(Method::Laps).policy);
        assert_eq!(named.seed, 3);
    }

    #[test]
    fn what_is_not_an_object_or_not_a_key_is_refused_by_name() {
        for (text, want) in [
            ("5", "must be a JSON object, got a number"),
            ("[]", "must be a JSON object, got an array"),
            ("\"x\"", "must be a JSON object, got a string"),
            ("{", "not valid JSON"),
            (
                r#"{"epsiodes": 5}"#,
                "unknown key 'epsiodes' (did you mean 'episodes'?)",
            ),
            (
                r#"{"policy": {"net": {"batch": 5}}}"#,
                "unknown key 'policy.net.batch' (did you mean 'policy.net.batch_size'?)",
            ),
            (
                r#"{"policy": 5}"#,
                "'policy' must be an object, got a number",
            ),
            (r#"{"episodes": "5"}"#, "invalid type"),
            (r#"{"method": "cnn"}"#, "says method 'cnn' but 'sensor'"),
            (r#"{"method": "fast"}"#, "'method' must be one of"),
        ] {
            let e = err(text);
            assert!(e.contains(want), "{text}: {e}");
        }
        assert!(config_from_json("{}", None)
            .unwrap_err()
            .to_string()
            .contains("needs a 'method'"));
    }

    #[test]
    fn stage_settings_change_only_what_is_given_and_refuse_unknown_keys() {
        let current = TrainConfig::preset(Method::Multistage).stages;
        let capped = stages_from_json(&current, r#"{"speed_cap": 10}"#).unwrap();
        assert_eq!(capped.speed_cap, Some(10.0));
        assert_eq!(capped.stage2_speed_cap, current.stage2_speed_cap);
        assert_eq!(stages_from_json(&current, "{}").unwrap(), current);
        for (text, want) in [
            (
                r#"{"speed_capp": 10}"#,
                "unknown key 'speed_capp' (did you mean 'speed_cap'?)",
            ),
            (
                r#"{"speed_cap": 1, "speed_cap": 2}"#,
                "key 'speed_cap' is given twice",
            ),
            ("[]", "must be a JSON object"),
            (r#"{"f1": {"speed": "fast"}}"#, "f1.speed: invalid type"),
        ] {
            let e = stages_from_json(&current, text).unwrap_err().to_string();
            assert!(e.contains(want), "{text}: {e}");
        }
    }

    #[test]
    fn the_track_seed_follows_the_seed_and_the_switch_the_episodes_unless_given() {
        let mut v = serde_json::json!({"seed": 4, "episodes": 10});
        fill_dependent_defaults(&mut v, Method::Multistage);
        assert_eq!(v["track_seed"], 5);
        assert_eq!(v["stages"]["stage_switch"], 5);
        let preset = TrainConfig::preset(Method::Multistage);
        let mut v = serde_json::json!({"episodes": preset.episodes});
        fill_dependent_defaults(&mut v, Method::Multistage);
        let cfg = config_from_value(v, Some(Method::Multistage)).unwrap();
        assert_eq!(cfg, preset, "the preset's own seed and episodes");
        let mut v =
            serde_json::json!({"seed": 4, "track_seed": 9, "stages": {"stage_switch": null}});
        fill_dependent_defaults(&mut v, Method::Multistage);
        assert_eq!(v["track_seed"], 9);
        assert!(v["stages"]["stage_switch"].is_null());
        let mut v = serde_json::json!({"seed": 4, "episodes": 10});
        fill_dependent_defaults(&mut v, Method::Bootstrap);
        assert!(v.get("stages").is_none(), "one stage");
    }

    #[test]
    fn sizes_past_the_budget_are_refused_with_the_limit() {
        for (text, want) in [
            (
                r#"{"policy": {"net": {"batch_size": 100000000000}}}"#,
                "from 1 to 4096",
            ),
            (
                r#"{"policy": {"net": {"buffer_capacity": 500000000}}}"#,
                "GiB one run may use",
            ),
            (
                r#"{"policy": {"net": {"actor_hidden": [100000, 100000]}}}"#,
                "actor_hidden[0] must be a whole number from 1 to 2048",
            ),
            (
                r#"{"policy": {"net": {"actor_hidden": [8,8,8,8,8,8,8,8,8]}}}"#,
                "at most 8",
            ),
        ] {
            let e = err(text);
            assert!(e.contains(want), "{text}: {e}");
        }
        let e = config_from_json(
            r#"{"pixels": {"replay_capacity": 1000000}}"#,
            Some(Method::Cnn),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("pixels.replay_capacity"), "{e}");
        // Every preset fits.
        for m in Method::ALL {
            let cfg = TrainConfig::preset(m);
            assert!(cfg.memory_estimate().total() < MEMORY_BUDGET_BYTES, "{m:?}");
        }
    }

    #[test]
    fn the_estimate_grows_with_what_it_counts() {
        let base = TrainConfig::preset(Method::Sensor);
        let mut bigger = base.clone();
        bigger.policy.net.buffer_capacity *= 2;
        assert_eq!(
            bigger.memory_estimate().replay,
            2 * base.memory_estimate().replay
        );
        let mut wide = base.clone();
        wide.policy.net.actor_hidden = vec![512];
        assert!(wide.memory_estimate().nets > base.memory_estimate().nets);
        // 7 sensors, 2 actions: (2·7 + 2 + 2) floats per transition.
        assert_eq!(
            base.memory_estimate().replay,
            base.policy.net.buffer_capacity as u64 * 4 * 18
        );
    }
}
