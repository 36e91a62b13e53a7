//! The statistics the reports print, as Agarwal et al. recommend for few-seed deep RL ("Deep
//! RL at the Edge of the Statistical Precipice", NeurIPS 2021, and their `rliable` package):
//! per-seed values with a Student-t 95 % interval of the mean over training seeds; the
//! interquartile mean (IQM) of every seed × track score with a stratified bootstrap interval
//! (tracks are the strata, seeds are resampled within each); and the probability that one row
//! improves on another. Every bootstrap draws from a fixed generator, so the same runs always
//! print the same intervals.

use crate::rng::Rng;

/// Resamples of every bootstrap here (`rliable` defaults to 2,000 for the IQM; more costs only
/// time and steadies the last digit).
pub const BOOTSTRAP_RESAMPLES: usize = 2_000;

/// Mean of `xs` (NaN for none).
pub fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// Sample standard deviation (n − 1 in the denominator; 0 for fewer than two values).
pub fn sample_sd(xs: &[f64]) -> f64 {
    if xs.len() < 2 {
        return 0.0;
    }
    let m = mean(xs);
    (xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (xs.len() - 1) as f64).sqrt()
}

/// The regularised incomplete beta function I_x(a, b), by its continued fraction (modified
/// Lentz), with the symmetry I_x(a, b) = 1 − I_{1−x}(b, a) where that converges faster.
fn incomplete_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    if x > (a + 1.0) / (a + b + 2.0) {
        return 1.0 - incomplete_beta(1.0 - x, b, a);
    }
    let ln_front = libm::lgamma(a + b) - libm::lgamma(a) - libm::lgamma(b)
        + a * libm::log(x)
        + b * libm::log(1.0 - x);
    let tiny = 1e-300;
    let (mut c, mut d) = (1.0, 1.0 - (a + b) * x / (a + 1.0));
    d = 1.0 / if d.abs() < tiny { tiny } else { d };
    let mut f = d;
    for m in 1..300 {
        let m = m as f64;
        for numerator in [
            m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m)),
            -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0)),
        ] {
            d = 1.0 + numerator * d;
            d = 1.0 / if d.abs() < tiny { tiny } else { d };
            c = 1.0 + numerator / c;
            c = if c.abs() < tiny { tiny } else { c };
            f *= c * d;
        }
        if (c * d - 1.0).abs() < 1e-15 {
            break;
        }
    }
    libm::exp(ln_front) * f / a
}

/// P(T ≤ t) for Student's t with `df` degrees of freedom.
pub fn t_cdf(t: f64, df: f64) -> f64 {
    let tail = 0.5 * incomplete_beta(df / (df + t * t), df / 2.0, 0.5);
    if t >= 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// The `p` quantile (0.5 < p < 1) of Student's t with `df` degrees of freedom, by bisection.
pub fn t_quantile(p: f64, df: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1e4);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_cdf(mid, df) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The Student-t 95 % interval of the mean of `xs` (one value per training seed): mean ±
/// t₀.₉₇₅(n − 1) · sd / √n. Both ends are NaN for fewer than two values: one seed says nothing
/// about the spread.
pub fn t_interval(xs: &[f64]) -> (f64, f64) {
    if xs.len() < 2 {
        return (f64::NAN, f64::NAN);
    }
    let n = xs.len() as f64;
    let half = t_quantile(0.975, n - 1.0) * sample_sd(xs) / n.sqrt();
    (mean(xs) - half, mean(xs) + half)
}

/// The interquartile mean: the mean of the middle half of the sorted scores, the outer quarters
/// cut with fractional weight where n is not a multiple of 4 (scipy's `trim_mean(x, 0.25)`, which
/// `rliable` uses, cuts whole values only: ⌊n/4⌋ from each end).
pub fn iqm(scores: &[f64]) -> f64 {
    let mut s = scores.to_vec();
    s.sort_by(f64::total_cmp);
    let cut = s.len() / 4;
    mean(&s[cut..s.len() - cut])
}

/// `matrix[seed][track]` resampled as `rliable`'s stratified bootstrap does: for each track
/// (stratum), as many seeds as there are, drawn with replacement.
fn stratified_resample(matrix: &[Vec<f64>], rng: &mut Rng) -> Vec<Vec<f64>> {
    let seeds = matrix.len() as u64;
    let tracks = matrix.first().map_or(0, Vec::len);
    let mut out = vec![vec![0.0; tracks]; matrix.len()];
    for track in 0..tracks {
        for row in out.iter_mut() {
            row[track] = matrix[(rng.next_u64() % seeds) as usize][track];
        }
    }
    out
}

/// The 2.5 and 97.5 percentiles of `values` (sorted in place).
fn percentile_95(values: &mut [f64]) -> (f64, f64) {
    values.sort_by(f64::total_cmp);
    let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
    (at(0.025), at(0.975))
}

/// The IQM of every score in `matrix[seed][track]` (all rows of one length) and its 95 %
/// stratified bootstrap interval.
pub fn iqm_interval(matrix: &[Vec<f64>]) -> (f64, (f64, f64)) {
    let all: Vec<f64> = matrix.iter().flatten().copied().collect();
    if all.is_empty() {
        return (f64::NAN, (f64::NAN, f64::NAN));
    }
    let mut rng = Rng::new(0x0069_716d);
    let mut iqms: Vec<f64> = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| iqm(&stratified_resample(matrix, &mut rng).concat()))
        .collect();
    (iqm(&all), percentile_95(&mut iqms))
}

/// The probability that a run of `x` scores above a run of `y` on a track, averaged over tracks
/// (`rliable`'s probability of improvement: the Mann–Whitney U statistic per track, ties
/// counting half). `x[seed][track]` and `y[seed][track]` share their tracks.
pub fn probability_of_improvement(x: &[Vec<f64>], y: &[Vec<f64>]) -> f64 {
    let tracks = x.first().map_or(0, Vec::len);
    let per_track = |t: usize| {
        let mut wins = 0.0;
        for a in x {
            for b in y {
                wins += match a[t].total_cmp(&b[t]) {
                    std::cmp::Ordering::Greater => 1.0,
                    std::cmp::Ordering::Equal => 0.5,
                    std::cmp::Ordering::Less => 0.0,
                };
            }
        }
        wins / (x.len() * y.len()) as f64
    };
    (0..tracks).map(per_track).sum::<f64>() / tracks as f64
}

/// [`probability_of_improvement`] and its 95 % stratified bootstrap interval (both rows'
/// seeds resampled within each track).
pub fn improvement_interval(x: &[Vec<f64>], y: &[Vec<f64>]) -> (f64, (f64, f64)) {
    let mut rng = Rng::new(0x0070_6f69);
    let mut values: Vec<f64> = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| {
            let a = stratified_resample(x, &mut rng);
            let b = stratified_resample(y, &mut rng);
            probability_of_improvement(&a, &b)
        })
        .collect();
    (probability_of_improvement(x, y), percentile_95(&mut values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_t_quantiles_are_the_tables() {
        // Two-sided 95 % critical values from any table of Student's t.
        for (df, want) in [
            (1.0, 12.706),
            (2.0, 4.303),
            (4.0, 2.776),
            (9.0, 2.262),
            (30.0, 2.042),
        ] {
            let q = t_quantile(0.975, df);
            assert!((q - want).abs() < 5e-4, "df {df}: {q}");
        }
        assert!((t_cdf(0.0, 5.0) - 0.5).abs() < 1e-12);
        assert!((t_cdf(-2.571, 5.0) - 0.025).abs() < 1e-4);
    }

    #[test]
    fn the_sensor_rows_interval_is_the_one_a_reviewer_computes() {
        // The five seeds of an audit: a t interval of about [43, 812].
        let xs = [171.8, 186.6, 351.6, 500.9, 927.2];
        let (lo, hi) = t_interval(&xs);
        assert!(
            (lo - 43.0).abs() < 1.0 && (hi - 812.0).abs() < 1.0,
            "{lo} {hi}"
        );
        assert!((sample_sd(&[1.0, 2.0, 3.0, 4.0]) - 1.290_994).abs() < 1e-6);
        assert!(t_interval(&[5.0]).0.is_nan(), "one seed has no interval");
    }

    #[test]
    fn the_iqm_cuts_a_quarter_from_each_end() {
        assert_eq!(iqm(&[100.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, -50.0]), 3.5);
        let matrix = vec![
            vec![1.0, 2.0, 3.0],
            vec![4.0, 5.0, 6.0],
            vec![7.0, 8.0, 9.0],
        ];
        let (m, (lo, hi)) = iqm_interval(&matrix);
        assert!(
            lo <= m && m <= hi && lo >= 1.0 && hi <= 9.0,
            "{m} [{lo}, {hi}]"
        );
        let same = vec![vec![2.0; 4]; 3];
        assert_eq!(
            iqm_interval(&same),
            (2.0, (2.0, 2.0)),
            "no spread, no interval"
        );
    }

    #[test]
    fn improvement_is_a_half_for_equals_and_one_for_a_row_always_above() {
        let low = vec![vec![1.0, 2.0], vec![1.5, 2.5]];
        let high = vec![vec![3.0, 4.0], vec![3.5, 4.5]];
        assert_eq!(probability_of_improvement(&high, &low), 1.0);
        assert_eq!(probability_of_improvement(&low, &high), 0.0);
        assert_eq!(probability_of_improvement(&low, &low), 0.5);
        let (p, (lo, hi)) = improvement_interval(&high, &low);
        assert_eq!((p, lo, hi), (1.0, 1.0, 1.0));
    }
}
