//! Strict JSON for what the facade reads with its own types (a saved run's episode logs): a key
//! given twice is refused (serde_json alone keeps the last), and so is a key the type does not
//! have, named with the nearest key it does have.

use serde::de::{DeserializeOwned, DeserializeSeed, Error as _, MapAccess, SeqAccess, Visitor};
use serde::{Deserializer, Serialize};
use serde_json::{Map, Value};

use super::BadInput;

/// Parses JSON text into a `Value`, refusing an object that names a key twice.
struct NoDuplicates;

impl<'de> DeserializeSeed<'de> for NoDuplicates {
    type Value = Value;

    fn deserialize<D: Deserializer<'de>>(self, de: D) -> Result<Value, D::Error> {
        de.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for NoDuplicates {
    type Value = Value;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("any JSON value")
    }

    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }

    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(Value::from(v))
    }

    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(Value::from(v))
    }

    fn visit_f64<E>(self, v: f64) -> Result<Value, E> {
        Ok(Value::from(v))
    }

    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.to_owned()))
    }

    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element_seed(NoDuplicates)? {
            items.push(item);
        }
        Ok(Value::Array(items))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut object = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if object.contains_key(&key) {
                return Err(A::Error::custom(format!("duplicate key '{key}'")));
            }
            let value = map.next_value_seed(NoDuplicates)?;
            object.insert(key, value);
        }
        Ok(Value::Object(object))
    }
}

/// Edit distance between two keys, for "did you mean".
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

/// The first key of `given` (recursively) that `known` lacks, with the nearest key `known` has
/// there: `known` is what the parsed value serialises back to, so it holds every key the type
/// reads.
fn unknown_key(given: &Value, known: &Value, path: &str) -> Option<(String, Option<String>)> {
    match (given, known) {
        (Value::Object(g), Value::Object(k)) => g.iter().find_map(|(key, value)| {
            let here = if path.is_empty() {
                key.clone()
            } else {
                format!("{path}.{key}")
            };
            match k.get(key) {
                Some(inner) => unknown_key(value, inner, &here),
                None => {
                    // The fewest edits for the keys' length: "batch" is nearer "batch_size"
                    // than "tau", "stage_rewrd" nearer "stage_reward" than "stage".
                    let nearest = k.keys().min_by_key(|n| {
                        let longest = key.chars().count().max(n.chars().count()).max(1);
                        distance(key, n) * 1000 / longest
                    });
                    Some((here, nearest.cloned()))
                }
            }
        }),
        (Value::Array(g), Value::Array(k)) => g
            .iter()
            .zip(k)
            .enumerate()
            .find_map(|(i, (g, k))| unknown_key(g, k, &format!("{path}[{i}]"))),
        _ => None,
    }
}

/// `T` from JSON text, strictly: not JSON, a duplicate key, a wrong type or value, or a key `T`
/// does not have is a one-line message starting with `what`.
pub(crate) fn strict_from_json<T: DeserializeOwned + Serialize>(
    text: &str,
    what: &str,
) -> Result<T, BadInput> {
    let bad = |e: &dyn std::fmt::Display| BadInput(format!("{what}: {e}"));
    let mut de = serde_json::Deserializer::from_str(text);
    let value = NoDuplicates.deserialize(&mut de).map_err(|e| bad(&e))?;
    de.end().map_err(|e| bad(&e))?;
    let parsed: T = serde_path_to_error::deserialize(&value).map_err(|e| {
        let path = e.path().to_string();
        let at = if path == "." {
            String::new()
        } else {
            format!("at {path}: ")
        };
        bad(&format!("{at}{}", e.inner()))
    })?;
    let known = serde_json::to_value(&parsed).map_err(|e| bad(&e))?;
    if let Some((key, nearest)) = unknown_key(&value, &known, "") {
        let hint = nearest.map_or(String::new(), |n| format!(" (did you mean '{n}'?)"));
        return Err(bad(&format!("unknown key '{key}'{hint}")));
    }
    Ok(parsed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::EpisodeLog;

    fn log_json() -> serde_json::Value {
        serde_json::json!({
            "episode": 0, "stage": 1, "stage_reward": 1.5, "f1_terms": [0.0, 0.0, 0.0, 0.0],
            "gym_score": 10.0, "length": 20, "mean_speed": 3.0, "tiles_fraction": 0.1,
            "termination": "TimeLimit", "speed_cap": null, "noise_sigma": 0.1
        })
    }

    fn read(text: &str) -> Result<Vec<EpisodeLog>, String> {
        strict_from_json::<Vec<EpisodeLog>>(text, "logs").map_err(|e| e.0)
    }

    #[test]
    fn logs_read_strictly() {
        let good = serde_json::Value::from(vec![log_json(), log_json()]).to_string();
        assert_eq!(read(&good).expect("reads").len(), 2);
        let mut typo = log_json();
        typo["stage_rewrd"] = typo["stage_reward"].take();
        typo.as_object_mut().expect("object").remove("stage_reward");
        let err = read(&serde_json::Value::from(vec![log_json(), typo]).to_string()).unwrap_err();
        assert!(err.contains("missing field `stage_reward`"), "{err}");
        let mut extra = log_json();
        extra["stage_rewrd"] = 1.into();
        let err = read(&serde_json::Value::from(vec![extra]).to_string()).unwrap_err();
        assert_eq!(
            err,
            "logs: unknown key '[0].stage_rewrd' (did you mean 'stage_reward'?)"
        );
        let twice = good.replacen("\"stage\":1", "\"stage\":1,\"stage\":2", 1);
        assert!(twice.contains("\"stage\":1,\"stage\":2"), "{twice}");
        let err = read(&twice).unwrap_err();
        assert!(
            err.starts_with("logs: duplicate key 'stage' at line 1"),
            "{err}"
        );
        assert!(read("[] []").unwrap_err().contains("trailing characters"));
        assert!(!read("[{]").unwrap_err().contains('\n'));
    }
}
