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
pub mod error;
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
pub use error::TrainError;
pub use eval::{evaluate, Driver, EvalConfig, EvalReport, Evaluator, TrackSet, TEST_TRACKS};
pub use preset::{Method, TrainConfig};
pub use trainer::Trainer;
