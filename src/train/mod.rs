//! Training and evaluation: one episode loop for every method, the paper's stages and
//! bootstrapping, evaluation with the Table V metrics and the Fig. 4 state→action bins, races of
//! agents and the keyboard on one track, and agent files.

pub mod agent;
pub mod agent_file;
pub mod bootstrap;
pub mod budget;
pub mod checkpoint;
pub mod config;
pub mod episode;
pub mod eval;
pub mod features;
pub mod fingerprint;
pub mod insight;
pub mod pixels;
pub mod preset;
pub mod progress;
pub mod race;
pub mod schema;
mod senses;
pub mod stages;
pub mod trainer;

pub use agent::Policy;
pub use agent_file::AgentFile;
pub use episode::EpisodeLog;
pub use eval::{evaluate, Driver, EvalConfig, EvalReport, Evaluator, TrackSet, TEST_TRACKS};
pub use preset::{Method, TrainConfig};
pub use trainer::Trainer;

use crate::env::EnvError;
use crate::nn::NnError;

/// Why training, evaluation or an agent file failed; every message says what to change.
#[derive(Debug)]
pub enum TrainError {
    /// A setting is out of range.
    Config(String),
    /// The environment refused (bad action, bad options).
    Env(EnvError),
    /// A net refused (shapes, values).
    Nn(NnError),
    /// An agent file is unreadable, for another version, or does not fit.
    AgentFile(String),
    /// Training produced non-finite weights.
    Diverged {
        /// Episode during which it happened (0-based).
        episode: u32,
        /// What the learner reported.
        message: String,
    },
}

impl std::fmt::Display for TrainError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TrainError::Config(m) => write!(f, "bad configuration: {m}"),
            TrainError::Env(e) => write!(f, "environment: {e}"),
            TrainError::Nn(e) => write!(f, "network: {e}"),
            TrainError::AgentFile(m) => write!(f, "agent file: {m}"),
            TrainError::Diverged { episode, message } => write!(
                f,
                "training diverged in episode {} ({message}); lower the learning rates or the reward scale",
                episode + 1
            ),
        }
    }
}

impl std::error::Error for TrainError {}

impl From<EnvError> for TrainError {
    fn from(e: EnvError) -> Self {
        TrainError::Env(e)
    }
}

impl From<NnError> for TrainError {
    fn from(e: NnError) -> Self {
        TrainError::Nn(e)
    }
}
