//! Axis ranges and "nice" tick values (1, 2 or 5 times a power of ten) with their labels, so chart
//! axes read as round numbers whatever the data.

/// Values beyond this magnitude are clamped before ranging, so `max - min` stays finite.
const LIMIT: f64 = 1e300;

/// A usable `(low, high)` range from the data's extent: non-finite bounds fall back to `(0, 1)`,
/// reversed bounds are swapped, and an empty or constant range is widened around its value.
pub fn sane_range(min: f64, max: f64) -> (f64, f64) {
    if !min.is_finite() || !max.is_finite() {
        return (0.0, 1.0);
    }
    let (lo, hi) = (min.min(max).max(-LIMIT), max.max(min).min(LIMIT));
    let scale = lo.abs().max(hi.abs());
    if hi - lo <= scale * 1e-12 {
        let mid = (lo + hi) / 2.0;
        let pad = if mid == 0.0 { 1.0 } else { mid.abs() * 0.1 };
        return (mid - pad, mid + pad);
    }
    (lo, hi)
}

/// The smallest of 1, 2, 5 × 10^k that is at least `raw` (positive and finite).
fn nice_step(raw: f64) -> f64 {
    let magnitude = 10f64.powf(raw.log10().floor());
    let norm = raw / magnitude;
    let nice = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .find(|&n| norm <= n * (1.0 + 1e-9))
        .unwrap_or(10.0);
    nice * magnitude
}

/// Round tick values spaced evenly that cover `[min, max]`: the first is ≤ `min`, the last is ≥
/// `max`, and there are about `target` of them (at least 2). The chart's axis runs from the first
/// tick to the last. Bad input (NaN, infinite, equal bounds) is repaired by `sane_range`.
pub fn nice_ticks(min: f64, max: f64, target: usize) -> Vec<f64> {
    let (lo, hi) = sane_range(min, max);
    let intervals = target.clamp(2, 50) - 1;
    let step = nice_step((hi - lo) / intervals as f64);
    let first = (lo / step).floor();
    let last = (hi / step).ceil();
    // Bounded by the choice of step; the cap only guards against float surprises.
    let count = ((last - first) as i64).clamp(1, 200);
    (0..=count)
        .map(|k| (first + k as f64) * step + 0.0)
        .collect()
}

/// Round tick values spaced evenly inside a fixed `[min, max]` (a chart whose range is given, such
/// as actions in [−1, 1]); the bounds themselves are included when they are round.
pub fn ticks_within(min: f64, max: f64, target: usize) -> Vec<f64> {
    let (lo, hi) = sane_range(min, max);
    let slack = (hi - lo) * 1e-9;
    nice_ticks(lo, hi, target)
        .into_iter()
        .filter(|t| *t >= lo - slack && *t <= hi + slack)
        .collect()
}

/// Labels for a list of evenly spaced ticks, all with the same number of decimals: thousands as
/// `40k` when the values are large and the spacing allows, scientific notation for extremes.
pub fn tick_labels(ticks: &[f64]) -> Vec<String> {
    let step = match ticks {
        [a, b, ..] => (b - a).abs(),
        _ => 1.0,
    };
    let biggest = ticks.iter().fold(0f64, |m, t| m.max(t.abs()));
    let zero_if_tiny = |t: f64| if t.abs() < step * 1e-6 { 0.0 } else { t };
    let decimals = |step: f64| (-(step.log10() + 1e-9).floor()).clamp(0.0, 12.0) as usize;
    ticks
        .iter()
        .map(|&t| {
            let t = zero_if_tiny(t);
            if t == 0.0 {
                "0".to_string()
            } else if biggest >= 1e7 || step < 1e-4 {
                format!("{t:.1e}")
            } else if biggest >= 1e4 && step >= 1e3 {
                format!("{:.*}k", decimals(step / 1e3), t / 1e3)
            } else {
                format!("{:.*}", decimals(step), t)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_round_cover(min: f64, max: f64, target: usize) -> Vec<f64> {
        let ticks = nice_ticks(min, max, target);
        assert!(ticks.len() >= 2, "{ticks:?}");
        assert!(
            ticks[0] <= min && *ticks.last().unwrap_or(&f64::NAN) >= max,
            "{ticks:?}"
        );
        let step = ticks[1] - ticks[0];
        let mantissa = step / 10f64.powf(step.log10().floor());
        assert!(
            [1.0, 2.0, 5.0].iter().any(|m| (mantissa - m).abs() < 1e-9),
            "step {step}"
        );
        for t in &ticks {
            assert!(
                ((t / step).round() * step - t).abs() < step * 1e-9,
                "{t} not round"
            );
        }
        assert!(ticks.len() <= target + 3, "{ticks:?}");
        ticks
    }

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(
            assert_round_cover(0.0, 500.0, 6),
            vec![0.0, 100.0, 200.0, 300.0, 400.0, 500.0]
        );
        assert_round_cover(1.0, 487.0, 6);
        assert_round_cover(-312.5, 77_162.0, 6);
        assert_round_cover(0.013, 0.0171, 5);
        assert_round_cover(-1.0, 1.0, 5);
        assert_round_cover(1e9, 1e9 + 3.0, 4);
    }

    #[test]
    fn degenerate_ranges_are_widened() {
        assert_eq!(sane_range(5.0, 5.0), (4.5, 5.5));
        assert_eq!(sane_range(0.0, 0.0), (-1.0, 1.0));
        assert_eq!(sane_range(f64::NAN, 1.0), (0.0, 1.0));
        assert_eq!(sane_range(3.0, 1.0), (1.0, 3.0));
        let ticks = nice_ticks(-f64::MAX, f64::MAX, 5);
        assert!(ticks.len() >= 2 && ticks.iter().all(|t| t.is_finite()));
    }

    #[test]
    fn fixed_ranges_keep_ticks_inside() {
        assert_eq!(ticks_within(-1.0, 1.0, 5), vec![-1.0, -0.5, 0.0, 0.5, 1.0]);
        assert!(ticks_within(0.0, 83_000.0, 5)
            .iter()
            .all(|t| (0.0..=83_000.0).contains(t)));
    }

    #[test]
    fn labels_are_short_and_consistent() {
        assert_eq!(tick_labels(&[-0.5, 0.0, 0.5]), ["-0.5", "0", "0.5"]);
        assert_eq!(tick_labels(&[0.0, 20_000.0, 40_000.0]), ["0", "20k", "40k"]);
        assert_eq!(tick_labels(&[0.0, 2_500.0, 5_000.0]), ["0", "2500", "5000"]);
        assert_eq!(tick_labels(&[0.1 * 3.0, 0.4]), ["0.3", "0.4"]);
        assert_eq!(tick_labels(&[-1e-17, 1.0]), ["0", "1"]);
        assert_eq!(tick_labels(&[0.0, 2e7]), ["0", "2.0e7"]);
    }
}
