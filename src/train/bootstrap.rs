//! The paper's bootstrapping (§III-B), part (a): when an episode ends in a crash, the last
//! ticks before it go into the replay buffer again, so the agent samples its mistakes more often.
//! Part (b), the speed cap, lives in [`crate::train::features::to_env_action`].

use serde::{Deserialize, Serialize};

use crate::rl::pixel_replay::PixelReplay;
use crate::rl::ReplayBuffer;

/// How much of a crash is replayed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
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

    /// Re-inserts the crash's last transitions, never reaching back into the previous episode
    /// (`episode_len`, the transitions it stored, bounds them). Returns how many were added.
    pub fn apply(&self, replay: &mut dyn RecentCopies, episode_len: usize) -> usize {
        let n = self.crash_replay_ticks.min(episode_len);
        if n == 0 {
            return 0;
        }
        (0..self.crash_replay_copies)
            .map(|_| replay.duplicate_recent(n))
            .sum()
    }
}

/// A replay that can store its most recent transitions once more: the state-vector replay, and
/// the pixel replay (which copies frame handles, not frames).
pub trait RecentCopies {
    /// Pushes the `n` most recent transitions again, oldest first; returns how many were added.
    fn duplicate_recent(&mut self, n: usize) -> usize;
}

impl RecentCopies for ReplayBuffer {
    fn duplicate_recent(&mut self, n: usize) -> usize {
        ReplayBuffer::duplicate_recent(self, n)
    }
}

impl RecentCopies for PixelReplay {
    fn duplicate_recent(&mut self, n: usize) -> usize {
        PixelReplay::duplicate_recent(self, n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replays_only_the_crashing_episode() {
        let mut replay = ReplayBuffer::new(1000, 1, 1).unwrap();
        for i in 0..30 {
            replay
                .push(&[i as f32], &[0.0], i as f32, &[0.0], false)
                .unwrap();
        }
        let cr = CrashReplay {
            crash_replay_ticks: 50,
            crash_replay_copies: 2,
        };
        // The episode was only 10 ticks long: 10 per copy, not 50.
        assert_eq!(cr.apply(&mut replay, 10), 20);
        assert_eq!(replay.len(), 50);
        assert_eq!(CrashReplay::default().apply(&mut replay, 10), 0);
    }
}
