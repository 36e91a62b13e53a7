//! The replay buffer R of Algorithm 1: a fixed-capacity ring of transitions (s, a, r, s', done)
//! in flat f32 arrays, sampled uniformly into a caller-owned [`Batch`].
//!
//! Pushing is a few `copy_from_slice`s, so the paper's bootstrapping (§III-B: repeat the last 50
//! ticks before a crash) can simply push those transitions again, or call
//! [`ReplayBuffer::duplicate_recent`].

use crate::nn::{check_len, copy_row, NnError};
use crate::rng::Rng;

/// A minibatch of transitions in row-major arrays, reused from update to update.
#[derive(Clone, Debug)]
pub struct Batch {
    /// Number of rows.
    pub len: usize,
    /// Width of a state row.
    pub state_dim: usize,
    /// Width of an action row.
    pub action_dim: usize,
    /// States `[len×state_dim]`.
    pub s: Vec<f32>,
    /// Actions `[len×action_dim]`.
    pub a: Vec<f32>,
    /// Rewards `[len]`.
    pub r: Vec<f32>,
    /// Next states `[len×state_dim]`.
    pub s2: Vec<f32>,
    /// 1.0 where the episode ended at s' (no bootstrapping from it), else 0.0.
    pub done: Vec<f32>,
}

impl Batch {
    /// An all-zero batch of `len` rows.
    pub fn new(len: usize, state_dim: usize, action_dim: usize) -> Self {
        Batch {
            len,
            state_dim,
            action_dim,
            s: vec![0.0; len * state_dim],
            a: vec![0.0; len * action_dim],
            r: vec![0.0; len],
            s2: vec![0.0; len * state_dim],
            done: vec![0.0; len],
        }
    }

    /// Checks that the arrays have the lengths the dimensions promise and that `len > 0`.
    pub fn validate(&self, state_dim: usize, action_dim: usize) -> Result<(), NnError> {
        if self.len == 0 {
            return Err(NnError::new("empty batch"));
        }
        if (self.state_dim, self.action_dim) != (state_dim, action_dim) {
            return Err(NnError(format!(
                "batch has state/action dims {}/{}, the agent expects {state_dim}/{action_dim}",
                self.state_dim, self.action_dim
            )));
        }
        check_len("batch states", &self.s, self.len * state_dim)?;
        check_len("batch actions", &self.a, self.len * action_dim)?;
        check_len("batch rewards", &self.r, self.len)?;
        check_len("batch next states", &self.s2, self.len * state_dim)?;
        check_len("batch done flags", &self.done, self.len)
    }
}

/// A fixed-capacity ring buffer of transitions; the oldest is overwritten when full.
#[derive(Clone, Debug)]
pub struct ReplayBuffer {
    capacity: usize,
    state_dim: usize,
    action_dim: usize,
    s: Vec<f32>,
    a: Vec<f32>,
    r: Vec<f32>,
    s2: Vec<f32>,
    done: Vec<f32>,
    /// Number of stored transitions (≤ capacity).
    len: usize,
    /// Slot the next push writes.
    next: usize,
}

impl ReplayBuffer {
    /// An empty buffer for `capacity` transitions (the paper: 10⁶). Memory is reserved up front
    /// so pushes never allocate.
    pub fn new(capacity: usize, state_dim: usize, action_dim: usize) -> Result<Self, NnError> {
        if capacity == 0 || state_dim == 0 || action_dim == 0 {
            return Err(NnError(format!(
                "replay buffer needs non-zero capacity and dims, got {capacity}, {state_dim}, {action_dim}"
            )));
        }
        Ok(ReplayBuffer {
            capacity,
            state_dim,
            action_dim,
            s: vec![0.0; capacity * state_dim],
            a: vec![0.0; capacity * action_dim],
            r: vec![0.0; capacity],
            s2: vec![0.0; capacity * state_dim],
            done: vec![0.0; capacity],
            len: 0,
            next: 0,
        })
    }

    /// Maximum number of transitions held.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Number of transitions held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True if nothing has been pushed yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Width of a stored state.
    pub fn state_dim(&self) -> usize {
        self.state_dim
    }

    /// Width of a stored action.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// Stores one transition, overwriting the oldest when full.
    pub fn push(
        &mut self,
        s: &[f32],
        a: &[f32],
        r: f32,
        s2: &[f32],
        done: bool,
    ) -> Result<(), NnError> {
        check_len("pushed state", s, self.state_dim)?;
        check_len("pushed action", a, self.action_dim)?;
        check_len("pushed next state", s2, self.state_dim)?;
        let (i, sd, ad) = (self.next, self.state_dim, self.action_dim);
        self.s[i * sd..][..sd].copy_from_slice(s);
        self.a[i * ad..][..ad].copy_from_slice(a);
        self.r[i] = r;
        self.s2[i * sd..][..sd].copy_from_slice(s2);
        self.done[i] = if done { 1.0 } else { 0.0 };
        self.advance();
        Ok(())
    }

    fn advance(&mut self) {
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Pushes copies of the `n` most recent transitions again, oldest first, so they are sampled
    /// more often (the paper's crash bootstrapping). Returns how many were copied (fewer than
    /// `n` if the buffer holds fewer).
    pub fn duplicate_recent(&mut self, n: usize) -> usize {
        let n = n.min(self.len);
        let (sd, ad, cap) = (self.state_dim, self.action_dim, self.capacity);
        // Slot of the oldest of the n, captured before pushing starts overwriting anything.
        let first = (self.next + cap - n) % cap;
        for k in 0..n {
            let src = (first + k) % cap;
            let dst = self.next;
            self.s.copy_within(src * sd..(src + 1) * sd, dst * sd);
            self.a.copy_within(src * ad..(src + 1) * ad, dst * ad);
            self.r[dst] = self.r[src];
            self.s2.copy_within(src * sd..(src + 1) * sd, dst * sd);
            self.done[dst] = self.done[src];
            self.advance();
        }
        n
    }

    /// Fills `batch` with `batch.len` transitions drawn uniformly with replacement.
    pub fn sample(&self, batch: &mut Batch, rng: &mut Rng) -> Result<(), NnError> {
        if self.is_empty() {
            return Err(NnError::new("cannot sample from an empty replay buffer"));
        }
        batch.validate(self.state_dim, self.action_dim)?;
        let (sd, ad) = (self.state_dim, self.action_dim);
        for row in 0..batch.len {
            let i = rng.below(self.len);
            copy_row(&mut batch.s[row * sd..][..sd], &self.s[i * sd..][..sd]);
            copy_row(&mut batch.a[row * ad..][..ad], &self.a[i * ad..][..ad]);
            batch.r[row] = self.r[i];
            copy_row(&mut batch.s2[row * sd..][..sd], &self.s2[i * sd..][..sd]);
            batch.done[row] = self.done[i];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn push_n(buf: &mut ReplayBuffer, from: usize, n: usize) {
        for k in from..from + n {
            let v = k as f32;
            buf.push(&[v, v], &[v], v, &[v + 0.5, v + 0.5], k.is_multiple_of(2))
                .unwrap();
        }
    }

    #[test]
    fn ring_overwrites_the_oldest_and_samples_only_stored_rows() {
        let mut buf = ReplayBuffer::new(4, 2, 1).unwrap();
        push_n(&mut buf, 0, 6);
        assert_eq!(buf.len(), 4);
        let mut b = Batch::new(64, 2, 1);
        buf.sample(&mut b, &mut Rng::new(1)).unwrap();
        let mut seen = [false; 6];
        for row in 0..64 {
            let v = b.r[row];
            assert!(
                (2.0..=5.0).contains(&v),
                "sampled overwritten transition {v}"
            );
            assert_eq!(b.s[row * 2], v);
            assert_eq!(b.a[row], v);
            assert_eq!(b.s2[row * 2 + 1], v + 0.5);
            assert_eq!(
                b.done[row],
                if (v as usize).is_multiple_of(2) {
                    1.0
                } else {
                    0.0
                }
            );
            seen[v as usize] = true;
        }
        assert!(
            seen[2..].iter().all(|&s| s),
            "uniform sampling missed a row"
        );
    }

    #[test]
    fn duplicate_recent_repeats_the_last_transitions_in_order() {
        let mut buf = ReplayBuffer::new(10, 2, 1).unwrap();
        push_n(&mut buf, 0, 5);
        assert_eq!(buf.duplicate_recent(3), 3);
        assert_eq!(buf.len(), 8);
        assert_eq!(&buf.r[..8], &[0.0, 1.0, 2.0, 3.0, 4.0, 2.0, 3.0, 4.0]);
        assert_eq!(buf.duplicate_recent(50), 8);
        assert_eq!(buf.len(), 10);
    }

    #[test]
    fn wrong_dimensions_are_errors() {
        let mut buf = ReplayBuffer::new(3, 2, 1).unwrap();
        assert!(buf.push(&[0.0], &[0.0], 0.0, &[0.0, 0.0], false).is_err());
        let mut b = Batch::new(4, 2, 1);
        assert!(
            buf.sample(&mut b, &mut Rng::new(0)).is_err(),
            "empty buffer"
        );
        push_n(&mut buf, 0, 1);
        let mut wrong = Batch::new(4, 3, 1);
        assert!(buf.sample(&mut wrong, &mut Rng::new(0)).is_err());
        assert!(ReplayBuffer::new(0, 2, 1).is_err());
    }
}
