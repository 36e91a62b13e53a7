//! Charts for docs/results.md: [`LineChart`] for reward-vs-episode learning curves (Fig. 8–10),
//! with optional moving averages and ±std bands, and [`BinChart`] for the state→action panels
//! (Fig. 4–7: mean action per state bin). Both hand their data to one renderer ([`super::plot`]),
//! so axes, grid, ticks and legend look the same everywhere.

use super::canvas::{Canvas, Rgb};
use super::plot::Plot;

/// Distinct, colour-blind-tolerant series colours (the "tab10" set), in the order to use them.
pub const PALETTE: [Rgb; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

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

/// A learning-curve chart: reward (y) against episode (x) for one or more methods.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct LineChart {
    /// Centred above the plot.
    pub title: String,
    /// Under the x axis.
    pub x_label: String,
    /// Beside the y axis, reading upwards.
    pub y_label: String,
    /// Drawn in order; later series lie on top.
    pub series: Vec<Series>,
    /// Fixed y range; `None` fits the data (and bands) with round bounds.
    pub y_range: Option<(f64, f64)>,
}

impl LineChart {
    /// An empty chart with its title and axis labels; push series onto `series`.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> LineChart {
        LineChart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..LineChart::default()
        }
    }

    /// Draws the chart on a white `width`×`height` canvas (900×500 suits docs/).
    pub fn render(&self, width: u32, height: u32) -> Canvas {
        let plot = Plot {
            title: &self.title,
            x_label: &self.x_label,
            y_label: &self.y_label,
            series: &self.series,
            y_range: self.y_range,
            markers: false,
        };
        plot.render(width, height)
    }
}

/// A state→action panel (Fig. 4): x is a state bin's centre (speed, angle, margin), y is the mean
/// action in that bin; an empty bin is a NaN y and is skipped (the line joins its neighbours).
#[derive(Clone, Debug, PartialEq)]
pub struct BinChart {
    /// Centred above the plot, e.g. "speed vs. gas / brake".
    pub title: String,
    /// Under the x axis: the state variable and its unit.
    pub x_label: String,
    /// Beside the y axis: the action.
    pub y_label: String,
    /// One series per action shown in this panel.
    pub series: Vec<Series>,
    /// The y range shown; actions live in [−1, 1].
    pub y_range: (f64, f64),
}

impl BinChart {
    /// An empty panel over the action range [−1, 1]; push series onto `series`.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> BinChart {
        BinChart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            y_range: (-1.0, 1.0),
        }
    }

    /// Draws the panel on a white `width`×`height` canvas; [`super::hstack`] joins panels.
    pub fn render(&self, width: u32, height: u32) -> Canvas {
        let plot = Plot {
            title: &self.title,
            x_label: &self.x_label,
            y_label: &self.y_label,
            series: &self.series,
            y_range: Some(self.y_range),
            markers: true,
        };
        plot.render(width, height)
    }
}
