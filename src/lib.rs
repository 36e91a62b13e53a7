//! ensemble-racer: the CarRacing environment, hand-written neural nets, DDPG and the paper's
//! bootstrapped / multi-stage / ensemble methods, for native and WebAssembly targets.
pub mod bench;
pub mod env;
pub mod experiment;
pub mod files;
pub mod nn;
pub mod report;
pub mod rl;
pub mod rng;
pub mod text;
pub mod train;
pub mod web;
