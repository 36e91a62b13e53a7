//! The paper's bootstrapping (§III-B) as settings. Part (a), crash replay: when an episode ends
//! in a crash, the last ticks before it go into the replay buffer again, so the agent samples
//! its mistakes more often ([`CrashReplay`]; the episode loop applies it,
//! [`crate::train::bootstrap::replay_crash`]). Part (b), the speed cap, is a stage setting
//! ([`crate::config::stages::StageConfig`]) and acts in
//! [`crate::config::features::speed_capped`].

use crate::json::{FromJson, ToJson};

/// How much of a crash is replayed.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct CrashReplay {
    /// Ticks before the crash that are stored again (paper: 50; 0 = off).
    pub crash_replay_ticks: usize,
    /// How many extra copies of them (paper: 1).
    pub crash_replay_copies: usize,
}

impl Default for CrashReplay {
    fn default() -> Self {
        CrashReplay {
            crash_replay_ticks: 0,
            crash_replay_copies: 1,
        }
    }
}

impl CrashReplay {
    /// The paper's setting: the last 50 ticks once more.
    pub fn paper() -> CrashReplay {
        CrashReplay {
            crash_replay_ticks: 50,
            crash_replay_copies: 1,
        }
    }
}
