//! `racer bench`'s learning benchmark: updates per second of DDPG and of the 5-member ensemble
//! with the paper's nets at batch 64, on one thread. The clock is passed in (`now`, seconds) so
//! the same code runs natively and in wasm, where `std::time` is unavailable.

use super::ddpg::{Ddpg, DdpgConfig};
use super::ensemble::{Ensemble, EnsembleConfig};
use super::replay::{Batch, ReplayBuffer};
use super::td3::{Td3, Td3Config};
use crate::bench::warm_up;
use crate::nn::NnError;
use crate::rng::Rng;

/// Measured learning throughput.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BenchLearn {
    /// DDPG updates (sample + critic step + actor step + soft updates) per second.
    pub ddpg_updates_per_s: f64,
    /// Ensemble updates (all 5 members) per second.
    pub ensemble5_updates_per_s: f64,
}

/// State width of the paper's sensor net (§III-A).
const STATE_DIM: usize = 7;
/// Transitions in the pre-filled replay buffer.
const REPLAY_FILL: usize = 10_000;
/// Untimed updates first, at least this many, so buffers are sized and caches warm.
const WARMUP_UPDATES: usize = 20;

/// A replay buffer filled with random transitions of the given widths.
fn random_replay(action_dim: usize, rng: &mut Rng) -> Result<ReplayBuffer, NnError> {
    random_replay_of(STATE_DIM, action_dim, rng)
}

/// A replay buffer filled with random transitions of `state_dim` features.
fn random_replay_of(
    state_dim: usize,
    action_dim: usize,
    rng: &mut Rng,
) -> Result<ReplayBuffer, NnError> {
    let mut buf = ReplayBuffer::new(REPLAY_FILL, state_dim, action_dim)?;
    let mut s = vec![0.0f32; state_dim];
    let mut s2 = vec![0.0f32; state_dim];
    let mut a = vec![0.0f32; action_dim];
    for _ in 0..REPLAY_FILL {
        s.iter_mut().for_each(|v| *v = rng.uniform_f32(-1.0, 1.0));
        s2.iter_mut().for_each(|v| *v = rng.uniform_f32(-1.0, 1.0));
        a.iter_mut().for_each(|v| *v = rng.uniform_f32(-1.0, 1.0));
        buf.push(&s, &a, rng.uniform_f32(-1.0, 1.0), &s2, false)?;
    }
    Ok(buf)
}

/// Runs `update` on fresh samples for about `seconds` after an untimed warm-up (at least
/// [`WARMUP_UPDATES`] updates and [`crate::bench::WARMUP_SECONDS`]); returns updates/s.
fn time_updates(
    seconds: f64,
    now: &dyn Fn() -> f64,
    buf: &ReplayBuffer,
    batch: &mut Batch,
    rng: &mut Rng,
    update: &mut dyn FnMut(&Batch) -> Result<(), NnError>,
) -> Result<f64, NnError> {
    warm_up(now, WARMUP_UPDATES, || {
        buf.sample(batch, rng)?;
        update(batch)
    })?;
    let start = now();
    let mut count = 0u64;
    loop {
        // Check the clock every 16 updates: reading it can be slow in browsers.
        for _ in 0..16 {
            buf.sample(batch, rng)?;
            update(batch)?;
        }
        count += 16;
        let elapsed = now() - start;
        if elapsed >= seconds {
            return Ok(count as f64 / elapsed.max(1e-9));
        }
    }
}

/// Measures DDPG and 5-member-ensemble updates per second, timing each for half of
/// `seconds_budget` (each also runs its untimed warm-up first).
pub fn bench_learn(seconds_budget: f64, now: &dyn Fn() -> f64) -> Result<BenchLearn, NnError> {
    let half = (seconds_budget / 2.0).max(0.0);
    let mut rng = Rng::new(0x6265_6e63);
    let cfg = DdpgConfig::default();

    let mut ddpg = Ddpg::new(cfg.clone(), STATE_DIM, 2, 1)?;
    let buf = random_replay(2, &mut rng)?;
    let mut batch = Batch::new(cfg.batch_size, STATE_DIM, 2);
    let ddpg_updates_per_s = time_updates(half, now, &buf, &mut batch, &mut rng, &mut |b| {
        ddpg.update(b).map(|_| ())
    })?;

    let mut ensemble = Ensemble::new(EnsembleConfig::default(), STATE_DIM, 2)?;
    let width = ensemble.replay_action_dim();
    let buf = random_replay(width, &mut rng)?;
    let mut batch = Batch::new(cfg.batch_size, STATE_DIM, width);
    let ensemble5_updates_per_s = time_updates(half, now, &buf, &mut batch, &mut rng, &mut |b| {
        ensemble.update(b).map(|_| ())
    })?;

    Ok(BenchLearn {
        ddpg_updates_per_s,
        ensemble5_updates_per_s,
    })
}

/// TD3 updates per second (critic steps, with the actor and targets every `policy_delay`-th) of
/// `cfg`'s nets over `state_dim` features, timed for `seconds` after the usual warm-up: the
/// laps recipe's learner when given its preset.
pub fn bench_td3(
    cfg: Td3Config,
    state_dim: usize,
    seconds: f64,
    now: &dyn Fn() -> f64,
) -> Result<f64, NnError> {
    let mut rng = Rng::new(0x7464_3362);
    let mut batch = Batch::new(cfg.ddpg.batch_size, state_dim, 2);
    let mut td3 = Td3::new(cfg, state_dim, 2, 1)?;
    let buf = random_replay_of(state_dim, 2, &mut rng)?;
    time_updates(seconds, now, &buf, &mut batch, &mut rng, &mut |b| {
        td3.update(b).map(|_| ())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `cargo test --release --lib rl::bench -- --ignored --nocapture` prints the throughput,
    /// by the wall clock and by this thread's CPU time (Linux), since the build machine is shared.
    #[test]
    #[ignore]
    fn print_learning_throughput() {
        let t0 = std::time::Instant::now();
        let wall = move || t0.elapsed().as_secs_f64();
        let r = bench_learn(6.0, &wall).unwrap();
        println!("wall clock: {r:?}");
        let cpu = || {
            std::fs::read_to_string("/proc/thread-self/schedstat")
                .ok()
                .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
                .map_or(f64::NAN, |ns| ns * 1e-9)
        };
        if cpu().is_finite() {
            for _ in 0..3 {
                let r = bench_learn(4.0, &cpu).unwrap();
                println!("thread CPU time: {r:?}");
            }
        }
        assert!(r.ddpg_updates_per_s > 0.0 && r.ensemble5_updates_per_s > 0.0);
    }
}
