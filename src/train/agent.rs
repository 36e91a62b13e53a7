//! Agents: the learner behind a method (one DDPG/TD3 pair or an ensemble), and the versioned
//! JSON agent file shared by the CLI and the browser.

use serde::{Deserialize, Serialize};

use super::features::Normalisation;
use super::trainer::{EpisodeLog, TrainConfig};
use super::TrainError;
use crate::rl::cnn_ddpg::CnnDdpg;
use crate::rl::ensemble::{Ensemble, EnsembleConfig};
use crate::rl::noise::OrnsteinUhlenbeck;
use crate::rl::td3::{Td3, Td3Config};
use crate::rl::{Backbone, Batch, Ddpg, DdpgConfig, UpdateStats};
use crate::rng::Rng;

/// The methods of the paper's Table V, and the project's own lap-driving recipe.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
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

impl Method {
    /// Every method, in Table V order, then the laps recipe.
    pub const ALL: [Method; 6] = [
        Method::Cnn,
        Method::Sensor,
        Method::Bootstrap,
        Method::Multistage,
        Method::Ensemble,
        Method::Laps,
    ];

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
                    super::config::excerpt(s),
                    names.join(", ")
                )
            })
    }
}

/// The backbone a user names (`racer train --backbone`): parsed here, beside the rest of the
/// configuration's text, so the message quotes the input the way every config error does.
impl std::str::FromStr for Backbone {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "ddpg" => Ok(Backbone::Ddpg),
            "td3" => Ok(Backbone::Td3),
            _ => Err(format!(
                "unknown backbone '{}' (expected ddpg or td3)",
                super::config::excerpt(s)
            )),
        }
    }
}

/// How the ensemble combines its members' actions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EnsembleWeights {
    /// The paper's plain mean.
    Mean,
    /// Softmax weights trained to maximise the critics' value (§VII question 2).
    Learned,
}

impl std::str::FromStr for EnsembleWeights {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "mean" => Ok(EnsembleWeights::Mean),
            "learned" => Ok(EnsembleWeights::Learned),
            _ => Err(format!(
                "unknown ensemble weights '{}' (expected mean or learned)",
                super::config::excerpt(s)
            )),
        }
    }
}

/// Largest ensemble.
pub const MAX_ENSEMBLE: usize = 8;

/// The learner's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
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
        self.net.validate().map_err(|e| e.to_string())
    }
}

/// The learner behind an agent. (Variants differ in size; there is one per agent, so boxing
/// would buy nothing.)
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum Policy {
    /// One DDPG actor–critic pair.
    Ddpg(Ddpg),
    /// One TD3 actor with twin critics.
    Td3(Td3),
    /// K members with centralised critics (either backbone).
    Ensemble(Ensemble),
    /// The CNN baseline: acts on frames, not on a state vector (see [`crate::train::Driver`]).
    Cnn(Box<CnnDdpg>),
}

/// The learner's weights, as stored in agent files.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum PolicyWeights {
    /// One DDPG pair.
    Ddpg(crate::rl::ddpg::DdpgWeights),
    /// One TD3 learner.
    Td3(crate::rl::td3::Td3Weights),
    /// An ensemble.
    Ensemble(crate::rl::ensemble::EnsembleParams),
    /// The CNN baseline's four nets.
    Cnn(Box<crate::rl::cnn_ddpg::CnnDdpgWeights>),
}

impl PolicyWeights {
    /// Width of the state the stored nets take.
    pub fn state_dim(&self) -> usize {
        match self {
            PolicyWeights::Ddpg(w) => w.state_dim,
            PolicyWeights::Td3(w) => w.state_dim,
            PolicyWeights::Ensemble(w) => w.state_dim,
            PolicyWeights::Cnn(_) => 0,
        }
    }

    /// Checks that these weights are what `method` with `cfg` trains.
    pub fn check_fits(&self, method: Method, cfg: &PolicyConfig) -> Result<(), String> {
        let kind = match self {
            PolicyWeights::Ddpg(_) => "a single DDPG learner",
            PolicyWeights::Td3(_) => "a single TD3 learner",
            PolicyWeights::Ensemble(_) => "an ensemble",
            PolicyWeights::Cnn(_) => "the CNN baseline",
        };
        let fits = match (self, method, cfg.backbone) {
            (PolicyWeights::Ensemble(_), Method::Ensemble, _) => true,
            (PolicyWeights::Cnn(_), Method::Cnn, Backbone::Ddpg) => true,
            (PolicyWeights::Ddpg(_), m, Backbone::Ddpg) => {
                !matches!(m, Method::Ensemble | Method::Cnn)
            }
            (PolicyWeights::Td3(_), m, Backbone::Td3) => {
                !matches!(m, Method::Ensemble | Method::Cnn)
            }
            _ => false,
        };
        if fits {
            Ok(())
        } else {
            Err(format!(
                "the weights are {kind}, but the configuration says method {} with backbone {:?}",
                method.name(),
                cfg.backbone
            ))
        }
    }
}

impl Policy {
    /// A freshly initialised learner for `method` over `state_dim` features: the ensemble
    /// method gets `ensemble_size` members, every other method one learner of the backbone.
    pub fn new(
        cfg: &PolicyConfig,
        method: Method,
        state_dim: usize,
        seed: u64,
    ) -> Result<Policy, TrainError> {
        Ok(match (method, cfg.backbone) {
            (Method::Cnn, Backbone::Ddpg) => {
                Policy::Cnn(Box::new(CnnDdpg::new(cfg.net.clone(), seed)?))
            }
            (Method::Cnn, Backbone::Td3) => return Err(TrainError::Config(
                "the CNN baseline trains with DDPG only (TD3 is offered for the sensor methods)"
                    .into(),
            )),
            (Method::Ensemble, backbone) => Policy::Ensemble(Ensemble::new(
                EnsembleConfig {
                    members: cfg.ensemble_size,
                    backbone,
                    ddpg: cfg.net.clone(),
                    learned_weights: cfg.ensemble_weights == EnsembleWeights::Learned,
                    ..EnsembleConfig::default()
                },
                state_dim,
                seed,
            )?),
            (_, Backbone::Ddpg) => Policy::Ddpg(Ddpg::new(cfg.net.clone(), state_dim, 2, seed)?),
            (_, Backbone::Td3) => Policy::Td3(Td3::new(
                Td3Config {
                    ddpg: cfg.net.clone(),
                    ..Td3Config::default()
                },
                state_dim,
                2,
                seed,
            )?),
        })
    }

    /// Actors whose noise processes the trainer keeps.
    pub fn members(&self) -> usize {
        match self {
            Policy::Ddpg(_) | Policy::Td3(_) | Policy::Cnn(_) => 1,
            Policy::Ensemble(e) => e.members(),
        }
    }

    /// Width of the action rows in the replay buffer.
    pub fn replay_action_dim(&self) -> usize {
        match self {
            Policy::Ddpg(_) | Policy::Td3(_) | Policy::Cnn(_) => 2,
            Policy::Ensemble(e) => e.replay_action_dim(),
        }
    }

    /// Each member's deterministic action into `out` (2 per member).
    pub fn member_actions(&mut self, state: &[f32], out: &mut [f32]) -> Result<(), TrainError> {
        match self {
            Policy::Ddpg(d) => d.act_into(state, &mut out[..2])?,
            Policy::Td3(t) => t.act_into(state, &mut out[..2])?,
            Policy::Ensemble(e) => e.member_actions(state, out)?,
            Policy::Cnn(_) => return Err(frames_only()),
        }
        Ok(())
    }

    /// The executed action for the given member actions (identity for a single learner).
    pub fn combine(&self, member_actions: &[f32]) -> Result<[f32; 2], TrainError> {
        Ok(match self {
            Policy::Ensemble(e) => e.combine(member_actions)?,
            _ => [member_actions[0], member_actions[1]],
        })
    }

    /// The deterministic action (evaluation, watching).
    pub fn act(&mut self, state: &[f32]) -> Result<[f32; 2], TrainError> {
        let mut members = [0.0f32; 2 * MAX_ENSEMBLE];
        let k = self.members();
        self.member_actions(state, &mut members[..2 * k])?;
        self.combine(&members[..2 * k])
    }

    /// The exploring action the car executes: every member's action plus its own noise, then
    /// combined. `replay_row` receives what the replay buffer stores for it (the action itself,
    /// or every member's noisy action and the executed mean for the ensemble).
    pub fn act_explore(
        &mut self,
        state: &[f32],
        noise: &mut [OrnsteinUhlenbeck],
        rng: &mut Rng,
        replay_row: &mut [f32],
    ) -> Result<[f32; 2], TrainError> {
        let mut members = [0.0f32; 2 * MAX_ENSEMBLE];
        let k = self.members();
        let members = &mut members[..2 * k];
        self.member_actions(state, members)?;
        for (a, process) in members.chunks_exact_mut(2).zip(noise.iter_mut()) {
            let mut n = [0.0f32; 2];
            process.sample(rng, &mut n);
            for (ai, ni) in a.iter_mut().zip(n) {
                *ai = (*ai + ni).clamp(-1.0, 1.0);
            }
        }
        let executed = self.combine(members)?;
        match self {
            Policy::Ensemble(e) => e.replay_action(members, executed, replay_row)?,
            _ => replay_row[..2].copy_from_slice(&executed),
        }
        Ok(executed)
    }

    /// One gradient update.
    pub fn update(&mut self, batch: &Batch) -> Result<UpdateStats, TrainError> {
        Ok(match self {
            Policy::Ddpg(d) => d.update(batch)?,
            Policy::Td3(t) => t.update(batch)?,
            Policy::Ensemble(e) => e.update(batch)?,
            Policy::Cnn(_) => return Err(frames_only()),
        })
    }

    /// Per-member weights of the combined action (1 for a single learner).
    pub fn member_weights(&self) -> Vec<f32> {
        match self {
            Policy::Ensemble(e) => e.member_weights(),
            _ => vec![1.0],
        }
    }

    /// The weights for an agent file.
    pub fn weights(&self) -> Result<PolicyWeights, TrainError> {
        Ok(match self {
            Policy::Ddpg(d) => PolicyWeights::Ddpg(d.weights()),
            Policy::Td3(t) => PolicyWeights::Td3(t.weights()),
            Policy::Ensemble(e) => PolicyWeights::Ensemble(e.weights()),
            Policy::Cnn(c) => PolicyWeights::Cnn(Box::new(c.weights())),
        })
    }

    /// Rebuilds a learner from stored weights, checking every shape.
    pub fn from_weights(w: &PolicyWeights) -> Result<Policy, TrainError> {
        Ok(match w {
            PolicyWeights::Ddpg(d) => Policy::Ddpg(Ddpg::from_weights(d)?),
            PolicyWeights::Td3(t) => Policy::Td3(Td3::from_weights(t)?),
            PolicyWeights::Ensemble(e) => Policy::Ensemble(Ensemble::from_weights(e)?),
            PolicyWeights::Cnn(c) => Policy::Cnn(Box::new(CnnDdpg::from_weights(c)?)),
        })
    }
}

/// The error for asking the CNN learner about state vectors.
fn frames_only() -> TrainError {
    TrainError::Config("the CNN baseline acts on frames: use Driver or PixelTrainer".into())
}

/// What the file says about the run that produced it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingSummary {
    /// Episodes trained.
    pub episodes: u32,
    /// Env steps taken.
    pub steps: u64,
    /// Gradient updates made.
    pub updates: u64,
    /// Mean stage reward of the last (up to) 20 episodes.
    pub last20_stage_reward: f64,
    /// Mean episode length of the last (up to) 20 episodes.
    pub last20_length: f64,
    /// Mean gym score of the last (up to) 20 episodes.
    pub last20_gym_score: f64,
    /// Evaluation metrics, when the file was evaluated after training.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evaluation: Option<super::eval::EvalReport>,
}

impl TrainingSummary {
    /// Summarises a run's history.
    pub fn from_history(history: &[EpisodeLog], steps: u64, updates: u64) -> TrainingSummary {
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
}

/// Identifies our agent files.
pub const AGENT_FORMAT: &str = "ensemble-racer-agent";
/// The agent file version this build reads and writes.
pub const AGENT_VERSION: u32 = 1;

/// A saved agent: everything needed to drive exactly as it did after training.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AgentFile {
    /// Always [`AGENT_FORMAT`].
    pub format: String,
    /// Always [`AGENT_VERSION`] for files this build writes.
    pub version: u32,
    /// The training configuration (method, features, stages, …).
    pub config: TrainConfig,
    /// Feature normalisation the nets were trained with.
    pub normalisation: Normalisation,
    /// The learner's weights.
    pub weights: PolicyWeights,
    /// How it was trained.
    pub summary: TrainingSummary,
}

impl AgentFile {
    /// Wraps a trained learner.
    pub fn new(
        config: TrainConfig,
        normalisation: Normalisation,
        weights: PolicyWeights,
        summary: TrainingSummary,
    ) -> AgentFile {
        AgentFile {
            format: AGENT_FORMAT.into(),
            version: AGENT_VERSION,
            config,
            normalisation,
            weights,
            summary,
        }
    }

    /// Serialises to JSON.
    pub fn to_json(&self) -> Result<String, TrainError> {
        serde_json::to_string(self).map_err(|e| TrainError::AgentFile(e.to_string()))
    }

    /// Parses and checks a file: format, version, configuration, normalisation and every
    /// weight shape. Any mismatch is an error naming what is wrong.
    pub fn from_json(json: &str) -> Result<(AgentFile, Policy), TrainError> {
        let max = super::config::MAX_JSON_BYTES;
        if json.len() > max {
            return Err(TrainError::AgentFile(format!(
                "{} bytes is longer than the {max} an agent file may be",
                json.len()
            )));
        }
        let value: serde_json::Value = serde_json::from_str(json)
            .map_err(|e| TrainError::AgentFile(format!("not valid JSON: {e}")))?;
        let format = value.get("format").and_then(|f| f.as_str());
        if format != Some(AGENT_FORMAT) {
            return Err(TrainError::AgentFile(format!(
                "not an ensemble-racer agent (format is {:?}, expected \"{AGENT_FORMAT}\")",
                format.unwrap_or("missing")
            )));
        }
        match value.get("version") {
            Some(v) if v.as_u64() == Some(AGENT_VERSION as u64) => {}
            Some(v) if v.as_u64().is_some() => {
                return Err(TrainError::AgentFile(format!(
                    "agent file version {v} is not supported (this build reads version {AGENT_VERSION})"
                )))
            }
            Some(v) => {
                return Err(TrainError::AgentFile(format!(
                    "agent file version must be a whole number, got {}",
                    super::config::excerpt(&v.to_string())
                )))
            }
            None => {
                return Err(TrainError::AgentFile(format!(
                    "agent file version is missing (this build reads version {AGENT_VERSION})"
                )))
            }
        }
        let file: AgentFile = serde_path_to_error::deserialize(value).map_err(|e| {
            TrainError::AgentFile(format!("malformed agent file: {}: {}", e.path(), e.inner()))
        })?;
        file.config.validate()?;
        file.normalisation
            .validate(file.config.features)
            .map_err(TrainError::AgentFile)?;
        file.weights
            .check_fits(file.config.method, &file.config.policy)
            .map_err(TrainError::AgentFile)?;
        if !matches!(file.weights, PolicyWeights::Cnn(_))
            && file.weights.state_dim() != file.config.features.dim()
        {
            return Err(TrainError::AgentFile(format!(
                "the nets take {} state inputs but the {:?} feature set has {}",
                file.weights.state_dim(),
                file.config.features,
                file.config.features.dim()
            )));
        }
        let policy = Policy::from_weights(&file.weights)?;
        Ok((file, policy))
    }
}
