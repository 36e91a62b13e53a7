//! One handle for a training run of any method: the sensor methods train through
//! [`Trainer`] (state vectors), the CNN baseline through [`PixelTrainer`] (frames). The CLI, the
//! Table V run and the browser facade use this so they never branch on the method themselves.

use super::agent::{AgentFile, Method, Policy, PolicyWeights, TrainingSummary};
use super::eval::Driver;
use super::features::Normalisation;
use super::pixels::PixelTrainer;
use super::stages::StageConfig;
use super::trainer::{EpisodeLog, TrainConfig, Trainer};
use super::TrainError;
use crate::env::Env;

/// A training run in progress, whichever learner it drives.
#[allow(clippy::large_enum_variant)]
pub enum Training {
    /// Sensor, bootstrap, multistage, ensemble (state vectors).
    Vector(Trainer),
    /// The CNN baseline (pixels).
    Pixels(PixelTrainer),
}

impl Training {
    /// Starts a run of `cfg.method`.
    pub fn new(cfg: TrainConfig) -> Result<Training, TrainError> {
        Ok(if cfg.method == Method::Cnn {
            Training::Pixels(PixelTrainer::new(cfg)?)
        } else {
            Training::Vector(Trainer::new(cfg)?)
        })
    }

    /// Continues training a loaded agent under `cfg`. The agent must have been trained with the
    /// same method, backbone and features; anything else is an error naming the mismatch.
    pub fn from_agent(
        cfg: TrainConfig,
        file: &AgentFile,
        policy: Policy,
    ) -> Result<Training, TrainError> {
        let was = &file.config;
        if was.method != cfg.method {
            return Err(TrainError::AgentFile(format!(
                "the agent was trained with method {}, not {}",
                was.method.name(),
                cfg.method.name()
            )));
        }
        if was.features != cfg.features || was.policy.backbone != cfg.policy.backbone {
            return Err(TrainError::AgentFile(format!(
                "the agent uses {:?} features and the {:?} backbone; the run asks for {:?} and {:?}",
                was.features, was.policy.backbone, cfg.features, cfg.policy.backbone
            )));
        }
        file.weights
            .check_fits(cfg.method, &cfg.policy)
            .map_err(TrainError::AgentFile)?;
        // The weights fix the shape: a run that asks for another one would write an agent file
        // whose configuration contradicts its weights.
        let (p, q) = (&was.policy, &cfg.policy);
        let shape = [
            (
                "ensemble_size",
                cfg.method == super::agent::Method::Ensemble && p.ensemble_size != q.ensemble_size,
                format!("{} members", p.ensemble_size),
                format!("{}", q.ensemble_size),
            ),
            (
                "ensemble_weights",
                p.ensemble_weights != q.ensemble_weights,
                format!("{:?} weights", p.ensemble_weights),
                format!("{:?}", q.ensemble_weights),
            ),
            (
                "net.actor_hidden",
                p.net.actor_hidden != q.net.actor_hidden,
                format!("actor layers {:?}", p.net.actor_hidden),
                format!("{:?}", q.net.actor_hidden),
            ),
            (
                "net.critic_state_hidden",
                p.net.critic_state_hidden != q.net.critic_state_hidden,
                format!("critic layers {:?}", p.net.critic_state_hidden),
                format!("{:?}", q.net.critic_state_hidden),
            ),
            (
                "net.critic_joint_hidden",
                p.net.critic_joint_hidden != q.net.critic_joint_hidden,
                format!("joint critic layers {:?}", p.net.critic_joint_hidden),
                format!("{:?}", q.net.critic_joint_hidden),
            ),
        ];
        if let Some((field, _, has, asked)) = shape.iter().find(|s| s.1) {
            return Err(TrainError::AgentFile(format!(
                "the agent has {has}; the run asks for policy.{field} {asked}: drop that setting \
                 (the agent's shape is kept) or train from scratch"
            )));
        }
        Ok(match policy {
            Policy::Cnn(cnn) => Training::Pixels(PixelTrainer::with_learner(cfg, *cnn)?),
            other => Training::Vector(Trainer::with_policy(cfg, other)?),
        })
    }

    /// Runs up to `steps` env steps; returns the episodes that ended.
    pub fn run(&mut self, steps: u32) -> Result<Vec<EpisodeLog>, TrainError> {
        match self {
            Training::Vector(t) => t.run(steps),
            Training::Pixels(t) => t.run(steps),
        }
    }

    /// Runs for `seconds` on the caller's clock.
    pub fn run_for(
        &mut self,
        seconds: f64,
        now: &dyn Fn() -> f64,
    ) -> Result<Vec<EpisodeLog>, TrainError> {
        match self {
            Training::Vector(t) => t.run_for(seconds, now),
            Training::Pixels(t) => t.run_for(seconds, now),
        }
    }

    /// True once every configured episode has run.
    pub fn finished(&self) -> bool {
        match self {
            Training::Vector(t) => t.finished(),
            Training::Pixels(t) => t.finished(),
        }
    }

    /// Raises the episode budget by `more`, so a finished run trains on ("train N more").
    pub fn add_episodes(&mut self, more: u32) -> Result<(), TrainError> {
        match self {
            Training::Vector(t) => t.add_episodes(more),
            Training::Pixels(t) => t.add_episodes(more),
        }
    }

    /// Every finished episode.
    pub fn history(&self) -> &[EpisodeLog] {
        match self {
            Training::Vector(t) => t.history(),
            Training::Pixels(t) => t.history(),
        }
    }

    /// The last finished episode's index and car 0's pose (x, y, angle) after each tick.
    pub fn last_path(&self) -> Option<(u32, &[[f32; 3]])> {
        match self {
            Training::Vector(t) => t.last_path(),
            Training::Pixels(t) => t.last_path(),
        }
    }

    /// The track episode `episode` trains on.
    pub fn track_of(&self, episode: u32) -> crate::env::track::Track {
        crate::env::track::Track::generate(super::trainer::train_track_seed(
            self.config().track_seed,
            episode,
        ))
    }

    /// Episodes finished so far.
    pub fn episodes_done(&self) -> u32 {
        match self {
            Training::Vector(t) => t.episodes_done(),
            Training::Pixels(t) => t.episodes_done(),
        }
    }

    /// True for the CNN baseline, whose policy acts on frames.
    pub fn is_pixels(&self) -> bool {
        matches!(self, Training::Pixels(_))
    }

    /// Env steps so far.
    pub fn total_steps(&self) -> u64 {
        match self {
            Training::Vector(t) => t.total_steps(),
            Training::Pixels(t) => t.total_steps(),
        }
    }

    /// Gradient updates so far.
    pub fn updates(&self) -> u64 {
        match self {
            Training::Vector(t) => t.updates(),
            Training::Pixels(t) => t.updates(),
        }
    }

    /// The environment as it is now, for drawing.
    pub fn env(&self) -> &Env {
        match self {
            Training::Vector(t) => t.env(),
            Training::Pixels(t) => t.env(),
        }
    }

    /// The configuration (with run-time edits).
    pub fn config(&self) -> &TrainConfig {
        match self {
            Training::Vector(t) => t.config(),
            Training::Pixels(t) => t.config(),
        }
    }

    /// Replaces rewards, stage switch and caps from the next tick on.
    pub fn set_stages(&mut self, stages: StageConfig) -> Result<(), TrainError> {
        match self {
            Training::Vector(t) => t.set_stages(stages),
            Training::Pixels(t) => t.set_stages(stages),
        }
    }

    /// The learner as it is now.
    pub fn policy(&self) -> Policy {
        match self {
            Training::Vector(t) => t.policy().clone(),
            Training::Pixels(t) => Policy::Cnn(Box::new(t.learner().clone())),
        }
    }

    /// The agent as a file.
    pub fn agent_file(&self) -> Result<AgentFile, TrainError> {
        match self {
            Training::Vector(t) => t.agent_file(),
            Training::Pixels(t) => {
                let cfg = t.config().clone();
                let norm = Normalisation::for_features(cfg.features);
                Ok(AgentFile::new(
                    cfg,
                    norm,
                    PolicyWeights::Cnn(Box::new(t.agent_weights())),
                    TrainingSummary::from_history(t.history(), t.total_steps(), t.updates()),
                ))
            }
        }
    }

    /// A noise-free driver of the learner as it is now.
    pub fn driver(&self) -> Result<Driver, TrainError> {
        let file = self.agent_file()?;
        Ok(Driver::from_file(&file, self.policy()))
    }
}

/// Most episodes one run may be given, in total, by [`Training::add_episodes`].
pub const MAX_EPISODES: u32 = 1_000_000;

/// `episodes + more`, refused when `more` is 0 or the total passes [`MAX_EPISODES`].
pub(super) fn more_episodes(episodes: u32, more: u32) -> Result<u32, TrainError> {
    match episodes.checked_add(more) {
        Some(total) if more > 0 && total <= MAX_EPISODES => Ok(total),
        _ => Err(TrainError::Config(format!(
            "train 1 to {} more episodes (this run has {episodes}), got {more}",
            MAX_EPISODES.saturating_sub(episodes)
        ))),
    }
}
