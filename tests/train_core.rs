//! Integration tests of the learning core: configuration checks, the chunked trainer, agent files
//! and evaluation.

use ensemble_racer::agent::{evaluate, AgentFile, Driver, EvalConfig};
use ensemble_racer::config::Method;
use ensemble_racer::config::{TrainConfig, TrainError};
use ensemble_racer::nn::kernel_path;
use ensemble_racer::nn::matmul::{KernelPath, KERNELS_VAR};
use ensemble_racer::train::Trainer;

fn small(method: Method) -> TrainConfig {
    let mut cfg = TrainConfig::preset(method);
    cfg.episodes = 6;
    cfg.warmup_steps = 50;
    cfg.policy.net.buffer_capacity = 5_000;
    cfg.policy.ensemble_size = 2;
    if method == Method::Multistage {
        cfg.stages.stage_switch = Some(3);
    }
    cfg
}

fn err(cfg: TrainConfig) -> String {
    match Trainer::new(cfg) {
        Ok(_) => panic!("config was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_configs_are_refused_with_a_reason() {
    let mut cfg = small(Method::Sensor);
    cfg.episodes = 0;
    assert!(err(cfg).contains("episodes"));
    let mut cfg = small(Method::Sensor);
    cfg.policy.net.actor_lr = f32::NAN;
    assert!(err(cfg).contains("actor_lr"));
    let mut cfg = small(Method::Sensor);
    cfg.policy.net.batch_size = 0;
    assert!(err(cfg).contains("batch_size"));
    let mut cfg = small(Method::Ensemble);
    cfg.policy.ensemble_size = 9;
    assert!(err(cfg).contains("ensemble_size"));
    let mut cfg = small(Method::Multistage);
    cfg.stages.stage_switch = Some(10);
    assert!(err(cfg).contains("stage switch"));
    let mut cfg = small(Method::Bootstrap);
    cfg.stages.speed_cap = Some(-1.0);
    assert!(err(cfg).contains("speed_cap"));
    let mut cfg = small(Method::Sensor);
    cfg.stages.f1.speed = f64::NAN;
    assert!(Trainer::new(cfg).is_err(), "NaN reward weight accepted");
}

#[test]
fn chunks_add_up_to_the_configured_episodes_and_are_deterministic() {
    for method in [Method::Sensor, Method::Multistage, Method::Ensemble] {
        let mut a = Trainer::new(small(method)).unwrap();
        let mut logs = Vec::new();
        while !a.finished() {
            logs.extend(a.run(97).unwrap());
        }
        assert_eq!(logs.len(), 6, "{method:?}");
        assert_eq!(a.episodes_done(), 6);
        assert!(logs
            .iter()
            .all(|l| l.length >= 1 && l.mean_speed.is_finite()));
        if method == Method::Multistage {
            assert_eq!(logs[2].stage, 1);
            assert_eq!(logs[3].stage, 2);
        }
        // The same config gives the same run, however it is chunked.
        let mut b = Trainer::new(small(method)).unwrap();
        while !b.finished() {
            b.run(1000).unwrap();
        }
        assert_eq!(a.history(), b.history(), "{method:?}");
        assert!(a.updates() > 0);
    }
}

#[test]
fn agent_files_round_trip_exactly_and_reject_damage() {
    let mut t = Trainer::new(small(Method::Bootstrap)).unwrap();
    t.run(400).unwrap();
    let json = t.agent_file().unwrap().to_json().unwrap();
    let (file, policy) = AgentFile::from_json(&json).unwrap();
    let (_, mut again) = AgentFile::from_json(&file.to_json().unwrap()).unwrap();
    let mut original = t.policy().clone();
    let mut loaded = policy;
    for k in 0..20 {
        let s: Vec<f32> = (0..7).map(|i| ((i * 7 + k) as f32 * 0.37).sin()).collect();
        let a = original.act(&s).unwrap();
        assert_eq!(a, loaded.act(&s).unwrap());
        assert_eq!(a, again.act(&s).unwrap());
    }
    // Truncated.
    let err = AgentFile::from_json(&json[..json.len() / 2]).unwrap_err();
    assert!(matches!(err, TrainError::AgentFile(_)), "{err}");
    // Another file format.
    let err = AgentFile::from_json(r#"{"hello": 1}"#).unwrap_err();
    assert!(
        err.to_string().contains("not an ensemble-racer agent"),
        "{err}"
    );
    // Another version.
    let err =
        AgentFile::from_json(&json.replacen("\"version\":1", "\"version\":99", 1)).unwrap_err();
    assert!(err.to_string().contains("version 99"), "{err}");
    // A method whose learner does not match the weights.
    let err = AgentFile::from_json(&json.replacen(
        "\"method\":\"bootstrap\"",
        "\"method\":\"ensemble\"",
        1,
    ))
    .unwrap_err();
    assert!(err.to_string().contains("ensemble"), "{err}");
    // A wrong-shape weight matrix: drop one number from the first long weight list.
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    fn first_long_array(v: &mut serde_json::Value) -> Option<&mut Vec<serde_json::Value>> {
        match v {
            serde_json::Value::Array(a) => {
                if a.len() > 100 {
                    Some(a)
                } else {
                    a.iter_mut().find_map(first_long_array)
                }
            }
            serde_json::Value::Object(o) => o.values_mut().find_map(first_long_array),
            _ => None,
        }
    }
    first_long_array(&mut v["weights"]).unwrap().pop();
    assert!(AgentFile::from_json(&v.to_string()).is_err());
}

#[test]
fn divergence_stops_with_the_episode_named() {
    let mut cfg = small(Method::Sensor);
    cfg.reward_scale = 1e37;
    cfg.policy.net.critic_lr = 0.1;
    cfg.episodes = 50;
    let mut t = Trainer::new(cfg).unwrap();
    let err = loop {
        match t.run(500) {
            Err(e) => break e,
            Ok(_) if t.finished() => panic!("expected divergence"),
            Ok(_) => {}
        }
    };
    assert!(err.to_string().contains("diverged in episode"), "{err}");
}

#[test]
fn evaluation_reports_the_table_v_metrics() {
    let mut t = Trainer::new(small(Method::Sensor)).unwrap();
    while !t.finished() {
        t.run(1000).unwrap();
    }
    let file = t.agent_file().unwrap();
    let mut driver = Driver::from_file(&file, t.policy().clone());
    let cfg = EvalConfig {
        episodes: 3,
        ..EvalConfig::default()
    };
    let r = evaluate(&mut driver, &cfg).unwrap();
    assert_eq!(r.episodes, 3);
    assert_eq!(r.per_episode.len(), 3);
    let mean_len = r.per_episode.iter().map(|e| e.length as f64).sum::<f64>() / 3.0;
    assert!((r.avg_length - mean_len).abs() < 1e-9);
    assert!(r.insight.speed_vs_gas.total() as f64 >= mean_len * 3.0 - 1e-9);
    assert!(EvalConfig {
        episodes: 0,
        ..cfg.clone()
    }
    .validate()
    .is_err());
    assert!(EvalConfig {
        seed_start: u64::MAX,
        ..cfg
    }
    .validate()
    .is_err());
}

#[test]
fn every_reference_run_is_pinned() {
    use ensemble_racer::train::fingerprint::{reference_fingerprint, REFERENCE_RUNS};
    // Run with RACER_KERNELS (as the test below does), the products take that path.
    let forced = std::env::var(KERNELS_VAR).unwrap_or_default();
    if !forced.trim().is_empty() {
        assert_eq!(kernel_path(), forced.trim());
    }
    let got: Vec<(&str, u64)> = REFERENCE_RUNS
        .iter()
        .map(|(name, _)| (*name, reference_fingerprint(name).unwrap()))
        .collect();
    let shown: Vec<String> = got
        .iter()
        .map(|(n, f)| format!("(\"{n}\", 0x{f:016x})"))
        .collect();
    assert_eq!(
        got,
        REFERENCE_RUNS,
        "this build's fingerprints: {}",
        shown.join(", ")
    );
}

/// The pinned runs once more on every kernel path this machine has: this test binary runs
/// `every_reference_run_is_pinned` again with `RACER_KERNELS` naming each path (the path is
/// chosen once per process).
#[test]
fn every_reference_run_is_pinned_on_every_kernel_path() {
    let paths = KernelPath::supported_paths();
    assert!(paths.contains(&KernelPath::Reference));
    for path in paths {
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "every_reference_run_is_pinned",
                "--test-threads",
                "1",
            ])
            .env(KERNELS_VAR, path.name())
            .output()
            .expect("the test binary runs");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && text.contains("1 passed"),
            "{}: {text}{}",
            path.name(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// Trains `t` until it has finished `episodes` episodes.
fn train_until(t: &mut Trainer, episodes: u32) {
    while t.episodes_done() < episodes {
        t.run(1).unwrap();
    }
}

#[test]
fn a_saved_run_resumes_after_its_episodes_on_the_tracks_it_would_have_used() {
    let mut original = Trainer::new(small(Method::Bootstrap)).unwrap();
    train_until(&mut original, 3);
    let json = original.agent_file().unwrap().to_json().unwrap();
    let history = original.history().to_vec();
    let (file, policy) = AgentFile::from_json(&json).unwrap();
    let mut resumed = Trainer::resume(&file, policy, history.clone()).unwrap();
    assert_eq!(resumed.episodes_done(), 3);
    assert_eq!(resumed.total_steps(), original.total_steps());
    assert_eq!(resumed.updates(), original.updates());
    assert_eq!(resumed.history(), &history[..]);
    train_until(&mut original, 6);
    resumed.run(1).unwrap();
    // Episode 3 starts on the original run's fourth track, not on its first.
    let start = resumed.env().track().start().0;
    assert!(start.distance(original.track_of(3).start().0) < 1e-9);
    assert!(start.distance(original.track_of(0).start().0) > 1.0);
    train_until(&mut resumed, 6);
    assert!(resumed.finished());
    let (a, b) = (&original.history()[3..], &resumed.history()[3..]);
    assert_eq!(b.iter().map(|l| l.episode).collect::<Vec<_>>(), [3, 4, 5]);
    // The exploration σ goes on decaying from where it had got to.
    assert_eq!(
        a.iter().map(|l| l.noise_sigma).collect::<Vec<_>>(),
        b.iter().map(|l| l.noise_sigma).collect::<Vec<_>>()
    );
    assert_eq!(resumed.agent_file().unwrap().summary.episodes, 6);
}

#[test]
fn a_saved_run_whose_logs_do_not_fit_its_agent_is_refused() {
    let mut t = Trainer::new(small(Method::Sensor)).unwrap();
    train_until(&mut t, 3);
    let file = t.agent_file().unwrap();
    let history = t.history().to_vec();
    let resume = |file: &AgentFile, history: &[_]| {
        let policy = AgentFile::from_json(&file.to_json().unwrap()).unwrap().1;
        match Trainer::resume(file, policy, history.to_vec()) {
            Ok(_) => panic!("a mismatched save was accepted"),
            Err(e) => e.to_string(),
        }
    };
    let m = resume(&file, &history[..2]);
    assert!(
        m.contains("logs (2) do not match its agent file's episode count (3)"),
        "{m}"
    );
    let mut shuffled = history.clone();
    shuffled.swap(0, 1);
    assert!(resume(&file, &shuffled).contains("not the run's, in order"));
    let mut short = file.clone();
    short.config.episodes = 2;
    assert!(resume(&short, &history).contains("more than the 2 it was given"));
    let mut few_steps = file.clone();
    few_steps.summary.steps = 5;
    assert!(resume(&few_steps, &history).contains("fewer than its episodes'"));
}
