//! gym's reward and termination rules (docs/env.md §5, §8) through the public `Env` API.

use ensemble_racer::env::consts::*;
use ensemble_racer::env::{Action, Env, EnvConfig, EnvError, Termination};

fn env_with(cfg: EnvConfig, seed: u64) -> Env {
    let mut env = Env::new(cfg).expect("valid config");
    env.reset(seed);
    env
}

fn single(seed: u64) -> Env {
    env_with(EnvConfig::default(), seed)
}

const IDLE: Action = Action {
    steer: 0.0,
    gas: 0.0,
    brake: 0.0,
};

#[test]
fn the_first_real_step_pays_the_two_reset_tiles() {
    for seed in 0..30 {
        let mut env = single(seed);
        let n = env.track().len() as f64;
        // The reset step put the rear wheels on tile 0 and the front wheels on tile 1 (§5.2).
        assert_eq!(env.visited_count(0), 2, "seed {seed}");
        assert!(env.tile_touched()[0] && env.tile_touched()[1]);
        assert_eq!(env.steps(), 0);
        assert!((env.time_s() - DT).abs() < 1e-15);
        let out = env.step(&[IDLE]).expect("step");
        assert!(
            (out.rewards[0] - (2000.0 / n - 0.1)).abs() < 1e-9,
            "seed {seed}: {}",
            out.rewards[0]
        );
        assert!(!out.done);
        // Standing still, each later step costs exactly the 0.1 penalty.
        let out = env.step(&[IDLE]).expect("step");
        assert!((out.rewards[0] + 0.1).abs() < 1e-9);
    }
}

/// A pure-pursuit driver on the look-ahead features: steer towards the centre line 12 m ahead,
/// hold `target_speed`.
fn pursue(env: &Env, car: usize, target_speed: f64) -> Action {
    let s = env.sensors(car);
    let [ahead] = s.lookahead(env.track(), &[12.0]);
    let steer = (1.5 * ahead.lateral_m / ahead.forward_m.max(1.0)).clamp(-1.0, 1.0);
    let (gas, brake) = if s.speed < target_speed {
        (0.5, 0.0)
    } else {
        (0.0, 0.1)
    };
    Action { steer, gas, brake }
}

#[test]
fn driving_a_lap_pays_every_tile_once_and_ends_the_episode() {
    let cfg = EnvConfig {
        max_steps: 10_000,
        ..EnvConfig::default()
    };
    for seed in [1, 2, 3] {
        let mut env = env_with(cfg.clone(), seed);
        let n = env.track().len();
        let mut sum = 0.0;
        let mut last_visited = env.visited_count(0);
        let out = loop {
            let out = env.step(&[pursue(&env, 0, 20.0)]).expect("step");
            sum += out.rewards[0];
            let visited = env.visited_count(0);
            assert!(visited >= last_visited);
            // Each step reward is −0.1 plus 1000/N per newly visited tile (2 extra in step 1).
            let paid = out.rewards[0] + 0.1;
            let newly = if env.steps() == 1 {
                visited
            } else {
                visited - last_visited
            };
            assert!((paid - newly as f64 * 1000.0 / n as f64).abs() < 1e-9);
            last_visited = visited;
            if out.done {
                break out;
            }
        };
        assert_eq!(out.termination, Termination::AllTilesVisited, "seed {seed}");
        assert_eq!(env.visited_count(0), n);
        assert!(env.tile_touched().iter().all(|&t| t));
        let expected = 1000.0 - 0.1 * env.steps() as f64;
        assert!((env.total_reward(0) - expected).abs() < 1e-6);
        assert!((sum - env.total_reward(0)).abs() < 1e-6);
        assert!(matches!(
            env.step(&[IDLE]),
            Err(EnvError::EpisodeDone {
                termination: Termination::AllTilesVisited
            })
        ));
    }
}

/// Holds the start heading at about 40 m/s, so the car leaves the road and then the playfield.
fn straight_on(env: &Env, car: usize) -> Action {
    let start = env.track().points[0].beta;
    let error = ensemble_racer::env::sensors::wrap_pi(start - env.car(car).angle());
    let fast = env.car(car).speed() > 40.0;
    Action {
        steer: (-2.0 * error).clamp(-1.0, 1.0),
        gas: if fast { 0.0 } else { 0.5 },
        brake: 0.0,
    }
}

#[test]
fn leaving_the_playfield_pays_minus_100_and_ends_the_episode() {
    let mut env = single(4);
    let mut sum_before = 0.0;
    let out = loop {
        let out = env.step(&[straight_on(&env, 0)]).expect("step");
        if out.done {
            break out;
        }
        sum_before += out.rewards[0];
    };
    assert_eq!(out.termination, Termination::OutOfBounds);
    assert_eq!(out.rewards[0], CRASH_REWARD);
    let p = env.car(0).position();
    assert!(p.x.abs() > PLAYFIELD || p.y.abs() > PLAYFIELD);
    // gym does not add the −100 to its cumulative reward: the total is the sum before plus the
    // last step's ordinary reward (−0.1 on grass).
    assert!((env.total_reward(0) - (sum_before - 0.1)).abs() < 1e-9);
    assert!(env.step(&[IDLE]).is_err());
}

#[test]
fn with_grass_terminates_the_first_grass_step_pays_minus_100() {
    let cfg = EnvConfig {
        grass_terminates: true,
        ..EnvConfig::default()
    };
    let mut env = env_with(cfg, 4);
    // Standing still on the start line is on the road (the start sits on the edge between tiles
    // 0 and 1; see sensors::EDGE_TOLERANCE_M).
    for _ in 0..5 {
        assert!(!env.step(&[IDLE]).expect("step").done);
    }
    let out = loop {
        let out = env.step(&[straight_on(&env, 0)]).expect("step");
        if out.done {
            break out;
        }
        assert!(!env.sensors(0).on_grass);
    };
    assert_eq!(out.termination, Termination::Grass);
    assert_eq!(out.rewards[0], CRASH_REWARD);
    assert!(env.sensors(0).on_grass);
}

#[test]
fn the_time_limit_truncates_at_max_steps() {
    let mut env = single(5);
    for k in 1..=1000 {
        let out = env.step(&[IDLE]).expect("step");
        assert_eq!(out.done, k == 1000, "step {k}");
        if k == 1000 {
            assert_eq!(out.termination, Termination::TimeLimit);
        }
    }
    let cfg = EnvConfig {
        max_steps: 3,
        ..EnvConfig::default()
    };
    let mut env = env_with(cfg, 5);
    for _ in 0..2 {
        assert!(!env.step(&[IDLE]).expect("step").done);
    }
    assert_eq!(
        env.step(&[IDLE]).expect("step").termination,
        Termination::TimeLimit
    );
    // reset starts over.
    env.reset(6);
    assert!(!env.is_done());
    assert_eq!(env.steps(), 0);
    assert!(env.step(&[IDLE]).is_ok());
}

#[test]
fn several_cars_share_tiles_and_each_pays_its_own_start_tiles() {
    for num_cars in 2..=MAX_CARS {
        let cfg = EnvConfig {
            num_cars,
            ..EnvConfig::default()
        };
        let mut env = env_with(cfg, 8);
        assert_eq!(env.num_cars(), num_cars);
        let totals: Vec<f64> = (0..num_cars).map(|i| env.total_reward(i)).collect();
        let out = env.step(&vec![IDLE; num_cars]).expect("step");
        assert_eq!(out.rewards.len(), num_cars);
        for (i, total) in totals.iter().enumerate() {
            // The reset step's tiles (shared between cars of a row where they overlap) surface in
            // the first real step, minus the penalty.
            assert!(env.visited_count(i) >= 1);
            assert!((out.rewards[i] - (total - 0.1)).abs() < 1e-9);
            assert!(*total > 0.0);
        }
    }
}

#[test]
fn one_car_leaving_ends_the_multi_car_episode_for_all() {
    let cfg = EnvConfig {
        num_cars: 2,
        ..EnvConfig::default()
    };
    let mut env = env_with(cfg, 9);
    let out = loop {
        let out = env.step(&[straight_on(&env, 0), IDLE]).expect("step");
        if out.done {
            break out;
        }
    };
    assert_eq!(out.termination, Termination::OutOfBounds);
    assert_eq!(out.rewards[0], CRASH_REWARD);
    assert!((out.rewards[1] + 0.1).abs() < 1e-9);
    assert!(env.is_done());
}
