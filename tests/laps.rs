//! The laps recipe: its preset, the progress reward, the stall limit, action repeat in training
//! and in the driver, and that a short run is deterministic. Nothing here is timed.

use ensemble_racer::agent::{evaluate, AgentFile, Driver, EvalConfig};
use ensemble_racer::config::features::{observe, FeatureSet};
use ensemble_racer::config::preset::{Backbone, Method};
use ensemble_racer::config::stages::StageReward;
use ensemble_racer::config::TrainConfig;
use ensemble_racer::env::reward::{lap_position, progress_reward, ProgressWeights};
use ensemble_racer::env::{Action, Env, EnvConfig, Termination};
use ensemble_racer::train::fingerprint::history_fingerprint;
use ensemble_racer::train::Trainer;

fn small() -> TrainConfig {
    let mut cfg = TrainConfig::preset(Method::Laps);
    cfg.episodes = 4;
    cfg.warmup_steps = 300;
    cfg.policy.net.buffer_capacity = 5_000;
    cfg
}

#[test]
fn the_preset_is_td3_on_track_features_with_the_progress_reward_and_validates() {
    let cfg = TrainConfig::preset(Method::Laps);
    assert_eq!(cfg.policy.backbone, Backbone::Td3);
    assert_eq!(cfg.features, FeatureSet::Track);
    assert_eq!(cfg.stages.stage1_reward, StageReward::Progress);
    assert_eq!(cfg.stages.speed_cap, None, "the recipe drives uncapped");
    assert!(cfg.stall_ticks.is_some());
    assert!(!cfg.lap_is_terminal);
    assert_eq!(cfg.action_repeat, 2);
    cfg.validate().expect("the preset is valid");
    assert_eq!("laps".parse::<Method>(), Ok(Method::Laps));
}

#[test]
fn options_that_contradict_the_recipe_are_refused_by_name() {
    let mut cfg = small();
    cfg.features = FeatureSet::Paper;
    let e = cfg.validate().unwrap_err().to_string();
    assert!(e.contains("track features") && e.contains("paper"), "{e}");
    let mut cfg = small();
    cfg.policy.backbone = Backbone::Ddpg;
    assert!(cfg.validate().unwrap_err().to_string().contains("TD3"));
    let mut cfg = small();
    cfg.action_repeat = 0;
    assert!(cfg
        .validate()
        .unwrap_err()
        .to_string()
        .contains("action_repeat"));
    cfg.action_repeat = 9;
    assert!(cfg.validate().is_err());
    let mut cfg = small();
    cfg.stall_ticks = Some(0);
    assert!(cfg
        .validate()
        .unwrap_err()
        .to_string()
        .contains("stall_ticks"));
    let mut cfg = small();
    cfg.stages.progress.crash = f64::NAN;
    assert!(cfg
        .validate()
        .unwrap_err()
        .to_string()
        .contains("progress.crash"));
}

#[test]
fn a_lap_of_progress_pays_the_lap_weight_and_reversing_costs() {
    let w = ProgressWeights::default();
    // Ten ticks that each advance a tenth of the lap, across the start line.
    let positions: Vec<f64> = (0..=10).map(|i| (0.95 + i as f64 / 10.0) % 1.0).collect();
    let total: f64 = positions
        .windows(2)
        .map(|p| progress_reward(p[0], p[1], 0.1, false, false, &w))
        .sum();
    assert!(
        (total - (w.lap + w.tiles - 10.0 * w.tick)).abs() < 1e-9,
        "{total}"
    );
    assert!(progress_reward(0.30, 0.29, 0.0, false, false, &w) < -w.tick);
    assert_eq!(progress_reward(0.3, 0.4, 0.1, false, true, &w), -w.crash);
    // A skipped tile costs its share of `tiles`.
    let skipped = progress_reward(0.3, 0.4, 0.09, false, false, &w);
    let touched = progress_reward(0.3, 0.4, 0.1, false, false, &w);
    assert!((touched - skipped - 0.01 * w.tiles).abs() < 1e-9);
    let on_grass = ProgressWeights { grass: 2.0, ..w };
    let d = progress_reward(0.3, 0.4, 0.0, false, false, &on_grass)
        - progress_reward(0.3, 0.4, 0.0, true, false, &on_grass);
    assert!((d - 2.0).abs() < 1e-12);
}

#[test]
fn lap_position_grows_as_the_car_drives_forward() {
    let mut env = Env::new(EnvConfig::default()).unwrap();
    env.reset(4);
    let mut last = lap_position(env.track(), env.sensors(0));
    let mut gained = 0.0;
    let mut raw = vec![0.0; FeatureSet::Track.dim()];
    for _ in 0..300 {
        // Pure pursuit of the centre-line point 10 m ahead (the track features' second pair).
        observe(&env, 0, FeatureSet::Track, &mut raw);
        let steer = (0.2 * raw[13] as f64).clamp(-1.0, 1.0);
        let gas = if env.sensors(0).speed < 20.0 {
            0.3
        } else {
            0.0
        };
        let a = Action {
            steer,
            gas,
            brake: 0.0,
        };
        env.step(&[a]).unwrap();
        let now = lap_position(env.track(), env.sensors(0));
        let d = now - last;
        assert!(d > -1e-4, "lap position went back by {d}");
        gained += d;
        last = now;
    }
    assert!(gained > 0.05, "{gained}");
    assert!(!env.sensors(0).on_grass);
    // The car frame's forward speed is about what the speed sensor reads.
    observe(&env, 0, FeatureSet::Track, &mut raw);
    assert!((raw[7] as f64 - env.sensors(0).speed).abs() < 0.05 * env.sensors(0).speed + 0.1);
}

#[test]
fn a_car_that_makes_no_progress_stalls_out_of_training() {
    let mut cfg = small();
    cfg.episodes = 1;
    cfg.stall_ticks = Some(40);
    // A cap of 1 cm/s: the car creeps a few centimetres and reaches no tile beyond its first.
    cfg.stages.speed_cap = Some(0.01);
    let mut t = Trainer::new(cfg.clone()).unwrap();
    let logs = t.run(2000).unwrap();
    assert_eq!(logs[0].termination, Termination::Stalled);
    assert!(
        logs[0].length >= 40 && logs[0].length < 100,
        "{}",
        logs[0].length
    );
    // Paid as a crash: the episode's reward ends with −crash.
    assert!(logs[0].stage_reward <= -cfg.stages.progress.crash + 10.0);
    cfg.stall_ticks = None;
    let mut t = Trainer::new(cfg).unwrap();
    assert_eq!(t.run(2000).unwrap()[0].termination, Termination::TimeLimit);
}

#[test]
fn a_short_run_is_deterministic_and_its_agent_drives_with_the_same_repeat() {
    let mut cfg = small();
    cfg.action_repeat = 2;
    let run = |cfg: &TrainConfig| {
        let mut t = Trainer::new(cfg.clone()).unwrap();
        while !t.finished() {
            t.run(500).unwrap();
        }
        t
    };
    let a = run(&cfg);
    let b = run(&cfg);
    assert!(a.updates() > 0, "the run learned");
    assert_eq!(
        history_fingerprint(a.history()),
        history_fingerprint(b.history())
    );
    // One decision per two ticks: half as many updates as steps after the warm-up (±1 decision
    // per episode for an odd length).
    let decisions = (a.total_steps() - cfg.warmup_steps as u64) as f64 / 2.0;
    assert!((a.updates() as f64 - decisions).abs() <= cfg.episodes as f64 + 1.0);

    let file = a.agent_file().unwrap();
    let (file, policy) = AgentFile::from_json(&ensemble_racer::json::to_string(&file)).unwrap();
    let mut driver = Driver::from_file(&file, policy);
    assert_eq!(driver.action_repeat, 2);
    let mut env = Env::new(EnvConfig::default()).unwrap();
    env.reset(7);
    // Moving, so that every tick's state differs.
    for _ in 0..30 {
        env.step(&[Action {
            steer: 0.0,
            gas: 1.0,
            brake: 0.0,
        }])
        .unwrap();
    }
    let mut outs = Vec::new();
    for _ in 0..6 {
        let (action, out) = driver.act(&env, 0).unwrap();
        outs.push(out);
        env.step(&[action]).unwrap();
    }
    assert_eq!(outs[0], outs[1]);
    assert_eq!(outs[2], outs[3]);
    assert_ne!(outs[1], outs[2], "a new decision two ticks after the first");
    let report = evaluate(
        &mut driver,
        &EvalConfig {
            episodes: 2,
            grass_terminates: false,
            ..EvalConfig::default()
        },
    )
    .unwrap();
    assert_eq!(report.episodes, 2);
}
