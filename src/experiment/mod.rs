//! Runs of many trainings: the rows of Table V ([`variants`]), one row and training seed
//! trained and evaluated ([`train_and_evaluate`]), the run cache that makes a rerun resume
//! ([`cache`]), and the plan of jobs with its scheduler ([`Plan`]). `racer table5` only parses
//! its options and calls these; [`crate::report::table5`] only renders what they produced.

pub mod cache;
mod schedule;
mod variants;

pub use schedule::{Event, Job, Outcome, Plan, Table};
pub use variants::{run_config, train_and_evaluate, variants, KeepBest, Run, Variant};

#[cfg(test)]
mod tests;
