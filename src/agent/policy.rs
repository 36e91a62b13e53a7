//! The agent's learner: [`Policy`], the DDPG or TD3 pair, the ensemble or the CNN baseline
//! behind a method, how it acts (with exploration noise while training) and learns, and its
//! weights as agent files store them ([`PolicyWeights`]; the file itself is
//! [`crate::agent::file`]).

use crate::json::{FromJson, ToJson};

use crate::config::error::TrainError;
use crate::config::preset::{Backbone, EnsembleWeights, Method, PolicyConfig, MAX_ENSEMBLE};
use crate::rl::cnn_ddpg::CnnDdpg;
use crate::rl::ensemble::{Ensemble, EnsembleConfig};
use crate::rl::noise::OrnsteinUhlenbeck;
use crate::rl::pixel_replay::PixelBatch;
use crate::rl::td3::{Td3, Td3Config};
use crate::rl::{Batch, Ddpg, UpdateStats};
use crate::rng::Rng;

/// What a policy acts on.
#[derive(Clone, Copy, Debug)]
pub enum Observation<'a> {
    /// The normalised state vector (every method but the CNN).
    State(&'a [f32]),
    /// The 84×96×3 frame (the CNN baseline).
    Frame(&'a [u8]),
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
    /// The CNN baseline: acts on frames, not on a state vector (see [`crate::agent::Driver`]).
    Cnn(Box<CnnDdpg>),
}

/// The learner's weights, as stored in agent files.
#[derive(Clone, Debug, ToJson, FromJson)]
#[json(tag = "kind", rename_all = "lowercase")]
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

    /// Checks that the shape the weights embed is the one `cfg` asks for: the layer widths,
    /// and for an ensemble the member count, backbone and weighting. (The learner rebuilt from
    /// the weights checks every layer against that embedded shape.)
    pub fn check_shape(&self, cfg: &PolicyConfig) -> Result<(), String> {
        let (net, ensemble) = match self {
            PolicyWeights::Ddpg(w) => (&w.config, None),
            PolicyWeights::Td3(w) => (&w.config.ddpg, None),
            PolicyWeights::Ensemble(w) => (&w.config.ddpg, Some(w)),
            // The CNN's architecture is fixed; its nets are checked when rebuilt.
            PolicyWeights::Cnn(_) => return Ok(()),
        };
        let want = &cfg.net;
        for (name, has, asked) in [
            ("actor_hidden", &net.actor_hidden, &want.actor_hidden),
            (
                "critic_state_hidden",
                &net.critic_state_hidden,
                &want.critic_state_hidden,
            ),
            (
                "critic_joint_hidden",
                &net.critic_joint_hidden,
                &want.critic_joint_hidden,
            ),
        ] {
            if has != asked {
                return Err(format!(
                    "the configuration says policy.net.{name} {asked:?} but the weights are {has:?}"
                ));
            }
        }
        if let Some(e) = ensemble {
            let learned = cfg.ensemble_weights == EnsembleWeights::Learned;
            if e.members.len() != cfg.ensemble_size || e.config.members != cfg.ensemble_size {
                return Err(format!(
                    "the configuration says {} ensemble members but the weights hold {}",
                    cfg.ensemble_size,
                    e.members.len()
                ));
            }
            if e.config.backbone != cfg.backbone || e.config.learned_weights != learned {
                return Err(format!(
                    "the configuration says the {:?} backbone with {:?} weights but the weights \
                     are {:?} with learned weights {}",
                    cfg.backbone, cfg.ensemble_weights, e.config.backbone, e.config.learned_weights
                ));
            }
        }
        Ok(())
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

    /// The exploring action the car executes: every member's action on `seen` plus its own
    /// noise, then combined. `replay_row` receives what the replay buffer stores for it (the
    /// action itself, or every member's noisy action and the executed mean for the ensemble).
    pub fn act_explore(
        &mut self,
        seen: Observation<'_>,
        noise: &mut [OrnsteinUhlenbeck],
        rng: &mut Rng,
        replay_row: &mut [f32],
    ) -> Result<[f32; 2], TrainError> {
        let mut members = [0.0f32; 2 * MAX_ENSEMBLE];
        let k = self.members();
        let members = &mut members[..2 * k];
        match (&mut *self, seen) {
            (Policy::Cnn(cnn), Observation::Frame(frame)) => {
                members.copy_from_slice(&cnn.act(frame)?)
            }
            (_, Observation::Frame(_)) => return Err(states_only()),
            (policy, Observation::State(state)) => policy.member_actions(state, members)?,
        }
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

    /// One gradient update on a batch of state vectors.
    pub fn update(&mut self, batch: &Batch) -> Result<UpdateStats, TrainError> {
        Ok(match self {
            Policy::Ddpg(d) => d.update(batch)?,
            Policy::Td3(t) => t.update(batch)?,
            Policy::Ensemble(e) => e.update(batch)?,
            Policy::Cnn(_) => return Err(frames_only()),
        })
    }

    /// One gradient update of the CNN baseline on a batch of frames.
    pub fn update_on_frames(&mut self, batch: &PixelBatch) -> Result<UpdateStats, TrainError> {
        match self {
            Policy::Cnn(cnn) => Ok(cnn.update(batch)?),
            _ => Err(states_only()),
        }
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
    TrainError::Config("the CNN baseline acts on frames: use Driver or Trainer".into())
}

/// The error for giving a state-vector learner a frame.
fn states_only() -> TrainError {
    TrainError::Config("only the CNN baseline acts on frames; the other methods take states".into())
}
