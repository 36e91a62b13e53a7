//! `TrainError`: why training, evaluation or an agent file failed.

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
