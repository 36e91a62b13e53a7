//! The configuration of a training run: every tunable declared once ([`schema`]), the methods'
//! presets and the full [`TrainConfig`] ([`preset`]), reading it from JSON ([`json`]), the memory
//! budget ([`budget`]), the paper's stages and bootstrapping settings ([`stages`],
//! [`bootstrap`]), what each feature set sees and how the actor's outputs become an action
//! ([`features`]), and [`TrainError`]. It imports neither the episode loop ([`crate::train`]) nor
//! trained agents ([`crate::agent`]); both import it.

pub mod bootstrap;
pub mod budget;
pub mod error;
pub mod features;
pub mod json;
pub mod preset;
pub mod schema;
pub mod stages;

pub use error::TrainError;
pub use preset::{Method, TrainConfig};
