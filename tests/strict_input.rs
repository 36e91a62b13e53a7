//! Hostile numbers and hostile JSON through the library's readers: every number of a
//! configuration is held to its declared range exactly (integers as integers), keys unknown or
//! given twice are refused with one line naming them, and an agent file's configuration must
//! agree with its weights. Each family has its regressions and a generated case (proptest).
#![cfg(not(target_arch = "wasm32"))]

use ensemble_racer::agent::AgentFile;
use ensemble_racer::config::json::config_from_json;
use ensemble_racer::config::schema::{set_at, FieldSpec, FIELDS, LIMITS, MAX_SEED};
use ensemble_racer::config::Method;
use proptest::prelude::*;
use serde_json::{json, Value};

fn refusal(text: &str, method: Method) -> String {
    match config_from_json(text, Some(method)) {
        Ok(_) => panic!("accepted {text}"),
        Err(e) => e.to_string(),
    }
}

fn agent(name: &str) -> Value {
    let path = format!("{}/www/agents/{name}.json", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn agent_refusal(v: &Value) -> String {
    match AgentFile::from_json(&v.to_string()) {
        Ok(_) => panic!("accepted the agent file"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn numbers_that_once_aborted_hung_or_poisoned_a_run_are_refused_by_path() {
    for (text, want) in [
        (
            r#"{"max_steps": 4294967295}"#,
            "max_steps must be a whole number from 1 to 100000",
        ),
        (
            r#"{"updates_per_step": 4294967295}"#,
            "updates_per_step must be a whole number from 1 to 64",
        ),
        (
            r#"{"crash_replay": {"crash_replay_copies": 4294967295}}"#,
            "crash_replay.crash_replay_copies must be a whole number from 1 to 100",
        ),
        (
            r#"{"noise": {"dt": 1e300}}"#,
            "noise.dt must be from 0.000001 to 1",
        ),
        (r#"{"noise": {"dt": -1}}"#, "noise.dt must be from"),
        (
            r#"{"seed": 9007199254740992}"#,
            "seed must be a whole number from 0 to 9007199254740991, got 9007199254740992",
        ),
        (r#"{"seed": 9007208000000001}"#, "got 9007208000000001"),
        (
            r#"{"episodes": 1000001}"#,
            "episodes must be a whole number from 1 to 1000000",
        ),
        (
            r#"{"track_seed": 18446744073709551615}"#,
            "track_seed must be a whole number",
        ),
        (r#"{"warmup_steps": 1e12}"#, "invalid type"),
        (r#"{"reward_scale": 0}"#, "reward_scale must be from"),
        (
            r#"{"pixels": {"update_every": 0}}"#,
            "pixels.update_every must be a whole number from 1",
        ),
    ] {
        let e = refusal(text, Method::Sensor);
        assert!(e.contains(want), "{text}: {e}");
        assert!(!e.contains('\n'), "{e}");
    }
    // The largest seed is kept exactly, and its track seed wraps inside the range.
    let cfg =
        config_from_json(&format!(r#"{{"seed": {MAX_SEED}}}"#), Some(Method::Sensor)).unwrap();
    assert_eq!(cfg.seed, MAX_SEED);
    // Single-precision fields set to their bound are accepted (0.1 is stored as 0.1f32).
    config_from_json(
        r#"{"policy": {"net": {"actor_lr": 0.1, "tau": 1}}}"#,
        Some(Method::Sensor),
    )
    .unwrap();
}

#[test]
fn keys_given_twice_or_unknown_are_refused_with_the_nearest_known_one() {
    let e = refusal(r#"{"warmup_steps": 5, "warmup_steps": 7}"#, Method::Sensor);
    assert!(e.contains("key 'warmup_steps' is given twice"), "{e}");
    let e = refusal(
        r#"{"stages": {"f1": {"speed": 1, "speed": 2}}}"#,
        Method::Sensor,
    );
    assert!(e.contains("key 'speed' is given twice"), "{e}");
    let e = refusal(r#"{"stages": {"speed_capp": 10}}"#, Method::Bootstrap);
    assert!(
        e.contains("unknown key 'stages.speed_capp' (did you mean 'stages.speed_cap'?)"),
        "{e}"
    );
}

#[test]
fn an_agent_file_refuses_unknown_and_repeated_keys_at_every_level() {
    let base = agent("laps");
    let mut top = base.clone();
    top["comment"] = json!("hi");
    assert!(agent_refusal(&top).contains("unknown key 'comment'"));
    let mut cfg = base.clone();
    cfg["config"]["episodez"] = json!(3);
    let e = agent_refusal(&cfg);
    assert!(
        e.contains("unknown key 'config.episodez' (did you mean 'config.episodes'?)"),
        "{e}"
    );
    let mut layer = base.clone();
    layer["weights"]["actor"]["net"]["layers"][0]["scale"] = json!(2);
    let e = agent_refusal(&layer);
    // Inside the weights (a tagged union, read whole first) the path is not known.
    assert!(
        e.contains("unknown key 'scale' (did you mean 'bias'?)"),
        "{e}"
    );
    // A key given twice: the text has "version" twice (serde refuses a struct field twice).
    let text = base
        .to_string()
        .replacen("\"version\":1", "\"version\":1,\"version\":1", 1);
    let e = AgentFile::from_json(&text).unwrap_err().to_string();
    assert!(e.contains("duplicate field `version`"), "{e}");
}

#[test]
fn an_agent_files_configuration_must_agree_with_its_weights() {
    let mut members = agent("ensemble");
    let held = members["weights"]["members"].as_array().unwrap().len();
    members["config"]["policy"]["ensemble_size"] = json!(held - 2);
    let e = agent_refusal(&members);
    assert!(
        e.contains(&format!(
            "says {} ensemble members but the weights hold {held}",
            held - 2
        )),
        "{e}"
    );
    let mut wide = agent("laps");
    let hidden = wide["config"]["policy"]["net"]["actor_hidden"].clone();
    wide["config"]["policy"]["net"]["actor_hidden"] = json!([128]);
    let e = agent_refusal(&wide);
    assert!(
        e.contains(&format!(
            "says policy.net.actor_hidden [128] but the weights are {hidden}"
        )),
        "{e}"
    );
}

/// A number for a field: inside, at, just past or far past its range, fractional or not.
fn number_for(f: &FieldSpec) -> impl Strategy<Value = Value> {
    let (lo, hi, int) = (f.min, f.max, f.int);
    prop_oneof![
        (lo..=hi).prop_map(move |x| if int {
            Value::from(x.round() as u64)
        } else {
            Value::from(x)
        }),
        Just(Value::from(lo)),
        Just(Value::from(hi)),
        Just(if int {
            Value::from(hi as u64 + 1)
        } else {
            Value::from(hi * 1.5 + 1.0)
        }),
        Just(Value::from(lo - 1.0)),
        any::<u64>().prop_map(Value::from),
        (-1e300f64..1e300).prop_map(Value::from),
        Just(Value::from(hi.floor() + 0.5)),
    ]
}

fn field_and_number() -> impl Strategy<Value = (&'static FieldSpec, Value)> {
    let all: Vec<&'static FieldSpec> = FIELDS.iter().chain(LIMITS).collect();
    prop::sample::select(all).prop_flat_map(|f| (Just(f), number_for(f)))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1024, ..ProptestConfig::default() })]

    /// Any number in any field: a value outside the field's declared range (or fractional
    /// where it is whole) is refused by the field's path; a value accepted is inside it.
    #[test]
    fn a_number_outside_its_declared_range_is_refused_by_path((f, x) in field_and_number(), m in 0usize..7) {
        let method = Method::ALL[m % Method::ALL.len()];
        let mut partial = json!({});
        let v = if f.each { json!([x.clone()]) } else { x.clone() };
        set_at(&mut partial, f.path, v);
        let n = x.as_f64().unwrap();
        let whole = x.as_u64().is_some() || (n.fract() == 0.0 && (0.0..1.8e19).contains(&n));
        let inside = if f.int {
            x.as_u64().is_some_and(|u| u as f64 >= f.min && u <= f.max as u64)
        } else {
            n >= f.min && n <= f.max
        } && !(f.optional && n == 0.0);
        match config_from_json(&partial.to_string(), Some(method)) {
            Ok(cfg) => {
                prop_assert!(inside, "{:?} = {x} accepted", f.path);
                let back = ensemble_racer::json::to_value(&cfg);
                let mut at = &back;
                for k in f.path { at = &at[*k]; }
                if !f.each && f.int {
                    prop_assert_eq!(at.as_u64(), x.as_u64(), "kept exactly");
                }
            }
            Err(e) => {
                let e = e.to_string();
                prop_assert!(!e.contains('\n') && e.len() < 600, "{e}");
                if !inside && (whole || !f.int) {
                    let name = f.path.join(".");
                    prop_assert!(e.contains(&name) || e.contains("invalid type") || e.contains("invalid value"),
                        "{name} = {x}: {e}");
                }
            }
        }
    }

    /// Any key of a real configuration given twice, or misspelt, is refused by name.
    #[test]
    fn a_repeated_or_misspelt_key_is_refused_by_name(pick in 0usize..200, extra in "[a-z]{1,3}", m in 0usize..7) {
        let method = Method::ALL[m % Method::ALL.len()];
        let cfg = ensemble_racer::json::to_value(&ensemble_racer::config::TrainConfig::preset(method));
        let text = cfg.to_string();
        // The `pick`-th key of the text (every `"name":`).
        let keys: Vec<(usize, usize)> = text.match_indices("\":").map(|(end, _)| {
            let start = text[..end].rfind('"').unwrap();
            (start, end + 1)
        }).collect();
        let (start, end) = keys[pick % keys.len()];
        let key = &text[start + 1..end - 1];
        // Repeated: `"key": value` becomes `"key": value, "key": value` by inserting a copy of
        // the key with the method's own name as value would change types; instead the key is
        // given again right before itself with a null value.
        let twice = format!("{}\"{key}\":null,{}", &text[..start], &text[start..]);
        let e = config_from_json(&twice, Some(method)).unwrap_err().to_string();
        prop_assert!(e.contains(&format!("key '{key}' is given twice")), "{e}");
        let misspelt = format!("{}\"{key}{extra}\"{}", &text[..start], &text[end..]);
        let e = config_from_json(&misspelt, Some(method)).unwrap_err().to_string();
        prop_assert!(e.contains(&format!("{key}{extra}'")) && e.contains("unknown key"), "{e}");
    }
}

/// The paths of every object in `v`.
fn objects(v: &Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Object(m) => {
            out.push(path.clone());
            for (k, c) in m {
                path.push(k.clone());
                objects(c, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, c) in a.iter().enumerate().take(3) {
                path.push(i.to_string());
                objects(c, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn at_mut<'a>(v: &'a mut Value, path: &[String]) -> &'a mut Value {
    path.iter().fold(v, |v, k| match v {
        Value::Array(a) => &mut a[k.parse::<usize>().unwrap()],
        other => &mut other[k.as_str()],
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// A key added to any object of a real agent file is refused as unknown, naming it.
    #[test]
    fn a_key_added_anywhere_in_an_agent_file_is_refused(pick in 0usize..1000, key in "[a-z]{3,8}x") {
        let mut a = agent("sensor");
        let mut paths = Vec::new();
        objects(&a, &mut Vec::new(), &mut paths);
        // `summary.evaluation.terminations` is a map (termination → count), not a struct.
        paths.retain(|p| p.last().map(String::as_str) != Some("terminations"));
        let path = paths[pick % paths.len()].clone();
        let target = at_mut(&mut a, &path);
        target[key.as_str()] = json!(1);
        let e = match AgentFile::from_json(&a.to_string()) {
            Ok(_) => return Err(TestCaseError::fail(format!("a key added at {path:?} was accepted"))),
            Err(e) => e.to_string(),
        };
        prop_assert!(e.contains(&format!("{key}'")) && e.contains("unknown key"), "{path:?}: {e}");
        prop_assert!(!e.contains('\n'));
    }
}

#[test]
fn saved_episode_logs_are_read_strictly() {
    use ensemble_racer::config::json::read_strict;
    use ensemble_racer::train::EpisodeLog;
    let log = json!({
        "episode": 0, "stage": 1, "stage_reward": 1.5, "f1_terms": [0.0, 0.0, 0.0, 0.0],
        "gym_score": 10.0, "length": 20, "mean_speed": 3.0, "tiles_fraction": 0.1,
        "termination": "TimeLimit", "speed_cap": null, "noise_sigma": 0.1
    });
    let read = |v: &str| read_strict::<Vec<EpisodeLog>>(v);
    let good = Value::from(vec![log.clone(), log.clone()]).to_string();
    assert_eq!(read(&good).unwrap().len(), 2);
    let mut extra = log.clone();
    extra["stage_rewrd"] = 1.into();
    let e = read(&Value::from(vec![extra]).to_string()).unwrap_err();
    assert_eq!(
        e,
        "unknown key '[0].stage_rewrd' (did you mean '[0].stage_reward'?)"
    );
    let twice = good.replacen("\"stage\":1", "\"stage\":1,\"stage\":2", 1);
    assert!(read(&twice)
        .unwrap_err()
        .contains("duplicate field `stage`"));
    assert!(read("[] []").unwrap_err().contains("trailing characters"));
    assert!(!read("[{]").unwrap_err().contains('\n'));
}
