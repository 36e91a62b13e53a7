//! What a training run is: [`TrainConfig`] (one-line doc per field, validated against
//! [`crate::config::schema`]), the method catalogue ([`Method`], the learner's [`Backbone`] and
//! [`EnsembleWeights`], [`PolicyConfig`]) and each method's preset, the paper's settings
//! (§III, Table V) or the laps recipe's. A method is a preset: a new idea that is only new
//! settings is a new arm of [`TrainConfig::preset`]. Reading a configuration from JSON lives in
//! [`crate::config::json`].

use crate::json::{FromJson, ToJson};

use super::bootstrap::CrashReplay;
use super::budget::{self, MemoryEstimate};
use super::error::TrainError;
use super::features::FeatureSet;
pub use super::schema::{MAX_ACTION_REPEAT, MAX_ENSEMBLE, MAX_EPISODES};
use super::stages::{StageConfig, StageReward};
use crate::rl::noise::OuConfig;
use crate::rl::pixel_replay::DEFAULT_PIXEL_REPLAY_CAPACITY;
use crate::rl::DdpgConfig;

/// The methods of the paper's Table V, and the project's own lap-driving recipe.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ToJson, FromJson)]
#[json(rename_all = "lowercase")]
pub enum Method {
    /// Sensor-net DDPG baseline (§III-A).
    Sensor,
    /// Sensor net + crash replay + speed cap (§III-B).
    Bootstrap,
    /// Bootstrapping + two reward stages (§III-C).
    Multistage,
    /// Bootstrapping + MADDPG-style ensemble (§III-D).
    Ensemble,
    /// CNN baseline on pixels (§III-A, Tables I–II).
    Cnn,
    /// The project's lap-driving recipe (not the paper's; docs/methods.md): TD3 on the track
    /// features with gym's own reward.
    Laps,
}

every_variant!(
    /// Every method, in Table V order, then the laps recipe.
    Method: Cnn, Sensor, Bootstrap, Multistage, Ensemble, Laps
);

impl Method {
    /// How often the method's documented recipe validates to keep the best agent (`racer train
    /// --keep-best E`, Table V's row): the laps recipe every 25 episodes, the paper's methods
    /// never (they keep the last agent).
    pub fn recipe_keep_best(self) -> Option<u32> {
        match self {
            Method::Laps => Some(25),
            Method::Cnn
            | Method::Sensor
            | Method::Bootstrap
            | Method::Multistage
            | Method::Ensemble => None,
        }
    }

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Method::Sensor => "sensor",
            Method::Bootstrap => "bootstrap",
            Method::Multistage => "multistage",
            Method::Ensemble => "ensemble",
            Method::Cnn => "cnn",
            Method::Laps => "laps",
        }
    }

    /// The page's and the link's settings (schema keys, or the page's choices `weights` and
    /// `features`) that mean nothing for this method: the page hides them while it is chosen.
    pub fn unused_settings(self) -> &'static [&'static str] {
        match self {
            // One actor: no ensemble to size or weigh.
            Method::Sensor | Method::Bootstrap | Method::Multistage | Method::Laps => {
                &["members", "weights"]
            }
            Method::Ensemble => &[],
            // Pixels in, so no sensor set either.
            Method::Cnn => &["members", "weights", "features"],
        }
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
                format!(
                    "unknown method '{}' (expected one of {})",
                    crate::text::excerpt(s),
                    names.join(", ")
                )
            })
    }
}

/// The learning algorithm under every method: rl's one [`Backbone`] (serialised lowercase).
pub use crate::rl::Backbone;

/// The backbone a user names (`racer train --backbone`): parsed here, beside the rest of the
/// configuration's text, so the message quotes the input the way every config error does.
impl std::str::FromStr for Backbone {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Backbone::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown backbone '{}' (expected {})",
                    crate::text::excerpt(s),
                    Backbone::ALL.map(Backbone::name).join(" or ")
                )
            })
    }
}

/// How the ensemble combines its members' actions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ToJson, FromJson)]
#[json(rename_all = "lowercase")]
pub enum EnsembleWeights {
    /// The paper's plain mean.
    Mean,
    /// Softmax weights trained to maximise the critics' value (§VII question 2).
    Learned,
}

every_variant!(
    /// Both ways of combining the members' actions, the paper's first.
    EnsembleWeights: Mean, Learned
);

impl EnsembleWeights {
    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            EnsembleWeights::Mean => "mean",
            EnsembleWeights::Learned => "learned",
        }
    }
}

impl std::str::FromStr for EnsembleWeights {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        EnsembleWeights::ALL
            .into_iter()
            .find(|w| w.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown ensemble weights '{}' (expected {})",
                    crate::text::excerpt(s),
                    EnsembleWeights::ALL.map(EnsembleWeights::name).join(" or ")
                )
            })
    }
}

/// The learner's settings.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct PolicyConfig {
    /// DDPG or TD3.
    pub backbone: Backbone,
    /// Members of the ensemble method (1–8; the other methods use one).
    pub ensemble_size: usize,
    /// Plain mean or learned weights.
    pub ensemble_weights: EnsembleWeights,
    /// Net sizes, learning rates, γ, τ, batch, buffer.
    pub net: DdpgConfig,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        PolicyConfig {
            backbone: Backbone::Ddpg,
            ensemble_size: 5,
            ensemble_weights: EnsembleWeights::Mean,
            net: DdpgConfig::default(),
        }
    }
}

impl PolicyConfig {
    /// Rejects an ensemble size outside 1–8 and bad net settings.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=MAX_ENSEMBLE).contains(&self.ensemble_size) {
            return Err(format!(
                "ensemble size must be 1 to {MAX_ENSEMBLE}, got {}",
                self.ensemble_size
            ));
        }
        // Named by their path in the configuration.
        self.net
            .validate()
            .map_err(|e| format!("policy.net.{}", e.0))
    }
}

/// The settings only pixel training has. One-line doc per field.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct PixelConfig {
    /// Transitions the pixel replay holds (memory ≈ 25.7 KB each: 10,000 ≈ 257 MB).
    pub replay_capacity: usize,
    /// Env steps per round of updates (a CNN update is ~100× a sensor-net update; 4 keeps
    /// training at a pace a browser tab can follow).
    pub update_every: u32,
    /// λ of the actor's pre-tanh penalty λ·mean ‖pre‖² (0 = plain DDPG; see
    /// [`crate::rl::cnn_ddpg::CnnDdpg::set_pre_tanh_l2`]). Without it the CNN actor drives steer and gas to +1
    /// within ~100 updates and never recovers; 1.0 keeps both in tanh's working range.
    pub pre_tanh_l2: f32,
}

impl Default for PixelConfig {
    fn default() -> Self {
        PixelConfig {
            replay_capacity: DEFAULT_PIXEL_REPLAY_CAPACITY,
            update_every: 4,
            pre_tanh_l2: 1.0,
        }
    }
}

impl PixelConfig {
    /// Rejects a zero capacity or update interval.
    pub fn validate(&self) -> Result<(), TrainError> {
        if self.replay_capacity == 0 || self.update_every == 0 {
            return Err(TrainError::Config(format!(
                "pixels: replay_capacity and update_every must be at least 1, got {} and {}",
                self.replay_capacity, self.update_every
            )));
        }
        Ok(())
    }
}

/// Everything that defines a training run. One-line doc per field; `racer train --config FILE`
/// reads this as JSON (missing fields take the method's preset).
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct TrainConfig {
    /// The paper's method this run reproduces.
    pub method: Method,
    /// Learner: backbone, ensemble size and weighting, net hyper-parameters.
    pub policy: PolicyConfig,
    /// Which sensors feed the nets.
    pub features: FeatureSet,
    /// Episodes to train.
    pub episodes: u32,
    /// Seed of nets, noise and replay sampling.
    pub seed: u64,
    /// Seed of the training tracks, separate from `seed` (training tracks never collide with the
    /// evaluation tracks, see [`crate::train::episode::train_track_seed`]).
    pub track_seed: u64,
    /// Shaped rewards, stage switch and speed caps.
    pub stages: StageConfig,
    /// Crash bootstrapping.
    pub crash_replay: CrashReplay,
    /// Exploration noise.
    pub noise: OuConfig,
    /// Env steps before the first update (acting with the initial policy and noise meanwhile).
    pub warmup_steps: u32,
    /// Updates per env step after the warm-up.
    pub updates_per_step: u32,
    /// Multiplies the stage reward before it reaches the critic (f1 pays hundreds per tick;
    /// 0.01 keeps Q values near 1–100, where Adam's default step sizes work).
    pub reward_scale: f32,
    /// Paper §IV: the episode ends with −100 as soon as the car is on grass.
    pub grass_terminates: bool,
    /// Tick limit of an episode (gym's TimeLimit).
    pub max_steps: u32,
    /// A completed lap is a terminal state for the critic (it is for gym). The laps recipe turns
    /// this off: with a reward for progress, a terminal lap end is worth less than driving on,
    /// and the critic learned to skip a tile rather than finish.
    pub lap_is_terminal: bool,
    /// Ticks each decision of the actor is held for (1 = a decision every tick, as the paper);
    /// a transition spans them, its reward their sum. 1–8.
    pub action_repeat: u32,
    /// A training episode in which the car reaches no new tile for this many ticks ends as a
    /// crash (`Stalled`, paid the crash penalty); `None` = never. Without it a car that stands
    /// still loses only 0.1 per tick under gym's reward, no worse than crashing.
    pub stall_ticks: Option<u32>,
    /// Replay size and update interval of the CNN method (pixel training only).
    pub pixels: PixelConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig::preset(Method::Sensor)
    }
}

impl TrainConfig {
    /// The paper's settings for `method` (§III, Table V).
    pub fn preset(method: Method) -> TrainConfig {
        let mut policy = PolicyConfig::default();
        // Lillicrap's τ = 0.001 barely moves the targets in a 400-episode budget (~50k updates);
        // 0.005 learned clearly better here (docs/tuning.md).
        policy.net.tau = 0.005;
        let mut cfg = TrainConfig {
            method,
            policy,
            features: FeatureSet::Paper,
            episodes: 400,
            seed: 0,
            track_seed: 1,
            stages: StageConfig::default(),
            crash_replay: CrashReplay::default(),
            noise: OuConfig::default(),
            warmup_steps: 1000,
            updates_per_step: 1,
            reward_scale: 0.01,
            grass_terminates: true,
            max_steps: crate::env::consts::MAX_EPISODE_STEPS,
            lap_is_terminal: true,
            action_repeat: 1,
            stall_ticks: None,
            pixels: PixelConfig::default(),
        };
        match method {
            Method::Sensor | Method::Cnn => {}
            Method::Bootstrap => {
                cfg.crash_replay = CrashReplay::paper();
                cfg.stages.speed_cap = Some(60.0);
            }
            Method::Multistage => {
                cfg.crash_replay = CrashReplay::paper();
                cfg.stages.speed_cap = Some(60.0);
                cfg.stages.stage2_speed_cap = Some(40.0);
                cfg.stages.stage_switch = Some(cfg.episodes / 2);
            }
            Method::Ensemble => {
                cfg.crash_replay = CrashReplay::paper();
                cfg.stages.speed_cap = Some(40.0);
                cfg.policy.ensemble_size = 5;
            }
            Method::Laps => {
                // docs/methods.md, "The laps recipe", gives the evidence for each choice.
                cfg.episodes = 1000;
                cfg.policy.backbone = Backbone::Td3;
                cfg.policy.ensemble_size = 1;
                cfg.features = FeatureSet::Track;
                cfg.stages.stage1_reward = StageReward::Progress;
                // ~2 per decision at speed and −100 on a crash: 0.1 keeps Q near 1–50.
                cfg.reward_scale = 0.1;
                cfg.warmup_steps = 5000;
                cfg.stall_ticks = Some(100);
                cfg.lap_is_terminal = false;
                cfg.action_repeat = 2;
                cfg.noise.sigma = 0.1;
                cfg.policy.net.batch_size = 128;
                cfg.policy.net.actor_lr = 3e-4;
                cfg.policy.net.critic_lr = 3e-4;
            }
        }
        cfg
    }

    /// Raises the episode budget by `more`, refused when `more` is 0 or the total passes
    /// [`MAX_EPISODES`]. For a run in progress ([`crate::train::Trainer::add_episodes`]).
    pub(crate) fn add_episodes(&mut self, more: u32) -> Result<(), TrainError> {
        let episodes = self.episodes;
        match episodes.checked_add(more) {
            Some(total) if more > 0 && total <= MAX_EPISODES => {
                self.episodes = total;
                Ok(())
            }
            _ => Err(TrainError::Config(format!(
                "train 1 to {} more episodes (this run has {episodes}), got {more}",
                MAX_EPISODES.saturating_sub(episodes)
            ))),
        }
    }

    /// Replaces the shaped rewards, stage switch and caps after validating them against the
    /// episode count. For a run in progress ([`crate::train::Trainer::set_stages`]).
    pub(crate) fn replace_stages(&mut self, stages: StageConfig) -> Result<(), TrainError> {
        // The whole configuration with the new stages must hold, ranges included.
        let mut next = self.clone();
        next.stages = stages;
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Rejects what cannot train: zero episodes, bad rewards or caps, bad net settings.
    pub fn validate(&self) -> Result<(), TrainError> {
        // Every number in the range the schema gives it (the page's fields share it) first.
        let json = crate::json::to_value(self);
        super::schema::check(&json).map_err(TrainError::Config)?;
        self.stages
            .validate(self.episodes)
            .map_err(TrainError::Config)?;
        if self.method == Method::Laps {
            if self.features != FeatureSet::Track {
                return Err(TrainError::Config(format!(
                    "the laps method drives on the track features, not {} (drop --features)",
                    self.features.name()
                )));
            }
            if self.policy.backbone != Backbone::Td3 {
                return Err(TrainError::Config(
                    "the laps method is a TD3 recipe (drop --backbone)".into(),
                ));
            }
        }
        self.policy.validate().map_err(TrainError::Config)?;
        self.pixels.validate()?;
        // Sizes last: a config that is wrong in kind says so before it is told it is too big.
        let knob = if self.method == Method::Cnn {
            "pixels.replay_capacity"
        } else {
            "policy.net.buffer_capacity"
        };
        budget::check(self.memory_estimate(), knob).map_err(TrainError::Config)
    }

    /// What this run's replay and nets take in memory.
    pub fn memory_estimate(&self) -> MemoryEstimate {
        let mut m = self.learner_memory();
        m.episodes = budget::episode_records(self.episodes, self.max_steps);
        m
    }

    /// What the replay and the nets take.
    fn learner_memory(&self) -> MemoryEstimate {
        if self.method == Method::Cnn {
            return budget::frames(self.pixels.replay_capacity);
        }
        let members = if self.method == Method::Ensemble {
            self.policy.ensemble_size.max(1)
        } else {
            1
        };
        let critics = if self.policy.backbone == Backbone::Td3 {
            2
        } else {
            1
        };
        budget::vectors(&self.policy.net, self.features.dim(), members, critics)
    }
}
