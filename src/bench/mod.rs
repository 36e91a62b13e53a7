//! Every benchmark, native and wasm alike: what `racer bench env|learn|kernels` prints and what the
//! facade's `benchEnv` and `benchLearn` return. Time comes in as a closure (seconds), so the same
//! code runs natively (`Instant`) and in wasm (`Date.now()`); the library itself reads no clock.
//!
//! [`env`] times the environment (sensor steps, rendered steps, resets, renders), [`learn`] the
//! learners' updates, [`kernels`] Adam and the matrix products under them. Both follow the same rule: an untimed `warm_up`, then `per_second`.

pub mod env;
pub mod kernels;
pub mod learn;
pub mod profile;

pub use kernels::bench_kernels;
pub use profile::bench_profile;

use serde_json::{json, Value};

use crate::nn::NnError;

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

/// Every benchmark's timed part: `round` does some work and says how many units (steps,
/// updates, renders) it did; it runs at least once and until `seconds` have passed on `now`.
/// Returns units per second; the first error stops it. The clock is read once per round, since
/// reading it can be slow in browsers.
pub(crate) fn per_second<E>(
    seconds: f64,
    now: &dyn Fn() -> f64,
    mut round: impl FnMut() -> Result<u64, E>,
) -> Result<f64, E> {
    let start = now();
    let mut units = 0u64;
    loop {
        units += round()?;
        let elapsed = now() - start;
        if elapsed >= seconds || !elapsed.is_finite() {
            return Ok(units as f64 / elapsed.max(1e-9));
        }
    }
}

/// `racer bench env`: sensor-only and pixel steps per second, reset time.
pub fn bench_env(seconds: f64, now: &dyn Fn() -> f64) -> Value {
    let third = seconds / 3.0;
    json!({
        "env_sensor_steps_per_s": env::sensor_steps_per_s(third, now).round(),
        "env_pixel_steps_per_s": env::pixel_steps_per_s(third, now).round(),
        "reset_ms": round3(env::reset_ms(third, now)),
    })
}

/// `racer bench learn`: updates per second of the paper's nets at batch 64 (DDPG and the
/// 5-member ensemble), of the laps recipe's TD3 learner, and of the CNN, one thread; with the
/// multiply-adds each update asks of the products, this core's multiply-add ceiling on the
/// kernel path taken (measured in the same call) and the share of it each learner reaches,
/// counting the zero terms the kernels skip as done.
pub fn bench_learn(seconds: f64, now: &dyn Fn() -> f64) -> Result<Value, NnError> {
    let (rows, peak) = with_ceiling(seconds, now, &LEARNERS, |&(_, share, learner)| {
        learner(seconds * share, now)
    })?;
    let mut out = serde_json::Map::new();
    for (name, r) in rows {
        let per_s = if name == "cnn" {
            (r.updates_per_s * 100.0).round() / 100.0
        } else {
            r.updates_per_s.round()
        };
        out.insert(format!("{name}_updates_per_s"), json!(per_s));
        out.insert(
            format!("{name}_macs_per_update"),
            json!(r.macs_per_update.round() as u64),
        );
        out.insert(format!("{name}_of_peak"), json!(round3(r.of_peak(peak))));
    }
    out.insert(
        "peak_gmac_per_s".into(),
        json!((peak * 100.0).round() / 100.0),
    );
    Ok(Value::Object(out))
}

/// Each learner's name and result, and the ceiling in GMAC/s ([`with_ceiling`]).
type WithCeiling<T> = (Vec<(&'static str, T)>, f64);

/// Runs `run` on each of `learners` in turn, and reads this core's multiply-add ceiling
/// (`seconds`/100 a reading) before the first and after each: returns each learner's name and
/// result, and the highest reading (a busy machine only lowers one, so a share errs low).
fn with_ceiling<T>(
    seconds: f64,
    now: &dyn Fn() -> f64,
    learners: &[Learner],
    mut run: impl FnMut(&Learner) -> Result<T, NnError>,
) -> Result<WithCeiling<T>, NnError> {
    let reading = || kernels::peak_gmac_per_s(seconds * 0.01, now);
    let mut peak = reading();
    let mut rows = Vec::new();
    for learner in learners {
        rows.push((learner.0, run(learner)?));
        peak = peak.max(reading());
    }
    Ok((rows, peak))
}

/// A learner's benchmark: its name in [`bench_learn`]'s keys, its share of the time, and it.
type Learner = (
    &'static str,
    f64,
    fn(f64, &dyn Fn() -> f64) -> Result<learn::LearnerRate, NnError>,
);

/// The learners [`bench_learn`] times, in order.
const LEARNERS: [Learner; 4] = [
    ("ddpg", 0.3, learn::ddpg_updates_per_s),
    ("ensemble5", 0.3, learn::ensemble5_updates_per_s),
    ("laps_td3", 0.15, learn::laps_td3_updates_per_s),
    ("cnn", 0.2, learn::cnn_updates_per_s),
];

/// `x` to three decimals, as every benchmark prints its fractions.
pub(crate) fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

/// A clock for tests that advances by `step` seconds at every reading.
#[cfg(test)]
fn ticking(step: f64) -> impl Fn() -> f64 {
    let t = std::cell::Cell::new(0.0);
    move || {
        t.set(t.get() + step);
        t.get()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warm_up_runs_the_minimum_and_until_the_warm_up_time() {
        let mut rounds = 0;
        warm_up(&ticking(1.0), 3, || -> Result<(), ()> {
            rounds += 1;
            Ok(())
        })
        .unwrap();
        assert_eq!(rounds, 3);
        let mut rounds = 0;
        warm_up(&ticking(0.01), 0, || -> Result<(), ()> {
            rounds += 1;
            Ok(())
        })
        .unwrap();
        assert!(rounds >= 49, "{rounds}");
    }

    #[test]
    fn per_second_counts_units_over_the_elapsed_time_and_stops_at_an_error() {
        let rate = per_second(0.5, &ticking(0.25), || -> Result<u64, ()> { Ok(10) }).unwrap();
        assert_eq!(rate, 20.0 / 0.5);
        assert_eq!(
            per_second(9.0, &ticking(1.0), || Err::<u64, _>("no")),
            Err("no")
        );
    }

    #[test]
    fn racer_bench_prints_its_keys_each_a_positive_number() {
        // 0.3 s per reading of the clock: every warm-up and timing ends after its minimum.
        let now = ticking(0.3);
        for (json, want) in [
            (
                bench_env(0.1, &now),
                &[
                    "env_pixel_steps_per_s",
                    "env_sensor_steps_per_s",
                    "reset_ms",
                ][..],
            ),
            (
                bench_learn(0.1, &now).unwrap(),
                &[
                    "cnn_macs_per_update",
                    "cnn_of_peak",
                    "cnn_updates_per_s",
                    "ddpg_macs_per_update",
                    "ddpg_of_peak",
                    "ddpg_updates_per_s",
                    "ensemble5_macs_per_update",
                    "ensemble5_of_peak",
                    "ensemble5_updates_per_s",
                    "laps_td3_macs_per_update",
                    "laps_td3_of_peak",
                    "laps_td3_updates_per_s",
                    "peak_gmac_per_s",
                ],
            ),
        ] {
            let map = json.as_object().unwrap();
            let mut keys: Vec<&str> = map.keys().map(String::as_str).collect();
            keys.sort_unstable();
            assert_eq!(keys, want);
            for (k, v) in map {
                let x = v.as_f64().unwrap_or(f64::NAN);
                assert!(x.is_finite() && x > 0.0, "{k}: {v}");
            }
        }
    }

    #[test]
    fn a_ddpg_update_counts_the_multiply_adds_of_the_paper_nets() {
        // Table III's actor 7 → 64 → 2 and Table IV's critic 7 → 64 → 64, (64 + 2) → 64 → 32 → 1,
        // per sample of the batch of 64, every term counted (zero or not).
        let actor_forward = 7 * 64 + 64 * 2;
        let critic_forward = 7 * 64 + 64 * 64 + 66 * 64 + 64 * 32 + 32;
        // Gradients of the critic's weights, and of its inputs from the top down to the state
        // columns of the action layer and the second layer (the first layer's are not needed).
        let critic_backward = critic_forward + 32 + 64 * 32 + 64 * 64 + 64 * 64;
        // ∂Q/∂a: down to the action columns only.
        let action_gradient = 32 + 64 * 32 + 2 * 64;
        let actor_backward = actor_forward + 64 * 2;
        // Target actor and critic, the critic's step, then the actor's.
        let per_sample = actor_forward
            + critic_forward
            + (critic_forward + critic_backward)
            + (actor_forward + critic_forward + action_gradient + actor_backward);
        let rate = learn::ddpg_updates_per_s(0.1, &ticking(0.3)).unwrap();
        assert_eq!(rate.macs_per_update, (64 * per_sample) as f64);
    }
}
