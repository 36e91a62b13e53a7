//! The memory budget: what a run's replay buffer, nets and episode records take, and the most
//! one run may plan for. [`crate::config::TrainConfig::memory_estimate`] describes a configuration in these terms
//! and its `validate` refuses one past [`MEMORY_BUDGET_BYTES`].

use crate::rl::pixel_replay::PixelReplay;
use crate::rl::DdpgConfig;

/// Most memory one training run may plan for (replay buffers and nets), bytes: 2 GiB natively,
/// 1 GiB in WebAssembly (a browser tab's share).
pub const MEMORY_BUDGET_BYTES: u64 = if cfg!(target_arch = "wasm32") {
    1 << 30
} else {
    2 << 30
};

/// What a configuration's replay and nets take, bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryEstimate {
    /// The replay buffer (transitions or frames).
    pub replay: u64,
    /// Every net with its target, Adam moments and gradients.
    pub nets: u64,
    /// What grows with the episode count and length: one record per episode (the learning
    /// curve) and the episode's path, held for a replay.
    pub episodes: u64,
}

/// Bytes one episode's record takes at most (`train::EpisodeLog`; a test there holds it).
pub const EPISODE_LOG_BYTES: u64 = 160;
/// Bytes one tick of an episode's path takes (x, y, angle), kept for the current episode and
/// the last finished one.
const PATH_TICK_BYTES: u64 = 2 * 12;

/// The records of `episodes` episodes of up to `max_steps` ticks.
pub fn episode_records(episodes: u32, max_steps: u32) -> u64 {
    u64::from(episodes) * EPISODE_LOG_BYTES + u64::from(max_steps) * PATH_TICK_BYTES
}

impl MemoryEstimate {
    /// All together.
    pub fn total(&self) -> u64 {
        self.replay
            .saturating_add(self.nets)
            .saturating_add(self.episodes)
    }
}

fn params(input: usize, hidden: &[usize], output: usize) -> u64 {
    let mut widths = vec![input];
    widths.extend_from_slice(hidden);
    widths.push(output);
    widths
        .windows(2)
        .map(|w| (w[0] as u64 + 1).saturating_mul(w[1] as u64))
        .fold(0u64, u64::saturating_add)
}

/// The CNN baseline: a replay of `replay_capacity` frame transitions; its nets are fixed in
/// size and counted as small.
pub fn frames(replay_capacity: usize) -> MemoryEstimate {
    MemoryEstimate {
        replay: PixelReplay::memory_bytes(replay_capacity).map_or(u64::MAX, |b| b as u64),
        nets: 64 << 20,
        episodes: 0,
    }
}

/// A sensor method: `members` actors, each with `critics` critics, on `state_dim` inputs, and
/// a replay of `net.buffer_capacity` vector transitions.
pub fn vectors(
    net: &DdpgConfig,
    state_dim: usize,
    members: usize,
    critics: usize,
) -> MemoryEstimate {
    let action = 2 * members;
    let per_transition = 4 * (2 * state_dim + action + 2) as u64;
    let replay = (net.buffer_capacity as u64).saturating_mul(per_transition);
    let actor = params(state_dim, &net.actor_hidden, 2);
    let state_out = net.critic_state_hidden.last().copied().unwrap_or(state_dim);
    let critic = params(state_dim, &net.critic_state_hidden, 0).saturating_add(params(
        state_out + action,
        &net.critic_joint_hidden,
        1,
    ));
    // Weights, target, two Adam moments and the gradient: five copies of every parameter.
    let per_member = actor.saturating_add(critic.saturating_mul(critics as u64));
    let nets = per_member
        .saturating_mul(members as u64)
        .saturating_mul(5 * 4);
    MemoryEstimate {
        replay,
        nets,
        episodes: 0,
    }
}

fn gib(bytes: u64) -> String {
    format!("{:.2} GiB", bytes as f64 / f64::from(1u32 << 30))
}

/// Refuses an estimate past [`MEMORY_BUDGET_BYTES`], naming `knob`, the setting to lower.
pub fn check(m: MemoryEstimate, knob: &str) -> Result<(), String> {
    // The batch and the ensemble size have their ranges in the schema (`config::schema`), layer
    // widths and counts in the learner's own check (`rl::ddpg::DdpgConfig::validate`).
    if m.total() > MEMORY_BUDGET_BYTES {
        return Err(format!(
            "this configuration needs about {} (replay {}, nets {}, episode records {}), more than \
             the {} one run may use: lower {knob} or the net sizes",
            gib(m.total()),
            gib(m.replay),
            gib(m.nets),
            gib(m.episodes),
            gib(MEMORY_BUDGET_BYTES),
        ));
    }
    Ok(())
}
