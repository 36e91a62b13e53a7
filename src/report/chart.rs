//! Charts for docs/results.md: [`LineChart`] for reward-vs-episode learning curves (Fig. 8–10),
//! with optional moving averages and ±std bands, and [`BinChart`] for the state→action panels
//! (Fig. 4–7: mean action per state bin). Both hand their data to one renderer ([`super::plot`]),
//! so axes, grid, ticks and legend look the same everywhere.

use super::canvas::{Canvas, Rgb};
use super::plot::Plot;
use super::series::Series;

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
