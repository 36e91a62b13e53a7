//! The episode loop: one for every method ([`trainer`]), what the learner observes
//! (`senses`, [`pixels`]), one episode's sums and log ([`episode`]), crash replay
//! ([`bootstrap`]), training with validation checkpoints ([`checkpoint`]), progress lines
//! ([`progress`]) and the golden fingerprints of short runs ([`fingerprint`]). It imports the
//! configuration ([`crate::config`]) and trained agents ([`crate::agent`]); neither imports it.

pub mod bootstrap;
pub mod checkpoint;
pub mod episode;
pub mod fingerprint;
pub mod pixels;
pub mod progress;
mod senses;
pub mod trainer;

pub use episode::EpisodeLog;
pub use trainer::Trainer;
