//! What works with a trained agent: the policy a learner becomes ([`policy`]), the agent file
//! ([`file`](mod@file), and its compact form, [`compact`]), driving and evaluating it with the Table V metrics ([`eval`], [`frame`]
//! for the CNN's view), the Fig. 4 state→action bins ([`insight`]) and races of agents and the
//! keyboard on one track ([`race`]). It imports the configuration ([`crate::config`]) and not the
//! episode loop ([`crate::train`]), which imports it.

pub mod compact;
pub mod eval;
pub mod file;
pub mod frame;
pub mod insight;
pub mod policy;
pub mod race;

pub use eval::{evaluate, Driver, EvalConfig, EvalReport, Evaluator, DEVELOPMENT_TRACKS, TEST_SET};
pub use file::AgentFile;
pub use policy::Policy;
