//! The learning core as wasm on node (`make test-wasm-node`): a few
//! training episodes run, the learning curve moves, and an agent file round-trips exactly.
#![cfg(target_arch = "wasm32")]

use ensemble_racer::agent::AgentFile;
use ensemble_racer::config::Method;
use ensemble_racer::config::TrainConfig;
use ensemble_racer::train::Trainer;
use wasm_bindgen_test::wasm_bindgen_test;

#[wasm_bindgen_test]
fn trains_a_few_episodes_and_round_trips_the_agent() {
    let mut cfg = TrainConfig::preset(Method::Sensor);
    cfg.episodes = 40;
    cfg.warmup_steps = 200;
    cfg.policy.net.buffer_capacity = 20_000;
    let mut t = Trainer::new(cfg).expect("valid config");
    while !t.finished() {
        t.run(2000).expect("training runs");
    }
    let h = t.history();
    assert_eq!(h.len(), 40);
    // The curve moves: the policy after 40 episodes does not produce the episodes of the start.
    let first: Vec<u32> = h[..10].iter().map(|l| l.length).collect();
    let last: Vec<u32> = h[30..].iter().map(|l| l.length).collect();
    assert_ne!(first, last);
    assert!(t.updates() > 0);

    let json = t.agent_file().expect("file").to_json().expect("json");
    let (_, mut loaded) = AgentFile::from_json(&json).expect("loads");
    let mut original = t.policy().clone();
    for k in 0..10 {
        let s: Vec<f32> = (0..7).map(|i| ((i + 3 * k) as f32 * 0.21).cos()).collect();
        assert_eq!(original.act(&s).expect("act"), loaded.act(&s).expect("act"));
    }
}

#[wasm_bindgen_test]
fn wasm_trains_exactly_what_native_trains() {
    use ensemble_racer::train::fingerprint::{reference_fingerprint, REFERENCE_RUNS};
    for (name, expected) in REFERENCE_RUNS {
        assert_eq!(
            reference_fingerprint(name).expect("runs"),
            *expected,
            "{name}"
        );
    }
}
