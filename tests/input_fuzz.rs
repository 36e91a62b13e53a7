//! Generated hostile input through the library's readers: training configurations (random JSON,
//! with the real keys mixed in) and agent files (a real agent with one field replaced by a
//! random value). Every input is either accepted or refused with a short message; none panics
//! or asks for more memory than the budget.
#![cfg(not(target_arch = "wasm32"))]

use ensemble_racer::train::config::{config_from_json, memory_estimate, MEMORY_BUDGET_BYTES};
use ensemble_racer::train::{AgentFile, Method};
use proptest::prelude::*;
use serde_json::Value;

const KEYS: &[&str] = &[
    "method",
    "episodes",
    "seed",
    "policy",
    "net",
    "batch_size",
    "buffer_capacity",
    "actor_hidden",
    "critic_state_hidden",
    "ensemble_size",
    "backbone",
    "stages",
    "speed_cap",
    "noise",
    "sigma",
    "pixels",
    "replay_capacity",
    "features",
    "action_repeat",
    "stall_ticks",
    "max_steps",
    "x",
];

fn leaf() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        any::<i64>().prop_map(Value::from),
        any::<u64>().prop_map(Value::from),
        (-1e15f64..1e15).prop_map(Value::from),
        prop_oneof![
            Just("sensor"),
            Just("laps"),
            Just("cnn"),
            Just("td3"),
            Just(""),
            Just("∞")
        ]
        .prop_map(Value::from),
        "[a-z]{0,12}".prop_map(Value::from),
    ]
}

fn json() -> impl Strategy<Value = Value> {
    leaf().prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::vec((prop::sample::select(KEYS), inner), 0..6).prop_map(|kv| {
                Value::Object(kv.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
            }),
        ]
    })
}

/// Replaces the leaf at the `pick`-th position (in a walk of `v`) with `new`.
fn replace_leaf(v: &mut Value, pick: &mut usize, new: &Value) -> bool {
    match v {
        Value::Object(m) => m.values_mut().any(|c| replace_leaf(c, pick, new)),
        Value::Array(a) => a.iter_mut().any(|c| replace_leaf(c, pick, new)),
        leaf => {
            if *pick == 0 {
                *leaf = new.clone();
                true
            } else {
                *pick -= 1;
                false
            }
        }
    }
}

fn agent() -> Value {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/www/agents/laps.json"))
            .expect("the pretrained laps agent");
    serde_json::from_str(&text).expect("JSON")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn any_json_config_is_accepted_within_budget_or_refused_with_a_message(v in json(), m in 0usize..7) {
        let method = Method::ALL.get(m).copied();
        match config_from_json(&v.to_string(), method) {
            Ok(cfg) => prop_assert!(memory_estimate(&cfg).total() <= MEMORY_BUDGET_BYTES),
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(!msg.is_empty() && msg.len() < 600, "{msg}");
                prop_assert!(!msg.contains('\n'), "one line: {msg}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn an_agent_file_with_any_field_replaced_is_read_or_refused(pick in 0usize..20_000, new in leaf()) {
        let mut a = agent();
        let mut at = pick;
        replace_leaf(&mut a, &mut at, &new);
        if let Err(e) = AgentFile::from_json(&a.to_string()) {
            let msg = e.to_string();
            prop_assert!(!msg.is_empty() && msg.len() < 600, "{msg}");
        }
    }
}
