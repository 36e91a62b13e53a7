//! The run cache and the laps row.

#[test]
fn a_cached_run_is_reused_only_for_the_configuration_it_was_trained_with() {
    use super::cache::{load_cached_run, save_run};
    use super::{train_and_evaluate, variants};
    use crate::agent::EvalConfig;
    let dir = std::env::temp_dir().join(format!("racer-cache-{}", std::process::id()));
    let mut v = variants(2).into_iter().find(|v| v.key == "sensor").unwrap();
    v.config.warmup_steps = 50;
    v.config.policy.net.buffer_capacity = 2_000;
    let eval = EvalConfig {
        episodes: 2,
        ..EvalConfig::default()
    };
    let run = train_and_evaluate(&v, 0, &eval, &|| 0.0).unwrap();
    save_run(&dir, &v.key, &run).unwrap();
    let back = load_cached_run(&dir, &v, 0, &eval)
        .unwrap()
        .expect("the same run");
    assert_eq!(back.eval.avg_length, run.eval.avg_length);
    // Other episodes, another evaluation, a truncated agent file: never reused.
    let mut longer = v.clone();
    longer.config.episodes = 3;
    let e = load_cached_run(&dir, &longer, 0, &eval).unwrap_err();
    assert!(e.contains("another configuration"), "{e}");
    let other_eval = EvalConfig {
        episodes: 3,
        ..eval.clone()
    };
    assert!(load_cached_run(&dir, &v, 0, &other_eval)
        .unwrap_err()
        .contains("other settings"));
    let agent = dir.join("runs").join("sensor-seed0.agent.json");
    let text = std::fs::read_to_string(&agent).unwrap();
    std::fs::write(&agent, &text[..text.len() / 2]).unwrap();
    let e = load_cached_run(&dir, &v, 0, &eval).unwrap_err();
    assert!(e.contains("not the agent it was saved with"), "{e}");
    assert!(load_cached_run(&dir, &v, 1, &eval).unwrap().is_none());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Two writers of one job interleaved without the lock: A's agent, B's agent, B's record, A's
/// record. What is left, A's record beside B's agent, is not used by either configuration.
#[test]
fn a_record_beside_another_runs_agent_is_not_cached() {
    use super::cache::{agent_path, load_cached_run, record_text, run_cache_path, save_run};
    use super::{run_config, train_and_evaluate, variants};
    use crate::agent::EvalConfig;
    let dir = std::env::temp_dir().join(format!("racer-cache-mixed-{}", std::process::id()));
    let mut short = variants(2).into_iter().find(|v| v.key == "sensor").unwrap();
    short.config.warmup_steps = 50;
    short.config.policy.net.buffer_capacity = 2_000;
    let mut long = short.clone();
    long.config.episodes = 3;
    let eval = EvalConfig {
        episodes: 1,
        ..EvalConfig::default()
    };
    let a = train_and_evaluate(&short, 0, &eval, &|| 0.0).unwrap();
    let b = train_and_evaluate(&long, 0, &eval, &|| 0.0).unwrap();
    save_run(&dir, "sensor", &a).unwrap();
    let record = run_cache_path(&dir, "sensor", 0);
    std::fs::write(agent_path(&record), &b.agent_json).unwrap();
    let e = load_cached_run(&dir, &short, 0, &eval).unwrap_err();
    assert!(e.contains("not the agent it was saved with"), "{e}");
    assert!(!e.contains('\n'), "{e}");
    let e = load_cached_run(&dir, &long, 0, &eval).unwrap_err();
    assert!(e.contains("another configuration"), "{e}");
    // B's record beside A's agent: the same.
    let b_record = record_text(&b, &run_config(&long, 0)).unwrap();
    std::fs::write(&record, &b_record).unwrap();
    std::fs::write(agent_path(&record), &a.agent_json).unwrap();
    for v in [&short, &long] {
        assert!(load_cached_run(&dir, v, 0, &eval).is_err());
    }
    // B's whole pair is B's run, for B's configuration only.
    std::fs::write(agent_path(&record), &b.agent_json).unwrap();
    let back = load_cached_run(&dir, &long, 0, &eval).unwrap().unwrap();
    assert_eq!(back.history.len(), 3);
    assert_eq!(back.agent_json, b.agent_json);
    assert!(load_cached_run(&dir, &short, 0, &eval).is_err());
    // A record of the first format (no hashes) is never used; one digit changed is damage.
    let mut first: serde_json::Value = serde_json::from_str(&b_record).unwrap();
    for field in ["format", "record_sha256", "agent_sha256", "config"] {
        first.as_object_mut().unwrap().remove(field);
    }
    std::fs::write(&record, first.to_string()).unwrap();
    let e = load_cached_run(&dir, &long, 0, &eval).unwrap_err();
    assert!(e.contains("older racer"), "{e}");
    let damaged = b_record.replacen("\"length\":", "\"length\":1", 1);
    std::fs::write(&record, damaged).unwrap();
    let e = load_cached_run(&dir, &long, 0, &eval).unwrap_err();
    assert!(e.contains("damaged"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_laps_row_keeps_its_best_validated_agent_and_caches_by_the_validation() {
    use super::cache::{load_cached_run, save_run};
    use super::{train_and_evaluate, variants, KeepBest};
    use crate::agent::{evaluate, AgentFile, Driver, EvalConfig};
    let dir = std::env::temp_dir().join(format!("racer-laps-cache-{}", std::process::id()));
    let budget = |key: &str| {
        let all = variants(400);
        all.iter().find(|v| v.key == key).unwrap().config.episodes
    };
    assert_eq!(
        (budget("sensor"), budget("cnn"), budget("laps")),
        (400, 250, 1000)
    );
    let mut v = variants(2).into_iter().find(|v| v.key == "laps").unwrap();
    assert_eq!(v.config.episodes, 5, "2.5 × the paper rows' episodes");
    assert_eq!(v.track_seed_base, 1, "racer train's track seed S + 1");
    v.config.warmup_steps = 50;
    v.config.policy.net.buffer_capacity = 2_000;
    v.keep_best = Some(KeepBest {
        every: 2,
        episodes: 1,
        seed_start: 1_000_000,
    });
    let eval = EvalConfig {
        episodes: 2,
        ..EvalConfig::default()
    };
    let run = train_and_evaluate(&v, 0, &eval, &|| 0.0).unwrap();
    assert_eq!(run.history.len(), 5);
    assert_eq!(run.keep_best, v.keep_best);
    // The file shipped is the agent that was evaluated.
    let (file, policy) = AgentFile::from_json(&run.agent_json).unwrap();
    let again = evaluate(&mut Driver::from_file(&file, policy), &eval).unwrap();
    assert_eq!(again.avg_gym_score, run.eval.avg_gym_score);
    save_run(&dir, &v.key, &run).unwrap();
    assert!(load_cached_run(&dir, &v, 0, &eval).unwrap().is_some());
    let mut other = v.clone();
    other.keep_best = Some(KeepBest {
        every: 3,
        ..v.keep_best.unwrap()
    });
    let e = load_cached_run(&dir, &other, 0, &eval).unwrap_err();
    assert!(e.contains("another validation"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
