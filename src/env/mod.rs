//! The CarRacing environment: CarRacing-v0 for one car, MultiCarRacing-v0 for 2–8, without
//! Box2D. docs/env.md states every rule it follows; a "§" in this module's docs cites a section
//! of that page (e.g. §5.2, "Step reward and termination").
//!
//! [`Env`] owns a track, the cars and gym's reward bookkeeping. `reset(seed)` builds the track and
//! the cars and runs gym's reset step (one physics step without an action, whose reward is never
//! returned, §5.2); `step(actions)` applies one action per car and advances 0.02 s. Sensors are
//! computed after every physics step.
pub mod action;
pub mod car;
mod car_racing;
pub mod consts;
pub mod contact;
pub mod error;
pub mod geom;
pub mod multi;
pub mod outcome;
pub mod raster;
pub mod reward;
pub mod rollout;
pub mod sensors;
pub mod track;

pub use self::action::Action;
pub use self::car_racing::{Env, EnvConfig};
pub use self::error::EnvError;
pub use self::outcome::{Rewards, StepOutcome, Termination};
pub use self::rollout::{rollout_hash, scripted_action, ROLLOUT_HASH_GOLDEN};
