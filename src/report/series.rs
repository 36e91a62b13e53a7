//! The data a chart draws: named, coloured series of points, with the moving average and the
//! band drawn over and behind them.

use super::canvas::Rgb;

/// One named, coloured data series: a learning curve, or one action's mean per state bin.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend entry; an empty name is left out of the legend.
    pub name: String,
    /// `(x, y)` in x order; a non-finite point is skipped (a line chart breaks its line there).
    pub points: Vec<(f64, f64)>,
    /// Line and marker colour.
    pub color: Rgb,
    /// Window, in points, of a trailing moving average drawn over the (then faded) raw data.
    pub moving_average: Option<usize>,
    /// Shaded band as `(x, low, high)`, e.g. mean ± std over seeds or ensemble members.
    pub band: Option<Vec<(f64, f64, f64)>>,
}

impl Series {
    /// A plain series with no moving average and no band.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, color: Rgb) -> Series {
        Series {
            name: name.into(),
            points,
            color,
            moving_average: None,
            band: None,
        }
    }

    /// The same series with a trailing moving average of `window` points drawn over it.
    pub fn with_moving_average(mut self, window: usize) -> Series {
        self.moving_average = Some(window);
        self
    }

    /// The same series with a shaded `(x, low, high)` band behind it.
    pub fn with_band(mut self, band: Vec<(f64, f64, f64)>) -> Series {
        self.band = Some(band);
        self
    }

    /// The moving-average overlay as points, if one was asked for.
    pub(super) fn smoothed(&self) -> Option<Vec<(f64, f64)>> {
        let window = self.moving_average?;
        let ys: Vec<f64> = self.points.iter().map(|p| p.1).collect();
        let xs = self.points.iter().map(|p| p.0);
        Some(xs.zip(moving_average(&ys, window)).collect())
    }
}

/// Trailing moving average: entry `i` is the mean of the finite values among
/// `values[i + 1 - window ..= i]` (fewer at the start), or NaN if there are none. A window of 0
/// acts as 1.
pub fn moving_average(values: &[f64], window: usize) -> Vec<f64> {
    let window = window.max(1);
    let (mut sum, mut count) = (0.0, 0usize);
    let mut out = Vec::with_capacity(values.len());
    for (i, &v) in values.iter().enumerate() {
        if v.is_finite() {
            sum += v;
            count += 1;
        }
        if let Some(&old) = i.checked_sub(window).and_then(|j| values.get(j)) {
            if old.is_finite() {
                sum -= old;
                count -= 1;
            }
        }
        out.push(if count > 0 {
            sum / count as f64
        } else {
            f64::NAN
        });
    }
    out
}
