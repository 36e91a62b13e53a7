//! Reinforcement learning on top of [`crate::nn`]: the replay buffer, exploration noise, DDPG
//! (the paper's Algorithm 1), the TD3 backbone and the MADDPG-style ensemble of §III-D.

pub mod bench;
pub mod cnn_ddpg;
pub mod ddpg;
pub mod ensemble;
pub mod nets;
pub mod noise;
pub mod pixel_replay;
pub mod replay;
pub mod td3;

pub use bench::{bench_learn, BenchLearn};
pub use ddpg::{Ddpg, DdpgConfig, DdpgWeights};
pub use ensemble::{Backbone, Ensemble, EnsembleConfig, EnsembleWeights};
pub use noise::{Gaussian, OrnsteinUhlenbeck, OuConfig};
pub use replay::{Batch, ReplayBuffer};
pub use td3::{Td3, Td3Config, Td3Params, Td3Weights};

use crate::nn::NnError;

/// What one gradient update reports, for training curves.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdateStats {
    /// Mean squared TD error of the critic(s) on the batch, before the step.
    pub critic_loss: f32,
    /// Mean Q of the current policy's actions on the batch (what the actor maximises).
    pub actor_q: f32,
}

/// What the trainer needs from any agent: a deterministic action, one update from a batch,
/// and the width of the actions it wants stored in the replay buffer.
pub trait Agent {
    /// The deterministic action for one state (exploration noise is the trainer's job).
    fn act(&mut self, state: &[f32]) -> Result<[f32; 2], NnError>;
    /// One gradient update from a replay batch.
    fn update(&mut self, batch: &Batch) -> Result<UpdateStats, NnError>;
    /// Width of the action rows this agent's replay buffer must store.
    fn replay_action_dim(&self) -> usize;
}
