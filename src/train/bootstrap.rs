//! The paper's bootstrapping (§III-B), part (a), in the episode loop: when an episode ends in a
//! crash, the last ticks before it go into the replay buffer again, so the agent samples its
//! mistakes more often. Its setting is [`CrashReplay`]; part (b), the speed cap, acts in
//! [`crate::config::features::speed_capped`].

use crate::config::bootstrap::CrashReplay;
use crate::rl::pixel_replay::PixelReplay;
use crate::rl::ReplayBuffer;

/// Re-inserts the crash's last transitions as `crash` says, never reaching back into the
/// previous episode (`episode_len`, the transitions it stored, bounds them). Returns how many
/// were added.
pub fn replay_crash(
    crash: &CrashReplay,
    replay: &mut dyn RecentCopies,
    episode_len: usize,
) -> usize {
    let n = crash.crash_replay_ticks.min(episode_len);
    if n == 0 {
        return 0;
    }
    (0..crash.crash_replay_copies)
        .map(|_| replay.duplicate_recent(n))
        .sum()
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
        assert_eq!(replay_crash(&cr, &mut replay, 10), 20);
        assert_eq!(replay.len(), 50);
        assert_eq!(replay_crash(&CrashReplay::default(), &mut replay, 10), 0);
    }
}
