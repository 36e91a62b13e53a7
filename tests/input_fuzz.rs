//! Generated hostile input through the library's readers: training configurations (random JSON,
//! with the real keys mixed in) and agent files (a real agent with one field replaced by a
//! random value). Every input is either accepted or refused with a short message; none panics
//! or asks for more memory than the budget.
#![cfg(not(target_arch = "wasm32"))]

use ensemble_racer::agent::AgentFile;
use ensemble_racer::config::budget::MEMORY_BUDGET_BYTES;
use ensemble_racer::config::json::config_from_json;
use ensemble_racer::config::Method;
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
            Ok(cfg) => prop_assert!(cfg.memory_estimate().total() <= MEMORY_BUDGET_BYTES),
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

/// A field of a rollout line: a number in or out of range, a special float, or junk.
fn action_field() -> impl Strategy<Value = String> {
    prop_oneof![
        (-2.0f64..2.0).prop_map(|x| x.to_string()),
        any::<f64>().prop_map(|x| x.to_string()),
        Just("NaN".to_string()),
        Just("inf".to_string()),
        Just("-0".to_string()),
        Just("1e308".to_string()),
        Just(String::new()),
        "[ a-z0-9.eE+-]{0,12}",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

    /// `racer rollout`'s reader: a line is an action inside its ranges exactly when it has three
    /// numbers inside them; anything else is refused with one short line naming the problem.
    #[test]
    fn any_rollout_line_is_an_action_in_range_or_refused_with_a_message(
        fields in proptest::collection::vec(action_field(), 0..6),
        sep in prop_oneof![Just(","), Just(" , "), Just(";")],
    ) {
        use ensemble_racer::env::Action;
        let line = fields.join(sep);
        let numbers: Vec<Option<f64>> = line.split(',').map(|f| f.trim().parse::<f64>().ok()).collect();
        let valid = numbers.len() == 3
            && numbers.iter().zip(Action::RANGES).all(|(x, (_, lo, hi))| x.is_some_and(|x| (lo..=hi).contains(&x)));
        match Action::from_csv(&line) {
            Ok(a) => {
                prop_assert!(valid, "accepted {line:?}");
                for (x, (_, lo, hi)) in [a.steer, a.gas, a.brake].into_iter().zip(Action::RANGES) {
                    prop_assert!((lo..=hi).contains(&x));
                }
            }
            Err(e) => {
                prop_assert!(!valid, "refused {line:?}: {e}");
                prop_assert!(!e.is_empty() && !e.contains('\n') && e.len() < 200, "{e}");
            }
        }
    }
}

/// The learner's settings inside an agent file's weights (not only its training configuration)
/// are bounded: a huge layer there is refused, not allocated.
#[test]
fn huge_nets_inside_an_agent_files_weights_are_refused() {
    let mut v = agent();
    let ddpg = &mut v["weights"]["config"]["ddpg"];
    assert!(ddpg.is_object(), "the fixture is a TD3 agent");
    ddpg["actor_hidden"] = serde_json::json!([1_000_000_000u64, 1_000_000_000u64]);
    let e = AgentFile::from_json(&v.to_string())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(
            "says policy.net.actor_hidden [64] but the weights are [1000000000, 1000000000]"
        ),
        "{e}"
    );
    // With the configuration saying the same, the width's range refuses it.
    v["config"]["policy"]["net"]["actor_hidden"] = serde_json::json!([1_000_000_000u64]);
    let e = AgentFile::from_json(&v.to_string())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("policy.net.actor_hidden[0] must be a whole number from 1 to 2048"),
        "{e}"
    );
}
