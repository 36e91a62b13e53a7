//! `racer bench learn`'s numbers: updates per second of each learner on one thread, sampling
//! its batches from a replay buffer pre-filled with random transitions, as training does.

use super::{per_second, warm_up};
use crate::config::{Method, TrainConfig};
use crate::nn::cnn::{FRAME_LEN, FRAME_W};
use crate::nn::matmul::requested_macs;
use crate::nn::profile::span;
use crate::nn::NnError;
use crate::rl::ddpg::{Ddpg, DdpgConfig};
use crate::rl::ensemble::{Ensemble, EnsembleConfig};
use crate::rl::pixel_replay::{PixelBatch, PixelReplay, PixelTransition};
use crate::rl::replay::{Batch, ReplayBuffer};
use crate::rl::td3::{Td3, Td3Config};
use crate::rl::UpdateStats;
use crate::rng::Rng;

/// State width of the paper's sensor net (§III-A).
const STATE_DIM: usize = 7;
/// Transitions in the pre-filled replay buffer of the state-vector learners.
const REPLAY_FILL: usize = 10_000;
/// Untimed updates of a state-vector learner first, at least this many, so buffers are sized
/// and caches warm.
const WARMUP_UPDATES: usize = 20;
/// Updates between two readings of the clock.
const UPDATES_PER_ROUND: u64 = 16;
/// Transitions of random frames the CNN samples from.
const PIXEL_REPLAY: usize = 256;
/// The CNN's minibatch (the paper's N).
const PIXEL_BATCH: usize = 64;

/// A replay buffer filled with random transitions of `state_dim` features and `action_dim`
/// action values.
fn random_replay(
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

/// A learner's speed: updates per second, and the multiply-adds one update asks of the matrix
/// products (dense: the zero terms the kernels skip included).
#[derive(Clone, Copy, Debug)]
pub struct LearnerRate {
    pub updates_per_s: f64,
    pub macs_per_update: f64,
}

impl LearnerRate {
    /// The share of a ceiling of `peak_gmac_per_s` this rate reaches, counting every term.
    pub fn of_peak(&self, peak_gmac_per_s: f64) -> f64 {
        self.updates_per_s * self.macs_per_update * 1e-9 / peak_gmac_per_s
    }
}

/// Times `round` (which returns the updates it ran) for `seconds` and counts the products'
/// multiply-adds meanwhile.
fn rate<E>(
    seconds: f64,
    now: &dyn Fn() -> f64,
    mut round: impl FnMut() -> Result<u64, E>,
) -> Result<LearnerRate, E> {
    let before = requested_macs();
    let mut updates = 0;
    let updates_per_s = per_second(seconds, now, || {
        let n = round()?;
        updates += n;
        Ok(n)
    })?;
    Ok(LearnerRate {
        updates_per_s,
        macs_per_update: (requested_macs() - before) as f64 / updates.max(1) as f64,
    })
}

/// Updates per second of a state-vector learner: `update` runs on fresh samples (into `batch`,
/// whose shape is the learner's) of a random replay, timed for `seconds` after the warm-up (at
/// least [`WARMUP_UPDATES`] updates).
fn updates_per_s(
    seconds: f64,
    now: &dyn Fn() -> f64,
    mut batch: Batch,
    seed: u64,
    mut update: impl FnMut(&Batch) -> Result<UpdateStats, NnError>,
) -> Result<LearnerRate, NnError> {
    let mut rng = Rng::new(seed);
    let buf = random_replay(batch.state_dim, batch.action_dim, &mut rng)?;
    let mut step = || -> Result<(), NnError> {
        buf.sample(&mut batch, &mut rng)?;
        span("update", || update(&batch)).map(drop)
    };
    warm_up(now, WARMUP_UPDATES, &mut step)?;
    rate(seconds, now, || {
        (0..UPDATES_PER_ROUND).try_for_each(|_| step())?;
        Ok(UPDATES_PER_ROUND)
    })
}

/// DDPG updates (sample, critic step, actor step, soft updates) per second with the paper's
/// nets at batch 64.
pub fn ddpg_updates_per_s(seconds: f64, now: &dyn Fn() -> f64) -> Result<LearnerRate, NnError> {
    let cfg = DdpgConfig::default();
    let batch = Batch::new(cfg.batch_size, STATE_DIM, 2);
    let mut ddpg = Ddpg::new(cfg, STATE_DIM, 2, 1)?;
    updates_per_s(seconds, now, batch, 0x6265_6e63, |b| ddpg.update(b))
}

/// Updates of the paper's 5-member ensemble (every member) per second, batch 64.
pub fn ensemble5_updates_per_s(
    seconds: f64,
    now: &dyn Fn() -> f64,
) -> Result<LearnerRate, NnError> {
    let cfg = EnsembleConfig::default();
    let batch_size = cfg.ddpg.batch_size;
    let mut ensemble = Ensemble::new(cfg, STATE_DIM, 2)?;
    let batch = Batch::new(batch_size, STATE_DIM, ensemble.replay_action_dim());
    updates_per_s(seconds, now, batch, 0x656e_7335, |b| ensemble.update(b))
}

/// Updates per second of the laps recipe's TD3 learner (its preset's nets and features):
/// critic steps, with the actor and the targets every `policy_delay`-th.
pub fn laps_td3_updates_per_s(seconds: f64, now: &dyn Fn() -> f64) -> Result<LearnerRate, NnError> {
    let laps = TrainConfig::preset(Method::Laps);
    let cfg = Td3Config {
        ddpg: laps.policy.net,
        ..Td3Config::default()
    };
    let state_dim = laps.features.dim();
    let batch = Batch::new(cfg.ddpg.batch_size, state_dim, 2);
    let mut td3 = Td3::new(cfg, state_dim, 2, 1)?;
    updates_per_s(seconds, now, batch, 0x7464_3362, |b| td3.update(b))
}

/// Full pixel DDPG updates per second at batch 64: sampling 3·64 frames from a pixel replay
/// pre-filled with random frames, then [`CnnDdpg::update`](crate::rl::cnn_ddpg::CnnDdpg),
/// what training pays; timed for `seconds` after the warm-up (at least one update).
pub fn cnn_updates_per_s(seconds: f64, now: &dyn Fn() -> f64) -> Result<LearnerRate, NnError> {
    let mut rng = Rng::new(1);
    let mut learner = crate::rl::cnn_ddpg::CnnDdpg::new(DdpgConfig::default(), 1)?;
    let mut replay = PixelReplay::new(PIXEL_REPLAY)?;
    let mut frame = vec![0u8; FRAME_LEN];
    let mut random_frame = |rng: &mut Rng, replay: &mut PixelReplay| {
        // Random rows of a random grey: varied enough that no ReLU pattern is degenerate.
        for row in frame.chunks_exact_mut(FRAME_W * 3) {
            row.fill((rng.next_u64() >> 56) as u8);
        }
        replay.push_frame(&frame)
    };
    let (mut prev, mut cur) = {
        let first = random_frame(&mut rng, &mut replay)?;
        (first, first)
    };
    for _ in 0..PIXEL_REPLAY {
        let next = random_frame(&mut rng, &mut replay)?;
        let mut action = [0.0; 2];
        action
            .iter_mut()
            .for_each(|a| *a = rng.uniform_f32(-1.0, 1.0));
        replay.push(&PixelTransition {
            prev_frame: prev,
            frame: cur,
            next_frame: next,
            prev_action: [0.0, 0.5],
            action,
            reward: rng.uniform_f32(-1.0, 1.0),
            done: false,
        })?;
        (prev, cur) = (cur, next);
    }
    let mut batch = PixelBatch::new(PIXEL_BATCH);
    let mut step = || -> Result<(), NnError> {
        replay.sample(&mut batch, &mut rng)?;
        learner.update(&batch).map(drop)
    };
    warm_up(now, 1, &mut step)?;
    rate(seconds, now, || step().map(|()| 1))
}
