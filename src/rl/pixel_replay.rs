//! The replay buffer R of Algorithm 1 for the CNN baseline: transitions over 84×96×3 frames,
//! each frame stored once as bytes.
//!
//! Consecutive transitions of an episode share frames — the critic's (previous, current) pair
//! of step t is the (current, next) pair of step t − 1 — so frames live in their own ring and a
//! transition holds three handles into it plus its two actions, reward and done flag. A
//! transition costs one frame (24,192 bytes) instead of three, and the paper's crash
//! bootstrapping ([`PixelReplay::duplicate_recent`]) copies handles, not frames.
//!
//! Memory is [`PixelReplay::memory_bytes`]: [`frame_slots`]`(capacity)` frames of 24,192 bytes
//! (about `1.06 × capacity × 24,192`; the default 10,000 transitions take 257 MB) plus 44 bytes
//! per transition.
//!
//! Overwriting is exact: when the frame ring wraps onto a frame that live transitions still
//! point to, those transitions are dropped first, so a sampled transition never mixes frames of
//! different moments. Episodes add one frame more than they add transitions (the reset frame),
//! so the frame ring has [`FRAME_SLACK_DIVISOR`]-th more slots than the transition ring: with
//! episodes of 16 steps or more, frames are never the binding limit.

use crate::nn::cnn::{ACTION_DIM, FRAME_LEN};
use crate::nn::{check_len, NnError};
use crate::rng::Rng;

/// Transitions the CNN trainer's replay holds by default: 10,000 (257 MB of frames), small
/// enough for a browser tab. The paper's 10⁶ would need 24 GB of frames.
pub const DEFAULT_PIXEL_REPLAY_CAPACITY: usize = 10_000;

/// The frame ring has `capacity / FRAME_SLACK_DIVISOR` extra slots (plus a few, see
/// [`frame_slots`]) for the reset frames of episodes.
pub const FRAME_SLACK_DIVISOR: usize = 16;

/// Slots of the frame ring for `capacity` transitions: `capacity + capacity/16 + 3`. The 3 let
/// even a tiny buffer hold the trainer's previous, current and next frames at once.
pub const fn frame_slots(capacity: usize) -> usize {
    // Saturating, so an absurd capacity is refused by `PixelReplay::new` instead of wrapping.
    capacity
        .saturating_add(capacity / FRAME_SLACK_DIVISOR)
        .saturating_add(3)
}

/// A handle to a frame stored by [`PixelReplay::push_frame`]. It goes stale when the frame ring
/// overwrites the frame; pushing a transition with a stale handle is an error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameId {
    /// How many frames were pushed before this one (never reused, unlike the slot).
    serial: u64,
}

/// One transition over frame handles: the critic's input at t is (previous frame, frame,
/// previous action, action), at t + 1 it is (frame, next frame, action, μ'(next frame)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelTransition {
    /// Frame t − 1 (the reset frame again at an episode's first step).
    pub prev_frame: FrameId,
    /// Frame t, on which the action was chosen.
    pub frame: FrameId,
    /// Frame t + 1, after the action.
    pub next_frame: FrameId,
    /// Action at t − 1 (zeros at an episode's first step).
    pub prev_action: [f32; ACTION_DIM],
    /// Action at t, as executed (after noise and clipping).
    pub action: [f32; ACTION_DIM],
    /// Reward for the step, already scaled.
    pub reward: f32,
    /// The episode ended at t + 1 in a terminal state (no bootstrapping from it).
    pub done: bool,
}

/// A minibatch of pixel transitions, reused from update to update (row-major, `len` rows).
#[derive(Clone, Debug)]
pub struct PixelBatch {
    /// Number of rows.
    pub len: usize,
    /// Frames t − 1, `[len × FRAME_LEN]` bytes.
    pub prev_frames: Vec<u8>,
    /// Frames t, `[len × FRAME_LEN]` bytes.
    pub frames: Vec<u8>,
    /// Frames t + 1, `[len × FRAME_LEN]` bytes.
    pub next_frames: Vec<u8>,
    /// Actions at t − 1, `[len × 2]`.
    pub prev_actions: Vec<f32>,
    /// Actions at t, `[len × 2]`.
    pub actions: Vec<f32>,
    /// Rewards, `[len]`.
    pub rewards: Vec<f32>,
    /// 1.0 where the episode ended in a terminal state at t + 1, else 0.0, `[len]`.
    pub done: Vec<f32>,
}

impl PixelBatch {
    /// An all-zero batch of `len` rows (3·len frames: 64 rows ≈ 4.6 MB).
    pub fn new(len: usize) -> Self {
        PixelBatch {
            len,
            prev_frames: vec![0; len * FRAME_LEN],
            frames: vec![0; len * FRAME_LEN],
            next_frames: vec![0; len * FRAME_LEN],
            prev_actions: vec![0.0; len * ACTION_DIM],
            actions: vec![0.0; len * ACTION_DIM],
            rewards: vec![0.0; len],
            done: vec![0.0; len],
        }
    }

    /// Checks that `len > 0` and every array has the length `len` promises.
    pub fn validate(&self) -> Result<(), NnError> {
        if self.len == 0 {
            return Err(NnError::new("empty pixel batch"));
        }
        let n = self.len;
        check_len("batch previous frames", &self.prev_frames, n * FRAME_LEN)?;
        check_len("batch frames", &self.frames, n * FRAME_LEN)?;
        check_len("batch next frames", &self.next_frames, n * FRAME_LEN)?;
        check_len("batch previous actions", &self.prev_actions, n * ACTION_DIM)?;
        check_len("batch actions", &self.actions, n * ACTION_DIM)?;
        check_len("batch rewards", &self.rewards, n)?;
        check_len("batch done flags", &self.done, n)
    }
}

/// What a transition slot holds: frame slots instead of frames.
#[derive(Clone, Copy, Debug)]
struct Slot {
    /// Frame-ring slots of frames t − 1, t, t + 1.
    frames: [u32; 3],
    prev_action: [f32; ACTION_DIM],
    action: [f32; ACTION_DIM],
    reward: f32,
    done: bool,
}

/// Marks a transition slot that is not in the sampling set.
const DEAD: u32 = u32::MAX;

/// A fixed-capacity ring of pixel transitions over a ring of shared frames; the oldest
/// transition is overwritten when full. Nothing allocates after [`PixelReplay::new`].
#[derive(Clone, Debug)]
pub struct PixelReplay {
    capacity: usize,
    /// `frame_slots(capacity) × FRAME_LEN` bytes.
    frames: Vec<u8>,
    /// Per frame slot: how many references live transitions hold to it (a transition whose
    /// previous and current frame coincide counts twice).
    frame_refs: Vec<u32>,
    /// Frames pushed so far; frame `serial` lives in slot `serial % frame_slots`.
    frames_pushed: u64,
    /// Transition slots, `capacity` of them once filled.
    slots: Vec<Slot>,
    /// Per transition slot: its index in `live`, or [`DEAD`].
    live_pos: Vec<u32>,
    /// The sampling set: slots of every live transition, in no particular order.
    live: Vec<u32>,
    /// Transition slot the next push writes.
    next: usize,
}

impl PixelReplay {
    /// An empty buffer for `capacity` transitions (at least 1); allocates all of
    /// [`PixelReplay::memory_bytes`] up front so pushes never allocate.
    pub fn new(capacity: usize) -> Result<Self, NnError> {
        if capacity == 0 {
            return Err(NnError::new("pixel replay capacity must be at least 1"));
        }
        let slots = frame_slots(capacity);
        let too_big = || {
            NnError(format!(
                "a pixel replay of {capacity} transitions needs {} MB of memory, more than \
                 this machine gives; lower the replay capacity",
                Self::memory_bytes(capacity).map_or(usize::MAX, |b| b >> 20)
            ))
        };
        if slots >= DEAD as usize || Self::memory_bytes(capacity).is_none() {
            return Err(too_big());
        }
        // The frames are most of the memory and their size is the user's choice: a failed
        // allocation is an error to report, not an abort.
        let mut frames = Vec::new();
        frames
            .try_reserve_exact(slots * FRAME_LEN)
            .map_err(|_| too_big())?;
        frames.resize(slots * FRAME_LEN, 0);
        Ok(PixelReplay {
            capacity,
            frames,
            frame_refs: vec![0; slots],
            frames_pushed: 0,
            slots: Vec::with_capacity(capacity),
            live_pos: Vec::with_capacity(capacity),
            live: Vec::with_capacity(capacity),
            next: 0,
        })
    }

    /// Bytes a buffer of `capacity` transitions allocates: frames plus per-transition records
    /// (`None` if that overflows `usize`).
    pub fn memory_bytes(capacity: usize) -> Option<usize> {
        let per_transition = std::mem::size_of::<Slot>() + 2 * std::mem::size_of::<u32>();
        let frames = frame_slots(capacity).checked_mul(FRAME_LEN + 4)?;
        frames.checked_add(capacity.checked_mul(per_transition)?)
    }

    /// Maximum number of transitions held.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Number of transitions that can be sampled.
    pub fn len(&self) -> usize {
        self.live.len()
    }

    /// True if no transition can be sampled.
    pub fn is_empty(&self) -> bool {
        self.live.is_empty()
    }

    fn frame_slot_count(&self) -> usize {
        self.frame_refs.len()
    }

    /// The frame slot of `id`, or `None` if the frame was overwritten (or never pushed).
    fn slot_of(&self, id: FrameId) -> Option<usize> {
        let n = self.frame_slot_count() as u64;
        let live = id.serial < self.frames_pushed && id.serial + n >= self.frames_pushed;
        live.then_some((id.serial % n) as usize)
    }

    /// The bytes of a stored frame, or `None` once it has been overwritten.
    pub fn frame(&self, id: FrameId) -> Option<&[u8]> {
        let s = self.slot_of(id)?;
        Some(&self.frames[s * FRAME_LEN..(s + 1) * FRAME_LEN])
    }

    /// Stores one 84×96×3 frame (see [`crate::env::raster::crop_scene`]) and returns its
    /// handle. The oldest frame is overwritten, and any transition still using it dropped.
    pub fn push_frame(&mut self, frame: &[u8]) -> Result<FrameId, NnError> {
        check_len("pushed frame", frame, FRAME_LEN)?;
        let s = (self.frames_pushed % self.frame_slot_count() as u64) as usize;
        if self.frame_refs[s] > 0 {
            self.drop_users_of(s);
        }
        self.frames[s * FRAME_LEN..(s + 1) * FRAME_LEN].copy_from_slice(frame);
        let id = FrameId {
            serial: self.frames_pushed,
        };
        self.frames_pushed += 1;
        Ok(id)
    }

    /// Drops every live transition that references frame slot `s`. They are almost always the
    /// oldest, so the walk starts at the oldest slot and stops as soon as none is left.
    fn drop_users_of(&mut self, s: usize) {
        let n = self.slots.len();
        // When the ring is not yet full, slot 0 is the oldest; afterwards `next` is.
        let oldest = if n < self.capacity { 0 } else { self.next };
        for k in 0..n {
            if self.frame_refs[s] == 0 {
                break;
            }
            let t = (oldest + k) % n;
            if self.live_pos[t] != DEAD && self.slots[t].frames.contains(&(s as u32)) {
                self.kill(t);
            }
        }
    }

    /// Removes transition slot `t` from the sampling set and releases its frames.
    fn kill(&mut self, t: usize) {
        let pos = self.live_pos[t];
        if pos == DEAD {
            return;
        }
        for f in self.slots[t].frames {
            self.frame_refs[f as usize] -= 1;
        }
        let last = self.live.len() - 1;
        self.live.swap(pos as usize, last);
        self.live_pos[self.live[pos as usize] as usize] = pos;
        self.live.pop();
        self.live_pos[t] = DEAD;
    }

    /// Writes `slot` at the ring position `next` (dropping the transition there) and adds it
    /// to the sampling set.
    fn insert(&mut self, slot: Slot) {
        let t = self.next;
        if t < self.slots.len() {
            self.kill(t);
            self.slots[t] = slot;
        } else {
            self.slots.push(slot);
            self.live_pos.push(DEAD);
        }
        for f in slot.frames {
            self.frame_refs[f as usize] += 1;
        }
        self.live_pos[t] = self.live.len() as u32;
        self.live.push(t as u32);
        self.next = (t + 1) % self.capacity;
    }

    /// Stores one transition, overwriting the oldest when full. Every frame handle must still
    /// be live, and the actions and reward finite.
    pub fn push(&mut self, tr: &PixelTransition) -> Result<(), NnError> {
        let mut frames = [0u32; 3];
        let ids = [tr.prev_frame, tr.frame, tr.next_frame];
        for ((f, id), what) in frames
            .iter_mut()
            .zip(ids)
            .zip(["previous", "current", "next"])
        {
            let s = self.slot_of(id).ok_or_else(|| {
                NnError(format!(
                    "the {what} frame of a pushed transition was already overwritten \
                     (the frame ring holds {} frames)",
                    self.frame_slot_count()
                ))
            })?;
            *f = s as u32;
        }
        let values = tr.prev_action.iter().chain(&tr.action).chain([&tr.reward]);
        if !values.into_iter().all(|v| v.is_finite()) {
            return Err(NnError::new(
                "a pushed transition has a NaN or infinite action or reward",
            ));
        }
        self.insert(Slot {
            frames,
            prev_action: tr.prev_action,
            action: tr.action,
            reward: tr.reward,
            done: tr.done,
        });
        Ok(())
    }

    /// Pushes the `n` most recent transitions again, oldest first, so they are sampled more
    /// often (the paper's crash bootstrapping, §III-B). Only their frame handles are copied.
    /// Transitions already dropped are skipped. Returns how many were added.
    pub fn duplicate_recent(&mut self, n: usize) -> usize {
        let filled = self.slots.len();
        let n = n.min(filled);
        // Slot of the oldest of the n, captured before pushing starts overwriting anything;
        // a write only ever overwrites a source that has already been copied.
        let first = (self.next + filled - n) % filled.max(1);
        let mut added = 0;
        for k in 0..n {
            let src = (first + k) % filled;
            if self.live_pos[src] != DEAD {
                self.insert(self.slots[src]);
                added += 1;
            }
        }
        added
    }

    /// Fills `batch` with `batch.len` transitions drawn uniformly, with replacement, from the
    /// live ones.
    pub fn sample(&self, batch: &mut PixelBatch, rng: &mut Rng) -> Result<(), NnError> {
        if self.is_empty() {
            return Err(NnError::new("cannot sample from an empty pixel replay"));
        }
        batch.validate()?;
        let frame = |s: u32| &self.frames[s as usize * FRAME_LEN..][..FRAME_LEN];
        for row in 0..batch.len {
            let t = &self.slots[self.live[rng.below(self.live.len())] as usize];
            let [p, c, n] = t.frames;
            let px = row * FRAME_LEN..(row + 1) * FRAME_LEN;
            batch.prev_frames[px.clone()].copy_from_slice(frame(p));
            batch.frames[px.clone()].copy_from_slice(frame(c));
            batch.next_frames[px].copy_from_slice(frame(n));
            let a = row * ACTION_DIM..(row + 1) * ACTION_DIM;
            batch.prev_actions[a.clone()].copy_from_slice(&t.prev_action);
            batch.actions[a].copy_from_slice(&t.action);
            batch.rewards[row] = t.reward;
            batch.done[row] = if t.done { 1.0 } else { 0.0 };
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
