//! One training episode: the track it trains on ([`train_track_seed`]), its running sums
//! (`EpisodeSums`: the stage reward, f1 terms, gym score, speed and the car's path) and the
//! log the learning curves plot ([`EpisodeLog`]) and the summary an agent file keeps of them
//! ([`training_summary`]).

use crate::json::{FromJson, ToJson};

use crate::agent::file::TrainingSummary;
use crate::config::stages::{StageConfig, StageReward};
use crate::env::reward::{f1, f2, lap_position, progress_reward};
use crate::env::{Env, Termination};
use crate::rng::Rng;

/// Seeds of training tracks have the top bit set; evaluation seeds given on the command line
/// must be below 2^63, so the two sets never meet.
pub fn train_track_seed(track_seed: u64, episode: u32) -> u64 {
    let mut rng = Rng::derive(track_seed, episode as u64 + 1);
    rng.next_u64() | (1 << 63)
}

/// One finished training episode, as the learning curves plot it.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct EpisodeLog {
    /// 0-based episode index.
    pub episode: u32,
    /// Stage 1 or 2.
    pub stage: u8,
    /// Sum of the stage's shaped reward (f1 or f2) over the episode.
    pub stage_reward: f64,
    /// Sum of each f1 term over the episode: speed, heading, margin, grass (signed, as paid).
    pub f1_terms: [f64; 4],
    /// The unshaped gym score: the sum of the environment's own step rewards.
    pub gym_score: f64,
    /// Ticks until crash or limit.
    pub length: u32,
    /// Mean speed over the episode, m/s.
    pub mean_speed: f64,
    /// Share of the track's tiles visited.
    pub tiles_fraction: f64,
    /// Why it ended.
    pub termination: Termination,
    /// Speed cap in force, m/s.
    pub speed_cap: Option<f64>,
    /// Exploration σ in force.
    pub noise_sigma: f64,
}

/// Summarises a run's history for its agent file.
pub fn training_summary(history: &[EpisodeLog], steps: u64, updates: u64) -> TrainingSummary {
    let tail = &history[history.len().saturating_sub(20)..];
    let mean = |f: &dyn Fn(&EpisodeLog) -> f64| {
        if tail.is_empty() {
            0.0
        } else {
            tail.iter().map(f).sum::<f64>() / tail.len() as f64
        }
    };
    TrainingSummary {
        episodes: history.len() as u32,
        steps,
        updates,
        last20_stage_reward: mean(&|l| l.stage_reward),
        last20_length: mean(&|l| l.length as f64),
        last20_gym_score: mean(&|l| l.gym_score),
        evaluation: None,
    }
}

/// Per-episode running sums.
#[derive(Clone, Debug, Default)]
pub(super) struct EpisodeSums {
    stage_reward: f64,
    f1_terms: [f64; 4],
    gym_score: f64,
    speed: f64,
    /// Ticks so far.
    length: u32,
    /// Car 0's lap position after the last tick, for the progress reward.
    lap_position: f64,
    /// The stage reward of the last tick.
    last_stage_reward: f64,
    /// Tiles car 0 had visited after the last tick.
    visited: usize,
    /// Car 0's pose (x, y, angle) after each tick: the episode's path, for a replay.
    pub(super) path: Vec<[f32; 3]>,
}

impl EpisodeSums {
    /// Empty sums for an episode that starts in `env`'s current state.
    pub(super) fn start(env: &Env) -> EpisodeSums {
        EpisodeSums {
            lap_position: lap_position(env.track(), env.sensors(0)),
            visited: env.visited_count(0),
            // Room for every tick up front: no allocation inside the episode.
            path: Vec::with_capacity(env.config().max_steps as usize),
            ..EpisodeSums::default()
        }
    }

    /// Pays the stage's shaped reward on car 0's post-step sensors, adds the tick to the sums
    /// (f1 terms, the env's own `step_reward`, speed) and returns the stage reward.
    pub(super) fn record(
        &mut self,
        env: &Env,
        stages: &StageConfig,
        reward: StageReward,
        step_reward: f64,
    ) -> f64 {
        let sensors = env.sensors(0);
        let f1 = f1(sensors, &stages.f1);
        let stage_reward = match reward {
            StageReward::F1 => f1.total,
            StageReward::F2 => f2(sensors, &stages.f2).total,
            StageReward::Progress => {
                let to = lap_position(env.track(), sensors);
                let crashed = env.termination().is_crash();
                let visited = env.visited_count(0);
                let new_tiles =
                    visited.saturating_sub(self.visited) as f64 / env.track().len().max(1) as f64;
                self.visited = visited;
                let r = progress_reward(
                    self.lap_position,
                    to,
                    new_tiles,
                    sensors.on_grass,
                    crashed,
                    &stages.progress,
                );
                self.lap_position = to;
                r
            }
        };
        self.stage_reward += stage_reward;
        self.last_stage_reward = stage_reward;
        for (acc, t) in self
            .f1_terms
            .iter_mut()
            .zip([f1.speed, f1.angle, f1.margin, f1.grass])
        {
            *acc += t;
        }
        self.gym_score += step_reward;
        self.speed += sensors.speed;
        self.length += 1;
        let car = env.car(0);
        let p = car.position();
        self.path.push([p.x as f32, p.y as f32, car.angle() as f32]);
        stage_reward
    }

    /// Replaces the stage reward of the tick just recorded with `reward` (a stall is paid as a
    /// crash) and returns it.
    pub(super) fn replace_last(&mut self, reward: f64) -> f64 {
        self.stage_reward += reward - self.last_stage_reward;
        self.last_stage_reward = reward;
        reward
    }

    /// The finished episode's log.
    pub(super) fn log(
        &self,
        episode: u32,
        stage: u8,
        env: &Env,
        termination: Termination,
        speed_cap: Option<f64>,
        noise_sigma: f64,
    ) -> EpisodeLog {
        EpisodeLog {
            episode,
            stage,
            stage_reward: self.stage_reward,
            f1_terms: self.f1_terms,
            gym_score: self.gym_score,
            length: self.length,
            mean_speed: self.speed / self.length.max(1) as f64,
            tiles_fraction: env.visited_count(0) as f64 / env.track().len().max(1) as f64,
            termination,
            speed_cap,
            noise_sigma,
        }
    }
}

#[cfg(test)]
mod record_size {
    #[test]
    fn an_episode_record_fits_what_the_memory_budget_counts_for_it() {
        let bytes = std::mem::size_of::<super::EpisodeLog>() as u64;
        assert!(bytes <= crate::config::budget::EPISODE_LOG_BYTES, "{bytes}");
    }
}
