//! Charts as PNG images, drawn in pure Rust (natively and in wasm) for docs/results.md: learning
//! curves like the paper's Fig. 8–10 and state→action panels like Fig. 4–7.
//!
//! [`Canvas`] is the raster with its drawing primitives and PNG encoding; [`LineChart`] and
//! [`BinChart`] lay out axes, round ticks, grid, series and legend on it; [`hstack`] puts panels
//! side by side. Text uses a built-in bitmap font, so no font files are needed anywhere.

mod axis;
mod canvas;
mod chart;
mod font;
mod plot;
mod series;

pub use axis::{nice_ticks, tick_labels};
pub use canvas::{hstack, line_height, text_height, text_width, Canvas, Rgb, MAX_SIDE};
pub use chart::{BinChart, LineChart, PALETTE};
pub use series::{moving_average, Series};

pub mod runs;
pub mod stats;
pub mod table5;
#[cfg(test)]
mod tests;
