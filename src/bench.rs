//! The numbers `racer bench` prints, gathered from each module's benchmark function. Time comes
//! in as a closure (seconds), so the same code runs natively and in wasm (`performance.now()`).

use std::convert::Infallible;

use serde_json::{json, Value};

use crate::env::{Action, Env, EnvConfig};
use crate::nn::NnError;
use crate::rng::Rng;

/// Every benchmark's untimed warm-up lasts at least this long: a wasm engine starts in its
/// baseline compiler and swaps in optimised code a while later. With a warm-up of 20 updates
/// alone, the first `benchLearn(4)` in a node process read 5,252 DDPG updates/s and the next
/// two 5,795 and 5,803 (in one Chromium page 5,028–5,276 against 5,703–5,835).
pub const WARMUP_SECONDS: f64 = 0.5;

/// Every benchmark's untimed warm-up: `round` runs at least `min_rounds` times and until
/// [`WARMUP_SECONDS`] have passed on `now`; the first error stops it.
pub(crate) fn warm_up<E>(
    now: &dyn Fn() -> f64,
    min_rounds: usize,
    mut round: impl FnMut() -> Result<(), E>,
) -> Result<(), E> {
    let start = now();
    let mut rounds = 0;
    while rounds < min_rounds || now() - start < WARMUP_SECONDS {
        round()?;
        rounds += 1;
    }
    Ok(())
}

/// Milliseconds per `reset` (track generation with retries, car, reset step), averaged, after
/// [`WARMUP_SECONDS`] of resets.
pub fn bench_reset_ms(seconds: f64, now: &dyn Fn() -> f64) -> f64 {
    let mut env = match Env::new(EnvConfig::default()) {
        Ok(e) => e,
        Err(_) => return f64::NAN,
    };
    // Other seeds than the timed loop's, so that one keeps generating new tracks.
    let mut seed = 1 << 40;
    let Ok(()) = warm_up(now, 0, || -> Result<(), Infallible> {
        env.reset(seed);
        seed += 1;
        Ok(())
    });
    let start = now();
    let mut n = 0u64;
    while now() - start < seconds || n == 0 {
        env.reset(n);
        n += 1;
    }
    (now() - start) * 1000.0 / n as f64
}

/// Env steps per second with the 96×96 observation rendered after every step (random actions,
/// resets included), after [`WARMUP_SECONDS`] of the same.
pub fn bench_env_pixels(seconds: f64, now: &dyn Fn() -> f64) -> f64 {
    let mut env = match Env::new(EnvConfig::default()) {
        Ok(e) => e,
        Err(_) => return f64::NAN,
    };
    let mut rng = Rng::new(11);
    let mut frame = vec![0u8; 96 * 96 * 3];
    let mut run = |steps: u64, env: &mut Env, rng: &mut Rng| {
        for _ in 0..steps {
            if env.is_done() {
                env.reset(rng.next_u64() >> 1);
            }
            let a = Action {
                steer: rng.uniform(-1.0, 1.0),
                gas: rng.uniform(0.0, 1.0),
                brake: rng.uniform(0.0, 0.2),
            };
            let _ = env.step(&[a]);
            let _ = env.observation(0, &mut frame);
        }
    };
    env.reset(0);
    let Ok(()) = warm_up(now, 5, || -> Result<(), Infallible> {
        run(100, &mut env, &mut rng);
        Ok(())
    });
    let start = now();
    let mut n = 0u64;
    while now() - start < seconds {
        run(200, &mut env, &mut rng);
        n += 200;
    }
    n as f64 / (now() - start)
}

/// `racer bench env`: sensor-only and pixel steps per second, reset time.
pub fn bench_env(seconds: f64, now: &dyn Fn() -> f64) -> Value {
    let third = seconds / 3.0;
    json!({
        "env_sensor_steps_per_s": crate::env::bench_env_sensor(third, now).round(),
        "env_pixel_steps_per_s": bench_env_pixels(third, now).round(),
        "reset_ms": (bench_reset_ms(third, now) * 1000.0).round() / 1000.0,
    })
}

/// `racer bench learn`: updates per second of the paper's nets at batch 64, of the laps
/// recipe's TD3 learner, and of the CNN, one thread.
pub fn bench_learn(seconds: f64, now: &dyn Fn() -> f64) -> Result<Value, NnError> {
    let l = crate::rl::bench::bench_learn(seconds * 0.6, now)?;
    let laps = crate::train::TrainConfig::preset(crate::train::Method::Laps);
    let td3 = crate::rl::bench::bench_td3(
        crate::rl::td3::Td3Config {
            ddpg: laps.policy.net.clone(),
            ..crate::rl::td3::Td3Config::default()
        },
        laps.features.dim(),
        seconds * 0.2,
        now,
    )?;
    let cnn = crate::rl::cnn_ddpg::bench_cnn_updates(seconds * 0.2, now)?;
    Ok(json!({
        "ddpg_updates_per_s": l.ddpg_updates_per_s.round(),
        "ensemble5_updates_per_s": l.ensemble5_updates_per_s.round(),
        "laps_td3_updates_per_s": td3.round(),
        "cnn_updates_per_s": (cnn * 100.0).round() / 100.0,
    }))
}
