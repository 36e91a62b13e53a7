//! The renderer both chart kinds share: fits round axis ranges to the data, lays out title, tick
//! labels and axis labels around a plot area, draws grid, zero line, bands, lines, moving averages
//! and markers inside it (clipped), and places a legend where it hides the least data.

use super::axis::{nice_ticks, sane_range, tick_labels, ticks_within};
use super::canvas::{line_height, text_height, text_width, Canvas, Rgb};
use super::series::Series;

const BACKGROUND: Rgb = [255, 255, 255];
const GRID: Rgb = [232, 232, 232];
const FRAME: Rgb = [170, 170, 170];
const AXIS: Rgb = [90, 90, 90];
const ZERO: Rgb = [120, 120, 120];
const TEXT: Rgb = [40, 40, 40];
/// Opacity of a ±std band.
const BAND_ALPHA: f64 = 0.18;
/// How far raw data under a moving average is faded towards white.
const RAW_FADE: f64 = 0.55;

/// What both chart kinds hand the shared renderer.
pub(super) struct Plot<'a> {
    pub(super) title: &'a str,
    pub(super) x_label: &'a str,
    pub(super) y_label: &'a str,
    pub(super) series: &'a [Series],
    pub(super) y_range: Option<(f64, f64)>,
    /// Dots at the data points, and lines bridging skipped points rather than breaking.
    pub(super) markers: bool,
}

/// Maps data to pixels inside the plot area (origin at the area's top-left).
struct Frame {
    x: (f64, f64),
    y: (f64, f64),
    width: f64,
    height: f64,
}

impl Frame {
    fn px(&self, x: f64) -> f64 {
        (x - self.x.0) / (self.x.1 - self.x.0) * (self.width - 1.0) + 0.5
    }

    fn py(&self, y: f64) -> f64 {
        (1.0 - (y - self.y.0) / (self.y.1 - self.y.0)) * (self.height - 1.0) + 0.5
    }

    fn at(&self, (x, y): (f64, f64)) -> (f64, f64) {
        (self.px(x), self.py(y))
    }
}

fn finite(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite()
}

fn mix(color: Rgb, toward: Rgb, t: f64) -> Rgb {
    let mut out = color;
    for (o, w) in out.iter_mut().zip(toward) {
        *o = (f64::from(*o) * (1.0 - t) + f64::from(w) * t).round() as u8;
    }
    out
}

/// The axis range that runs from the first tick to the last.
fn span(ticks: &[f64]) -> (f64, f64) {
    match (ticks.first(), ticks.last()) {
        (Some(&lo), Some(&hi)) => sane_range(lo, hi),
        _ => (0.0, 1.0),
    }
}

/// Smallest and largest of the finite values, if any.
fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((v.min(lo), v.max(hi))),
        })
}

impl Plot<'_> {
    fn x_extent(&self) -> Option<(f64, f64)> {
        let points = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().filter(|p| finite(p)).map(|p| p.0));
        let bands = self
            .series
            .iter()
            .flat_map(|s| s.band.iter().flatten().map(|b| b.0));
        extent(points.chain(bands))
    }

    fn y_extent(&self) -> Option<(f64, f64)> {
        let points = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().filter(|p| finite(p)).map(|p| p.1));
        let bands = self.series.iter().flat_map(|s| {
            s.band
                .iter()
                .flatten()
                .filter(|b| b.0.is_finite())
                .flat_map(|b| [b.1, b.2])
        });
        extent(points.chain(bands))
    }

    /// Lays out and draws the whole chart on a white `width`×`height` canvas.
    pub(super) fn render(&self, width: u32, height: u32) -> Canvas {
        let mut canvas = Canvas::new(width, height, BACKGROUND);
        let (width, height) = (i64::from(canvas.width()), i64::from(canvas.height()));
        let s = ((width.min(height) + 110) / 220).clamp(1, 4) as u32;
        let si = i64::from(s);
        let pad = 6 * si;
        let tick_len = 2 * si;

        let (x0, x1) = self.x_extent().unwrap_or((0.0, 1.0));
        let x_ticks = nice_ticks(x0, x1, (width / (60 * si)).clamp(2, 12) as usize);
        let x_range = span(&x_ticks);
        let y_target = (height / (36 * si)).clamp(2, 12) as usize;
        let (y_ticks, y_range) = match self.y_range {
            Some((lo, hi)) => {
                let (lo, hi) = sane_range(lo, hi);
                let margin = (hi - lo) * 0.04;
                (ticks_within(lo, hi, y_target), (lo - margin, hi + margin))
            }
            None => {
                let (lo, hi) = self.y_extent().unwrap_or((0.0, 1.0));
                let ticks = nice_ticks(lo, hi, y_target);
                let range = span(&ticks);
                (ticks, range)
            }
        };
        let x_labels = tick_labels(&x_ticks);
        let y_labels = tick_labels(&y_ticks);

        let title_scale = if text_width(self.title, s + 1) as i64 + 2 * pad <= width {
            s + 1
        } else {
            s
        };
        let title_h = if self.title.is_empty() {
            0
        } else {
            i64::from(line_height(title_scale)) + pad
        };
        let label_h = i64::from(line_height(s));
        let y_label_w = if self.y_label.is_empty() { 0 } else { label_h };
        let y_tick_w = y_labels
            .iter()
            .map(|l| i64::from(text_width(l, s)))
            .max()
            .unwrap_or(0);
        let last_x_w = x_labels.last().map_or(0, |l| i64::from(text_width(l, s)));
        let x_label_h = if self.x_label.is_empty() { 0 } else { label_h };

        let left = pad + y_label_w + pad + y_tick_w + tick_len + si;
        let right = pad + last_x_w / 2;
        let top = pad + title_h + pad;
        let bottom = pad + x_label_h + label_h + tick_len + 3 * si;
        let plot_w = (width - left - right).max(1);
        let plot_h = (height - top - bottom).max(1);
        let frame = Frame {
            x: x_range,
            y: y_range,
            width: plot_w as f64,
            height: plot_h as f64,
        };

        let area = self.plot_area(&frame, &x_ticks, &y_ticks, s);
        canvas.blit(&area, left, top);
        let (l, t, r, b) = (
            left as f64 - 0.5,
            top as f64 - 0.5,
            (left + plot_w) as f64 - 0.5,
            (top + plot_h) as f64 - 0.5,
        );
        for (from, to) in [((l, t), (r, t)), ((r, t), (r, b))] {
            canvas.line(from, to, 1.0, FRAME);
        }
        for (from, to) in [((l, t), (l, b)), ((l, b), (r, b))] {
            canvas.line(from, to, 1.0, AXIS);
        }

        let th = i64::from(text_height(s));
        for (tick, label) in x_ticks.iter().zip(&x_labels) {
            let x = left + frame.px(*tick).floor() as i64;
            canvas.fill_rect(x, top + plot_h, si, tick_len, AXIS);
            let lw = i64::from(text_width(label, s));
            canvas.text(x - lw / 2, top + plot_h + tick_len + si * 2, label, s, TEXT);
        }
        for (tick, label) in y_ticks.iter().zip(&y_labels) {
            let y = top + frame.py(*tick).floor() as i64;
            canvas.fill_rect(left - tick_len - 1, y, tick_len, si, AXIS);
            let lw = i64::from(text_width(label, s));
            canvas.text(left - tick_len - si - 1 - lw, y - th / 2, label, s, TEXT);
        }
        let xw = i64::from(text_width(self.x_label, s));
        canvas.text(
            left + (plot_w - xw) / 2,
            height - pad - label_h + si,
            self.x_label,
            s,
            TEXT,
        );
        let yw = i64::from(text_width(self.y_label, s));
        canvas.text_vertical(pad, top + (plot_h - yw) / 2, self.y_label, s, TEXT);
        let tw = i64::from(text_width(self.title, title_scale));
        canvas.text((width - tw) / 2, pad, self.title, title_scale, TEXT);

        self.legend(&mut canvas, &frame, (left, top), s);
        canvas
    }

    /// The inside of the axes: grid, zero line, bands, lines, averages and markers, drawn on
    /// their own canvas so that everything is clipped to the plot area.
    fn plot_area(&self, frame: &Frame, x_ticks: &[f64], y_ticks: &[f64], s: u32) -> Canvas {
        let (w, h) = (frame.width, frame.height);
        let mut area = Canvas::new(w as u32, h as u32, BACKGROUND);
        let s = f64::from(s);
        for &t in x_ticks {
            let x = frame.px(t).floor() + 0.5;
            area.line((x, 0.5), (x, h - 0.5), 1.0, GRID);
        }
        for &t in y_ticks {
            let y = frame.py(t).floor() + 0.5;
            area.line((0.5, y), (w - 0.5, y), 1.0, GRID);
        }
        if frame.y.0 < 0.0 && 0.0 < frame.y.1 {
            let y = frame.py(0.0).floor() + 0.5;
            area.dashed_line((0.5, y), (w - 0.5, y), 1.0, (4.0 * s, 3.0 * s), ZERO);
        }
        for series in self.series {
            let band = series
                .band
                .iter()
                .flatten()
                .filter(|b| [b.0, b.1, b.2].iter().all(|v| v.is_finite()));
            let columns: Vec<(f64, f64, f64)> = band
                .map(|b| (frame.px(b.0), frame.py(b.2), frame.py(b.1)))
                .collect();
            for pair in columns.windows(2) {
                area.fill_band(pair[0], pair[1], series.color, BAND_ALPHA);
            }
        }
        for series in self.series {
            let (color, thickness) = match series.moving_average {
                Some(_) => (mix(series.color, BACKGROUND, RAW_FADE), 0.5 + 0.5 * s),
                None => (series.color, 1.0 + 0.75 * s),
            };
            self.polyline(&mut area, frame, &series.points, color, thickness);
        }
        for series in self.series {
            if let Some(smoothed) = series.smoothed() {
                self.polyline(&mut area, frame, &smoothed, series.color, 1.0 + s);
            }
        }
        if self.markers {
            for series in self.series {
                for p in series.points.iter().filter(|p| finite(p)) {
                    area.fill_circle(frame.at(*p), 2.5 + s, BACKGROUND);
                    area.fill_circle(frame.at(*p), 1.5 + s, series.color);
                }
            }
        }
        area
    }

    /// Joins consecutive finite points; a non-finite point breaks the line unless markers are on.
    fn polyline(
        &self,
        area: &mut Canvas,
        frame: &Frame,
        points: &[(f64, f64)],
        color: Rgb,
        thickness: f64,
    ) {
        // A run of one point has no segment, so it gets a dot to stay visible.
        let dot = |area: &mut Canvas, run: &[(f64, f64)]| {
            if let [only] = run {
                area.fill_circle(*only, thickness, color);
            }
        };
        let mut run: Vec<(f64, f64)> = Vec::new();
        for p in points {
            if !finite(p) {
                if !self.markers {
                    dot(area, &run);
                    run.clear();
                }
                continue;
            }
            let here = frame.at(*p);
            if let Some(&previous) = run.last() {
                area.line(previous, here, thickness, color);
            }
            run.push(here);
        }
        dot(area, &run);
    }

    /// A boxed legend in whichever inside corner of the plot area covers the fewest data points.
    fn legend(&self, canvas: &mut Canvas, frame: &Frame, (left, top): (i64, i64), s: u32) {
        let entries: Vec<&Series> = self.series.iter().filter(|s| !s.name.is_empty()).collect();
        if entries.is_empty() {
            return;
        }
        let si = i64::from(s);
        let (pad, swatch, row) = (5 * si, 12 * si, i64::from(line_height(s)) + 2 * si);
        let name_w = entries
            .iter()
            .map(|e| i64::from(text_width(&e.name, s)))
            .max()
            .unwrap_or(0);
        let (box_w, box_h) = (
            pad * 3 + swatch + name_w,
            pad * 2 + row * entries.len() as i64 - 2 * si,
        );
        let (area_w, area_h) = (frame.width as i64, frame.height as i64);
        let margin = 4 * si;
        let corners = [
            (margin, margin),
            (area_w - box_w - margin, margin),
            (area_w - box_w - margin, area_h - box_h - margin),
            (margin, area_h - box_h - margin),
        ];
        let covered = |&(cx, cy): &(i64, i64)| {
            let pixels = self
                .series
                .iter()
                .flat_map(|s| s.points.iter().filter(|p| finite(p)))
                .map(|p| frame.at(*p));
            pixels
                .filter(|&(x, y)| {
                    x >= cx as f64
                        && x <= (cx + box_w) as f64
                        && y >= cy as f64
                        && y <= (cy + box_h) as f64
                })
                .count()
        };
        let (bx, by) = corners
            .iter()
            .copied()
            .min_by_key(covered)
            .unwrap_or(corners[0]);
        let (bx, by) = (left + bx, top + by);
        canvas.fill_rect(bx, by, box_w, box_h, FRAME);
        canvas.fill_rect(bx + 1, by + 1, box_w - 2, box_h - 2, BACKGROUND);
        for (i, entry) in entries.iter().enumerate() {
            let y = by + pad + row * i as i64;
            let mid = (y + i64::from(text_height(s)) / 2) as f64 + 0.5;
            let from = ((bx + pad) as f64, mid);
            canvas.line(
                from,
                ((bx + pad + swatch) as f64, mid),
                1.0 + f64::from(s),
                entry.color,
            );
            canvas.text(bx + pad * 2 + swatch, y, &entry.name, s, TEXT);
        }
    }
}
