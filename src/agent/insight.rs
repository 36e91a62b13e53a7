//! The state→action samples behind the paper's Fig. 4–7: during evaluation every tick's state
//! variable is binned and the mean of the action taken in each bin is kept.
//! speed → gas/brake axis, angle_difference → steer, margin (right − left) → steer.

use crate::json::{FromJson, ToJson};

/// Mean of `y` over equal-width bins of `x` in [lo, hi); values outside are clamped into the
/// end bins so that nothing recorded is lost.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct Binned {
    /// Lower edge of the first bin.
    pub lo: f64,
    /// Upper edge of the last bin.
    pub hi: f64,
    /// Sum of `y` per bin.
    pub sums: Vec<f64>,
    /// Samples per bin.
    pub counts: Vec<u64>,
}

impl Binned {
    /// `bins` empty bins over [lo, hi).
    pub fn new(lo: f64, hi: f64, bins: usize) -> Binned {
        Binned {
            lo,
            hi,
            sums: vec![0.0; bins],
            counts: vec![0; bins],
        }
    }

    /// Adds one sample; non-finite samples are ignored.
    pub fn add(&mut self, x: f64, y: f64) {
        if !x.is_finite() || !y.is_finite() || self.sums.is_empty() {
            return;
        }
        let n = self.sums.len();
        let t = (x - self.lo) / (self.hi - self.lo) * n as f64;
        let i = if t < 0.0 { 0 } else { (t as usize).min(n - 1) };
        self.sums[i] += y;
        self.counts[i] += 1;
    }

    /// Centre of bin `i`.
    pub fn centre(&self, i: usize) -> f64 {
        let w = (self.hi - self.lo) / self.sums.len() as f64;
        self.lo + w * (i as f64 + 0.5)
    }

    /// Mean per bin, `None` where the bin is empty.
    pub fn means(&self) -> Vec<Option<f64>> {
        self.sums
            .iter()
            .zip(&self.counts)
            .map(|(s, &c)| (c > 0).then(|| s / c as f64))
            .collect()
    }

    /// Adds another binning of the same shape into this one.
    pub fn merge(&mut self, other: &Binned) {
        for (a, b) in self.sums.iter_mut().zip(&other.sums) {
            *a += b;
        }
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
    }

    /// Total samples.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }
}

/// The three panels of Fig. 4.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct Insight {
    /// Speed (m/s) → mean gas/brake axis (+1 full gas, −1 full brake).
    pub speed_vs_gas: Binned,
    /// angle_difference (rad) → mean steer (+1 = right).
    pub angle_vs_steer: Binned,
    /// Margin = distance_to_right − distance_to_left (m) → mean steer.
    pub margin_vs_steer: Binned,
}

/// Bins per panel.
pub const INSIGHT_BINS: usize = 24;

impl Default for Insight {
    fn default() -> Self {
        let w = 2.0 * crate::env::consts::TRACK_WIDTH;
        Insight {
            speed_vs_gas: Binned::new(0.0, 100.0, INSIGHT_BINS),
            angle_vs_steer: Binned::new(-1.2, 1.2, INSIGHT_BINS),
            margin_vs_steer: Binned::new(-w, w, INSIGHT_BINS),
        }
    }
}

impl Insight {
    /// Records one tick: the state variables and the agent's (pre-cap) action.
    pub fn record(
        &mut self,
        speed: f64,
        angle_difference: f64,
        margin: f64,
        steer: f64,
        axis: f64,
    ) {
        self.speed_vs_gas.add(speed, axis);
        self.angle_vs_steer.add(angle_difference, steer);
        self.margin_vs_steer.add(margin, steer);
    }

    /// Adds another episode's samples.
    pub fn merge(&mut self, other: &Insight) {
        self.speed_vs_gas.merge(&other.speed_vs_gas);
        self.angle_vs_steer.merge(&other.angle_vs_steer);
        self.margin_vs_steer.merge(&other.margin_vs_steer);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_average_and_clamp() {
        let mut b = Binned::new(0.0, 10.0, 5);
        b.add(1.0, 2.0);
        b.add(1.5, 4.0);
        b.add(-3.0, 1.0); // clamped into bin 0
        b.add(99.0, -1.0); // clamped into the last bin
        b.add(f64::NAN, 5.0); // ignored
        let m = b.means();
        assert_eq!(m[0], Some(7.0 / 3.0));
        assert_eq!(m[1], None);
        assert_eq!(m[4], Some(-1.0));
        assert_eq!(b.total(), 4);
        assert!((b.centre(0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn merge_adds_samples() {
        let mut a = Insight::default();
        let mut b = Insight::default();
        a.record(30.0, 0.1, 1.0, -0.5, 1.0);
        b.record(30.0, 0.1, 1.0, 0.5, 0.0);
        a.merge(&b);
        let m = a.speed_vs_gas.means();
        assert_eq!(m.iter().flatten().count(), 1);
        assert_eq!(*m.iter().flatten().next().unwrap(), 0.5);
        assert_eq!(a.angle_vs_steer.means().iter().flatten().sum::<f64>(), 0.0);
    }
}
