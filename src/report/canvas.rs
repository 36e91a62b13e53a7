//! A small RGB raster with the drawing primitives the charts need (rectangles, thick lines, dashes,
//! dots, shaded bands, bitmap text) and PNG output. Everything is clipped to the canvas, and
//! non-finite coordinates draw nothing, so data can never make drawing panic.

use std::path::Path;

use super::font::{glyph_rows, ADVANCE, CAP_HEIGHT, LINE_HEIGHT};

/// A colour as red, green, blue bytes.
pub type Rgb = [u8; 3];

/// Largest width or height a canvas takes, in pixels; larger requests are clamped, so a bad size
/// cannot ask for more than about 200 MB.
pub const MAX_SIDE: u32 = 8_192;

/// An RGB image in memory, row-major from the top-left, 3 bytes per pixel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Canvas {
    width: u32,
    height: u32,
    pixels: Vec<u8>,
}

/// Width in pixels that `text` takes when drawn with [`Canvas::text`] at `scale`.
pub fn text_width(text: &str, scale: u32) -> u32 {
    let n = u32::try_from(text.chars().count()).unwrap_or(u32::MAX);
    // The last glyph needs no spacing column after it.
    n.saturating_mul(ADVANCE * scale.max(1))
        .saturating_sub(scale.max(1))
}

/// Height in pixels of a capital letter drawn at `scale` (what centring text on a point uses).
pub fn text_height(scale: u32) -> u32 {
    CAP_HEIGHT * scale.max(1)
}

/// Height in pixels of one line of text at `scale`, descender and spacing included.
pub fn line_height(scale: u32) -> u32 {
    LINE_HEIGHT * scale.max(1)
}

/// Places canvases side by side, top-aligned, on the background of the first (white if none), so
/// several chart panels become one image.
pub fn hstack(canvases: &[Canvas]) -> Canvas {
    let background = canvases
        .first()
        .and_then(|c| c.pixel(0, 0))
        .unwrap_or([255, 255, 255]);
    let width = canvases.iter().fold(0u32, |w, c| w.saturating_add(c.width));
    let height = canvases.iter().map(|c| c.height).max().unwrap_or(1);
    let mut out = Canvas::new(width, height, background);
    let mut x = 0i64;
    for c in canvases {
        out.blit(c, x, 0);
        x += i64::from(c.width);
    }
    out
}

impl Canvas {
    /// A canvas filled with `background`; each side is clamped to `1..=MAX_SIDE` pixels.
    pub fn new(width: u32, height: u32, background: Rgb) -> Canvas {
        let width = width.clamp(1, MAX_SIDE);
        let height = height.clamp(1, MAX_SIDE);
        let pixels = background.repeat(width as usize * height as usize);
        Canvas {
            width,
            height,
            pixels,
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The raw RGB bytes, row-major from the top-left (e.g. to hand to a browser's ImageData).
    pub fn pixels(&self) -> &[u8] {
        &self.pixels
    }

    /// The colour at (`x`, `y`), or `None` outside the canvas.
    pub fn pixel(&self, x: u32, y: u32) -> Option<Rgb> {
        let i = self.index(i64::from(x), i64::from(y))?;
        Some([self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]])
    }

    fn index(&self, x: i64, y: i64) -> Option<usize> {
        let inside =
            (0..i64::from(self.width)).contains(&x) && (0..i64::from(self.height)).contains(&y);
        inside.then(|| (y as usize * self.width as usize + x as usize) * 3)
    }

    /// Paints one pixel; outside the canvas does nothing.
    pub fn set_pixel(&mut self, x: i64, y: i64, color: Rgb) {
        if let Some(i) = self.index(x, y) {
            self.pixels[i..i + 3].copy_from_slice(&color);
        }
    }

    /// Mixes `color` into one pixel with opacity `alpha` in [0, 1] (clamped; NaN draws nothing).
    pub fn blend_pixel(&mut self, x: i64, y: i64, color: Rgb, alpha: f64) {
        if alpha.is_nan() || alpha <= 0.0 {
            return;
        }
        let a = alpha.min(1.0);
        if let Some(i) = self.index(x, y) {
            for (dst, src) in self.pixels[i..i + 3].iter_mut().zip(color) {
                *dst = (f64::from(*dst) * (1.0 - a) + f64::from(src) * a).round() as u8;
            }
        }
    }

    /// Fills the `w`×`h` rectangle whose top-left corner is (`x`, `y`), clipped to the canvas.
    pub fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, color: Rgb) {
        let x0 = x.max(0);
        let y0 = y.max(0);
        let x1 = x.saturating_add(w).min(i64::from(self.width));
        let y1 = y.saturating_add(h).min(i64::from(self.height));
        for yy in y0..y1 {
            for xx in x0..x1 {
                self.set_pixel(xx, yy, color);
            }
        }
    }

    /// Calls `paint(x, y, coverage)` for every canvas pixel whose centre lies within `reach` of
    /// the segment `a`–`b`, with an anti-aliased coverage in (0, 1]. The work is bounded by the
    /// canvas size whatever the coordinates.
    fn cover_segment(&mut self, a: (f64, f64), b: (f64, f64), reach: f64, color: Rgb) {
        if ![a.0, a.1, b.0, b.1, reach].iter().all(|v| v.is_finite()) {
            return;
        }
        let x0 = (a.0.min(b.0) - reach - 1.0).floor().max(0.0) as i64;
        let x1 = (a.0.max(b.0) + reach + 1.0)
            .ceil()
            .min(f64::from(self.width)) as i64;
        let y0 = (a.1.min(b.1) - reach - 1.0).floor().max(0.0) as i64;
        let y1 = (a.1.max(b.1) + reach + 1.0)
            .ceil()
            .min(f64::from(self.height)) as i64;
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        for y in y0..y1 {
            for x in x0..x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let t = if len2 > 0.0 {
                    (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = ((px - a.0 - t * dx).powi(2) + (py - a.1 - t * dy).powi(2)).sqrt();
                self.blend_pixel(x, y, color, (reach + 0.5 - d).min(1.0));
            }
        }
    }

    /// Draws a straight line `thickness` pixels wide with round ends (pixel centres are at
    /// `k + 0.5`, so a 1-pixel line on such a coordinate is crisp).
    pub fn line(&mut self, from: (f64, f64), to: (f64, f64), thickness: f64, color: Rgb) {
        self.cover_segment(from, to, thickness.max(0.0) / 2.0, color);
    }

    /// Draws a dashed line: `dash` pixels drawn, `gap` pixels skipped, repeating from `from`.
    pub fn dashed_line(
        &mut self,
        from: (f64, f64),
        to: (f64, f64),
        thickness: f64,
        (dash, gap): (f64, f64),
        color: Rgb,
    ) {
        let length = (to.0 - from.0).hypot(to.1 - from.1);
        let period = dash.max(1.0) + gap.max(0.0);
        if !length.is_finite() || !period.is_finite() || length / period > 1e5 {
            return;
        }
        let at = |s: f64| {
            let t = if length > 0.0 { s / length } else { 0.0 };
            (from.0 + (to.0 - from.0) * t, from.1 + (to.1 - from.1) * t)
        };
        let mut s = 0.0;
        while s < length {
            self.line(at(s), at((s + dash.max(1.0)).min(length)), thickness, color);
            s += period;
        }
    }

    /// Draws a filled disc of `radius` pixels around `centre` (scatter points).
    pub fn fill_circle(&mut self, centre: (f64, f64), radius: f64, color: Rgb) {
        self.cover_segment(centre, centre, radius.max(0.0), color);
    }

    /// Shades, with opacity `alpha`, the area between two vertical edges: `left` and `right` are
    /// each `(x, y_top, y_bottom)`, and the top and bottom run straight between them (one
    /// segment of a ±std band). Columns are half-open, so adjacent segments do not overlap.
    pub fn fill_band(
        &mut self,
        left: (f64, f64, f64),
        right: (f64, f64, f64),
        color: Rgb,
        alpha: f64,
    ) {
        let all = [left.0, left.1, left.2, right.0, right.1, right.2];
        if !all.iter().all(|v| v.is_finite()) || right.0 <= left.0 {
            return;
        }
        let x0 = left.0.round().max(0.0) as i64;
        let x1 = right.0.round().min(f64::from(self.width)) as i64;
        for x in x0..x1 {
            let t = ((x as f64 + 0.5 - left.0) / (right.0 - left.0)).clamp(0.0, 1.0);
            let top = left.1 + (right.1 - left.1) * t;
            let bottom = left.2 + (right.2 - left.2) * t;
            let y0 = top.min(bottom).round().max(0.0) as i64;
            let y1 = top.max(bottom).round().min(f64::from(self.height)) as i64;
            for y in y0..y1 {
                self.blend_pixel(x, y, color, alpha);
            }
        }
    }

    /// Writes `text` with the built-in bitmap font, each font pixel a `scale`×`scale` block; (`x`,
    /// `y`) is the top-left of the first capital. Newlines are not interpreted.
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: u32, color: Rgb) {
        self.glyph_blocks(text, scale, |canvas, gx, gy, s| {
            canvas.fill_rect(x.saturating_add(gx), y.saturating_add(gy), s, s, color);
        });
    }

    /// Writes `text` turned a quarter-turn anticlockwise, reading bottom to top (a y-axis label);
    /// (`x`, `y`) is the top-left of the turned text's bounding box, which is
    /// [`line_height`] wide and [`text_width`] tall.
    pub fn text_vertical(&mut self, x: i64, y: i64, text: &str, scale: u32, color: Rgb) {
        let height = i64::from(text_width(text, scale));
        self.glyph_blocks(text, scale, |canvas, gx, gy, s| {
            let top = y.saturating_add(height).saturating_sub(gx + s);
            canvas.fill_rect(x.saturating_add(gy), top, s, s, color);
        });
    }

    /// Visits every inked font pixel of `text` as a block at offset (`gx`, `gy`) from the text's
    /// top-left, `s` pixels square.
    fn glyph_blocks(
        &mut self,
        text: &str,
        scale: u32,
        mut block: impl FnMut(&mut Self, i64, i64, i64),
    ) {
        let s = i64::from(scale.clamp(1, 64));
        let max_chars = (self.width.max(self.height) as usize) / ADVANCE as usize + 1;
        for (i, c) in text.chars().take(max_chars).enumerate() {
            let left = i as i64 * i64::from(ADVANCE) * s;
            for (row, bits) in glyph_rows(c).iter().enumerate() {
                for col in 0..5i64 {
                    if bits & (0b10000 >> col) != 0 {
                        block(self, left + col * s, row as i64 * s, s);
                    }
                }
            }
        }
    }

    /// Copies `src` onto this canvas with its top-left at (`x`, `y`), clipped.
    pub fn blit(&mut self, src: &Canvas, x: i64, y: i64) {
        for sy in 0..src.height {
            for sx in 0..src.width {
                if let Some(c) = src.pixel(sx, sy) {
                    self.set_pixel(
                        x.saturating_add(i64::from(sx)),
                        y.saturating_add(i64::from(sy)),
                        c,
                    );
                }
            }
        }
    }

    /// Encodes the canvas as an 8-bit RGB PNG file in memory.
    pub fn to_png(&self) -> Result<Vec<u8>, String> {
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder
            .write_header()
            .map_err(|e| format!("cannot write PNG header: {e}"))?;
        writer
            .write_image_data(&self.pixels)
            .map_err(|e| format!("cannot write PNG data: {e}"))?;
        writer
            .finish()
            .map_err(|e| format!("cannot finish PNG: {e}"))?;
        Ok(out)
    }

    /// Encodes the canvas as PNG and writes it to `path` (native targets; wasm has no files).
    pub fn save_png(&self, path: &Path) -> Result<(), String> {
        let bytes = self.to_png()?;
        crate::files::write_atomic(path, &bytes)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WHITE: Rgb = [255, 255, 255];
    const RED: Rgb = [255, 0, 0];

    fn ink(c: &Canvas, x0: u32, y0: u32, x1: u32, y1: u32) -> usize {
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| c.pixel(x, y) != Some(WHITE))
            .count()
    }

    #[test]
    fn sizes_are_clamped() {
        let c = Canvas::new(0, 100_000, WHITE);
        assert_eq!((c.width(), c.height()), (1, MAX_SIDE));
        assert_eq!(c.pixels().len(), MAX_SIDE as usize * 3);
    }

    #[test]
    fn text_puts_ink_inside_its_box_only() {
        let mut c = Canvas::new(100, 40, WHITE);
        c.text(10, 10, "Ag", 2, RED);
        let w = text_width("Ag", 2);
        assert_eq!(w, 22);
        assert!(ink(&c, 10, 10, 10 + w, 10 + line_height(2)) > 40);
        assert_eq!(
            ink(&c, 0, 0, 100, 40),
            ink(&c, 10, 10, 10 + w, 10 + line_height(2))
        );
        // The top-left of 'A' is paper, its top bar is ink, and 'g' descends below the baseline.
        assert_eq!(c.pixel(10, 10), Some(WHITE));
        assert_eq!(c.pixel(12, 10), Some(RED));
        assert!(ink(&c, 22, 10 + text_height(2), 32, 10 + line_height(2)) > 0);
        assert_eq!(ink(&c, 10, 10 + text_height(2), 20, 40), 0);
    }

    #[test]
    fn vertical_text_reads_bottom_to_top() {
        let mut c = Canvas::new(30, 60, WHITE);
        c.text_vertical(5, 5, "L-", 1, RED);
        // 'L' sits at the bottom: its foot (bottom row) runs along the right edge of the box.
        let h = text_width("L-", 1);
        assert_eq!(c.pixel(5, 5 + h - 1), Some(RED));
        assert_eq!(c.pixel(5 + 6, 5 + h - 1), Some(RED));
        assert_eq!(
            ink(&c, 0, 0, 30, 60),
            ink(&c, 5, 5, 5 + line_height(1), 5 + h)
        );
    }

    #[test]
    fn lines_reach_their_ends_and_stay_thin() {
        let mut c = Canvas::new(50, 50, WHITE);
        c.line((5.5, 10.5), (45.5, 10.5), 1.0, RED);
        assert_eq!(c.pixel(5, 10), Some(RED));
        assert_eq!(c.pixel(45, 10), Some(RED));
        assert_eq!(c.pixel(25, 12), Some(WHITE));
        assert_eq!(ink(&c, 0, 0, 50, 50), 41);
    }

    #[test]
    fn dashes_leave_gaps() {
        let mut c = Canvas::new(50, 10, WHITE);
        c.dashed_line((0.5, 5.5), (49.5, 5.5), 1.0, (4.0, 4.0), RED);
        let drawn = ink(&c, 0, 0, 50, 10);
        assert!(drawn > 15 && drawn < 35, "{drawn}");
    }

    #[test]
    fn non_finite_and_far_away_shapes_are_harmless() {
        let mut c = Canvas::new(20, 20, WHITE);
        c.line((f64::NAN, 0.0), (5.0, 5.0), 2.0, RED);
        c.line((-1e300, -1e300), (-1e300, 1e300), 2.0, RED);
        c.fill_circle((f64::INFINITY, 3.0), 2.0, RED);
        c.dashed_line((0.0, 0.0), (1e300, 0.0), 1.0, (1.0, 1.0), RED);
        c.fill_band((0.0, f64::NAN, 1.0), (5.0, 1.0, 2.0), RED, 0.5);
        c.text(i64::MAX - 5, 0, "x", 3, RED);
        assert_eq!(ink(&c, 0, 0, 20, 20), 0);
    }

    #[test]
    fn circle_and_band_fill_their_area() {
        let mut c = Canvas::new(40, 40, WHITE);
        c.fill_circle((10.0, 10.0), 3.0, RED);
        assert_eq!(c.pixel(10, 10), Some(RED));
        assert_eq!(c.pixel(10, 16), Some(WHITE));
        c.fill_band((20.0, 20.0, 30.0), (30.0, 25.0, 35.0), RED, 1.0);
        assert_eq!(c.pixel(25, 27), Some(RED));
        assert_eq!(c.pixel(25, 20), Some(WHITE));
    }

    #[test]
    fn hstack_places_side_by_side() {
        let mut a = Canvas::new(3, 2, WHITE);
        a.set_pixel(0, 1, RED);
        let b = Canvas::new(4, 5, RED);
        let s = hstack(&[a, b]);
        assert_eq!((s.width(), s.height()), (7, 5));
        assert_eq!(s.pixel(0, 1), Some(RED));
        assert_eq!(s.pixel(0, 4), Some(WHITE));
        assert_eq!(s.pixel(3, 4), Some(RED));
        assert_eq!(hstack(&[]).width(), 1);
    }

    #[test]
    fn png_round_trips() {
        let mut c = Canvas::new(33, 17, WHITE);
        c.set_pixel(32, 16, RED);
        let bytes = c.to_png().expect("encode");
        assert_eq!(
            &bytes[..8],
            &[0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A]
        );
        let mut reader = png::Decoder::new(bytes.as_slice())
            .read_info()
            .expect("header");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("frame");
        assert_eq!((info.width, info.height), (33, 17));
        assert_eq!(&buf[..info.buffer_size()], c.pixels());
    }
}
