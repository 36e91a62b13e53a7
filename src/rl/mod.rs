//! Reinforcement learning on top of [`crate::nn`]: the replay buffer, exploration noise, DDPG
//! (the paper's Algorithm 1), the TD3 backbone and the MADDPG-style ensemble of §III-D.

pub mod cnn_ddpg;
pub mod ddpg;
pub mod ensemble;
pub mod nets;
pub mod noise;
pub mod pixel_replay;
pub mod replay;
pub mod td3;

pub use ddpg::{Ddpg, DdpgConfig, DdpgWeights};
pub use ensemble::{Ensemble, EnsembleConfig, EnsembleParams};
pub use noise::{Gaussian, OrnsteinUhlenbeck, OuConfig};
pub use replay::{Batch, ReplayBuffer};
pub use td3::{Td3, Td3Config, Td3Params, Td3Weights};

use crate::json::{FromJson, ToJson};

/// What one gradient update reports, for training curves.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdateStats {
    /// Mean squared TD error of the critic(s) on the batch, before the step.
    pub critic_loss: f32,
    /// Mean Q of the current policy's actions on the batch (what the actor maximises).
    pub actor_q: f32,
}

/// The single-agent algorithm a learner runs: the one learner of a sensor method, or every
/// member of the ensemble.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ToJson, FromJson)]
#[json(rename_all = "lowercase")]
pub enum Backbone {
    /// DDPG, the paper's choice: one critic, the actor updated every step.
    // Older agent files spell the ensemble's backbone capitalised (www/agents/ensemble.json,
    // gym-best.json); the aliases keep them loading.
    #[json(alias = "Ddpg")]
    Ddpg,
    /// TD3 (twin critics, target smoothing, delayed actor updates): the paper's §VII question 1.
    #[json(alias = "Td3")]
    Td3,
}

every_variant!(
    /// Both backbones, the paper's first.
    Backbone: Ddpg, Td3
);

impl Backbone {
    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Backbone::Ddpg => "ddpg",
            Backbone::Td3 => "td3",
        }
    }
}
