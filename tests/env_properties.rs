//! Properties of long random runs, bad input and determinism.
#![cfg(not(target_arch = "wasm32"))]

use core::f64::consts::PI;

use ensemble_racer::env::consts::*;
use ensemble_racer::env::{
    rollout_hash, Action, Env, EnvConfig, EnvError, Termination, ROLLOUT_HASH_GOLDEN,
};
use ensemble_racer::rng::Rng;
use proptest::prelude::*;

fn random_action(rng: &mut Rng) -> Action {
    // Half the time within the nominal box, half far outside it (gym does not clip).
    if rng.next_f64() < 0.5 {
        Action {
            steer: rng.uniform(-1.0, 1.0),
            gas: rng.uniform(0.0, 1.0),
            brake: rng.uniform(0.0, 0.5),
        }
    } else {
        Action {
            steer: rng.uniform(-5.0, 5.0),
            gas: rng.uniform(-2.0, 3.0),
            brake: rng.uniform(-1.0, 2.0),
        }
    }
}

/// Checks every invariant after each step of `episodes` random episodes with `num_cars` cars.
fn random_runs(num_cars: usize, episodes: u64, rng_seed: u64) {
    let cfg = EnvConfig {
        num_cars,
        ..EnvConfig::default()
    };
    let mut env = Env::new(cfg).expect("config");
    let mut rng = Rng::new(rng_seed);
    for episode in 0..episodes {
        env.reset(rng_seed * 1000 + episode);
        let n = env.track().len();
        let mut sums = vec![0.0; num_cars];
        let mut visited: Vec<usize> = (0..num_cars).map(|i| env.visited_count(i)).collect();
        let mut hints = vec![0usize; num_cars];
        loop {
            let actions: Vec<Action> = (0..num_cars).map(|_| random_action(&mut rng)).collect();
            let out = env.step(&actions).expect("step");
            for i in 0..num_cars {
                let car = env.car(i);
                let s = env.sensors(i);
                assert!(car.position().is_finite() && car.velocity().is_finite());
                assert!(car.angle().is_finite() && car.angular_velocity().is_finite());
                assert!(car.speed() <= 100.0 + 1e-9, "speed {}", car.speed());
                assert!(out.rewards[i].is_finite());
                assert!(s.to_array().iter().all(|x| x.is_finite()));
                assert!((0.0..2.0 * PI).contains(&s.car_angle));
                assert!(s.angle_difference > -PI && s.angle_difference <= PI);
                assert_eq!(s.driving_backward, s.angle_difference.abs() > PI / 2.0);
                assert!(
                    (s.distance_to_left + s.distance_to_right - 2.0 * TRACK_WIDTH).abs() < 1e-9
                );
                // The fast nearest-point search is exactly brute force.
                assert_eq!(s.nearest_point, env.track().nearest_point(car.position()));
                hints[i] = s.nearest_point;
                // Strictly inside a road polygon ⇒ not on grass.
                if env.track().on_road_or_kerb(car.position()) {
                    assert!(!s.on_grass);
                }
                // Tiles pay once: the visited count only grows, by what the reward says.
                let now = env.visited_count(i);
                assert!(now >= visited[i] && now <= n);
                if out.rewards[i] != CRASH_REWARD {
                    let expected_tiles = if env.steps() == 1 {
                        now
                    } else {
                        now - visited[i]
                    };
                    assert!(out.rewards[i] + 0.1 >= -1e-9);
                    if num_cars == 1 {
                        let paid = (out.rewards[i] + 0.1) * n as f64 / 1000.0;
                        assert!((paid - expected_tiles as f64).abs() < 1e-6);
                    }
                    sums[i] += out.rewards[i];
                } else {
                    // The replaced step's own reward still went into gym's total.
                    sums[i] = env.total_reward(i);
                }
                visited[i] = now;
            }
            if out.done {
                assert_ne!(out.termination, Termination::Running);
                break;
            }
            assert!(env.steps() < 1000);
        }
        for (i, sum) in sums.iter().enumerate() {
            assert!((sum - env.total_reward(i)).abs() < 1e-6, "car {i}");
        }
        assert!(env.step(&vec![Action::default(); num_cars]).is_err());
    }
}

#[test]
fn long_random_runs_keep_every_invariant_one_car() {
    random_runs(1, 12, 1);
}

#[test]
fn long_random_runs_keep_every_invariant_four_cars() {
    random_runs(4, 4, 2);
}

#[test]
fn random_cars_never_end_up_inside_each_other() {
    let cfg = EnvConfig {
        num_cars: 8,
        ..EnvConfig::default()
    };
    let mut env = Env::new(cfg).expect("config");
    env.reset(3);
    let mut rng = Rng::new(4);
    for _ in 0..1000 {
        let actions: Vec<Action> = (0..8).map(|_| random_action(&mut rng)).collect();
        if env.step(&actions).expect("step").done {
            break;
        }
        for i in 0..8 {
            for j in i + 1..8 {
                let d = env.car(i).position().distance(env.car(j).position());
                // Hull origins closer than ~1 m would mean one car drove into another.
                assert!(d > 1.0, "cars {i} and {j} are {d} m apart");
            }
        }
    }
}

#[test]
fn the_scripted_rollout_hash_is_golden_and_repeatable() {
    let a = rollout_hash(7, 5000);
    assert_eq!(a, rollout_hash(7, 5000));
    assert_eq!(a, ROLLOUT_HASH_GOLDEN, "got {a:#018x}");
    assert_ne!(rollout_hash(8, 500), rollout_hash(7, 500));
}

#[test]
fn same_seed_same_episode_across_resets() {
    let mut env = Env::new(EnvConfig::default()).expect("config");
    let run = |env: &mut Env| {
        env.reset(11);
        let mut rng = Rng::new(3);
        (0..300)
            .map(|_| {
                let out = env.step(&[random_action(&mut rng)]).expect("step");
                (env.car(0).position(), out.rewards[0])
            })
            .collect::<Vec<_>>()
    };
    let first = run(&mut env);
    env.reset(12);
    assert_eq!(first, run(&mut env));
}

#[test]
fn bad_configs_are_errors_with_actionable_messages() {
    let err = |num_cars, max_steps| {
        Env::new(EnvConfig {
            num_cars,
            max_steps,
            ..EnvConfig::default()
        })
        .expect_err("must fail")
    };
    assert_eq!(err(0, 1000), EnvError::NoCars);
    assert_eq!(err(9, 1000), EnvError::TooManyCars { requested: 9 });
    assert_eq!(err(1, 0), EnvError::ZeroMaxSteps);
    assert!(err(9, 1000).to_string().contains("at most 8"));
    for n in 1..=MAX_CARS {
        assert!(Env::new(EnvConfig {
            num_cars: n,
            ..EnvConfig::default()
        })
        .is_ok());
    }
}

#[test]
fn bad_actions_are_errors_naming_the_car_and_channel() {
    let mut env = Env::new(EnvConfig {
        num_cars: 2,
        ..EnvConfig::default()
    })
    .expect("config");
    assert_eq!(
        env.step(&[Action::default()]),
        Err(EnvError::WrongActionCount {
            expected: 2,
            got: 1
        })
    );
    for (channel, bad) in [
        ("steer", f64::NAN),
        ("gas", f64::INFINITY),
        ("brake", -f64::INFINITY),
    ] {
        let mut actions = [Action::default(); 2];
        match channel {
            "steer" => actions[1].steer = bad,
            "gas" => actions[1].gas = bad,
            _ => actions[1].brake = bad,
        }
        let e = env.step(&actions).expect_err("must fail");
        assert!(matches!(e, EnvError::NonFiniteAction { car: 1, channel: c, .. } if c == channel));
        assert!(e.to_string().contains("car 1") && e.to_string().contains(channel));
    }
    // Nothing moved: rejected steps do not advance the env.
    assert_eq!(env.steps(), 0);
    assert!(env.check_car(2).is_err() && env.check_car(1).is_ok());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Any finite action, however large, keeps the state finite and capped.
    #[test]
    fn any_finite_action_is_safe(
        seed in 0u64..1000,
        actions in prop::collection::vec(
            (prop::num::f64::NORMAL | prop::num::f64::ZERO | prop::num::f64::SUBNORMAL,
             prop::num::f64::NORMAL | prop::num::f64::ZERO,
             prop::num::f64::NORMAL | prop::num::f64::ZERO),
            1..200),
    ) {
        let mut env = Env::new(EnvConfig::default()).expect("config");
        env.reset(seed);
        for (steer, gas, brake) in actions {
            let out = env.step(&[Action { steer, gas, brake }]).expect("finite action");
            let car = env.car(0);
            prop_assert!(car.position().is_finite() && car.speed() <= 100.0 + 1e-9);
            prop_assert!(car.steer_angle().abs() <= STEER_LIMIT + ANGULAR_SLOP + 0.06 + 1e-12);
            prop_assert!(out.rewards[0].is_finite());
            if out.done {
                break;
            }
        }
    }
}
