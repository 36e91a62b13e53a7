//! Runs of many trainings: the rows of Table V ([`variants`]), one row and training seed
//! trained and evaluated ([`train_and_evaluate`]), the run cache that makes a rerun resume
//! ([`cache`]: a record and an agent file per run, the record naming the agent's SHA-256), and
//! the plan of jobs with its scheduler ([`Plan`]). `racer table5` only parses its options and
//! calls these; [`crate::report::table5`] only renders what they produced.

pub mod cache;
mod schedule;
mod sha256;
mod variants;

pub use schedule::{Event, Job, Outcome, Plan, Table};
pub use variants::{run_config, train_and_evaluate, variants, KeepBest, Run, Variant};

#[cfg(test)]
mod tests;
