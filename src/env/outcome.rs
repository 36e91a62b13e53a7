//! What a step says: each car's reward and how its episode stands (`Termination`).

use core::ops::Deref;

use super::consts::MAX_CARS;

/// Why an episode ended (or `Running`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, crate::json::ToJson, crate::json::FromJson)]
pub enum Termination {
    /// Not ended.
    Running,
    /// A car visited every tile (§5.2).
    AllTilesVisited,
    /// A car's hull origin left the playfield (|x| or |y| > 333.3): −100 for it.
    OutOfBounds,
    /// With `grass_terminates`, a car was on grass: −100 for it.
    Grass,
    /// `max_steps` reached (a truncation, not a failure).
    TimeLimit,
    /// Never set by the env: a trainer ended the episode because the car reached no new tile for
    /// its stall limit (`TrainConfig::stall_ticks`).
    Stalled,
}

impl Termination {
    /// The car failed: grass, out of bounds or stalled (a terminal state that is paid as a
    /// crash), as opposed to a finished lap or the time limit.
    pub fn is_crash(self) -> bool {
        matches!(
            self,
            Termination::Grass | Termination::OutOfBounds | Termination::Stalled
        )
    }
}

/// Step rewards, one per car, without allocating: derefs to `&[f64]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rewards {
    pub(super) values: [f64; MAX_CARS],
    pub(super) len: usize,
}

impl Deref for Rewards {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.values[..self.len]
    }
}

/// What one `step` returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// gym's step reward per car (−100 replaces it for a car that crashed out).
    pub rewards: Rewards,
    /// The episode has ended (for every car).
    pub done: bool,
    /// Why it ended, or `Running`.
    pub termination: Termination,
}
