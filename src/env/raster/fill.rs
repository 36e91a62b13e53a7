//! The rasteriser under the observation: 2-D affine maps and a pixel-centre scanline fill of
//! convex polygons into a palette-indexed 96 × 96 canvas.
//!
//! v0 draws through a 96 × 96 GL viewport with no anti-aliasing (docs/env.md §6.1), so a pixel takes a
//! polygon's colour exactly when its centre lies inside the polygon. Layers overdraw each other
//! in draw order (§6.2), which makes a one-byte palette index per pixel the cheap choice: every
//! span is a `memset`, and the indices are expanded to RGB once at the end.

use glam::DVec2;

use crate::env::consts::{STATE_H, STATE_W};

/// A 2-D affine map p ↦ (xx·p.x + xy·p.y + tx, yx·p.x + yy·p.y + ty).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Affine {
    xx: f64,
    xy: f64,
    yx: f64,
    yy: f64,
    tx: f64,
    ty: f64,
}

impl Affine {
    /// The map from a body frame to its parent frame: rotate by `angle` (CCW, gym convention)
    /// and then move the origin to `origin`.
    pub(super) fn pose(origin: DVec2, angle: f64) -> Affine {
        let (s, c) = (libm::sin(angle), libm::cos(angle));
        Affine {
            xx: c,
            xy: -s,
            yx: s,
            yy: c,
            tx: origin.x,
            ty: origin.y,
        }
    }

    /// p ↦ origin + scale ⊙ (R(angle)·(p − centre)), where ⊙ scales x and y separately. This is
    /// the camera of §6.1 when `scale` carries the canvas-to-state squeeze and a y flip.
    pub(super) fn camera(centre: DVec2, angle: f64, scale: DVec2, origin: DVec2) -> Affine {
        let r = Affine::pose(DVec2::ZERO, angle);
        let (xx, xy) = (scale.x * r.xx, scale.x * r.xy);
        let (yx, yy) = (scale.y * r.yx, scale.y * r.yy);
        Affine {
            xx,
            xy,
            yx,
            yy,
            tx: origin.x - (xx * centre.x + xy * centre.y),
            ty: origin.y - (yx * centre.x + yy * centre.y),
        }
    }

    /// Applies the map to a point.
    #[inline]
    pub(super) fn apply(&self, p: DVec2) -> DVec2 {
        DVec2::new(
            self.xx * p.x + self.xy * p.y + self.tx,
            self.yx * p.x + self.yy * p.y + self.ty,
        )
    }

    /// `self ∘ inner`: first `inner`, then `self`.
    pub(super) fn after(&self, inner: &Affine) -> Affine {
        Affine {
            xx: self.xx * inner.xx + self.xy * inner.yx,
            xy: self.xx * inner.xy + self.xy * inner.yy,
            yx: self.yx * inner.xx + self.yy * inner.yx,
            yy: self.yx * inner.xy + self.yy * inner.yy,
            tx: self.xx * inner.tx + self.xy * inner.ty + self.tx,
            ty: self.yx * inner.tx + self.yy * inner.ty + self.ty,
        }
    }

    /// The inverse map, or `None` when the linear part is singular or not finite.
    pub(super) fn inverse(&self) -> Option<Affine> {
        let det = self.xx * self.yy - self.xy * self.yx;
        if !(det.is_finite() && det != 0.0) {
            return None;
        }
        let inv = Affine {
            xx: self.yy / det,
            xy: -self.xy / det,
            yx: -self.yx / det,
            yy: self.xx / det,
            tx: 0.0,
            ty: 0.0,
        };
        let t = inv.apply(DVec2::new(self.tx, self.ty));
        Some(Affine {
            tx: -t.x,
            ty: -t.y,
            ..inv
        })
    }
}

/// One non-horizontal polygon edge, stored with its lower-y end first.
#[derive(Clone, Copy, Default)]
struct Edge {
    y0: f64,
    y1: f64,
    x0: f64,
    dx_dy: f64,
}

/// A 96 × 96 image of palette indices, row 0 at the top, with the scanline scratch of
/// `fill_convex` (kept here so that a polygon resets only the rows it spans).
pub(super) struct Canvas {
    px: [u8; STATE_W * STATE_H],
    x_left: [f64; STATE_H],
    x_right: [f64; STATE_H],
}

impl Canvas {
    /// A canvas filled with palette index `colour`.
    pub(super) fn new(colour: u8) -> Canvas {
        Canvas {
            px: [colour; STATE_W * STATE_H],
            x_left: [0.0; STATE_H],
            x_right: [0.0; STATE_H],
        }
    }

    /// Palette index of pixel (`col`, `row`); test helper.
    #[cfg(test)]
    pub(super) fn get(&self, col: usize, row: usize) -> u8 {
        self.px[row * STATE_W + col]
    }

    /// Fills every pixel of rows `0..row_end` whose centre lies inside the convex polygon `pts`
    /// (state-pixel coordinates, y down). Edges are half-open (a centre exactly on a left or top
    /// edge is inside, on a right or bottom edge outside), and a shared edge is evaluated from
    /// the same canonically ordered endpoints by both polygons, so adjacent road tiles neither
    /// crack nor double-cover. Non-finite or degenerate polygons fill nothing.
    pub(super) fn fill_convex<const N: usize>(
        &mut self,
        pts: &[DVec2; N],
        colour: u8,
        row_end: usize,
    ) {
        let mut edges = [Edge::default(); N];
        let mut n = 0;
        let (mut y_min, mut y_max) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..N {
            let (p, q) = (pts[i], pts[(i + 1) % N]);
            let (a, b) = if (p.y, p.x) < (q.y, q.x) {
                (p, q)
            } else {
                (q, p)
            };
            // Horizontal edges (and NaN ones, for which `<` is false) meet no scanline.
            let crosses_rows = a.y < b.y && a.x.is_finite() && b.x.is_finite();
            if !crosses_rows {
                continue;
            }
            edges[n] = Edge {
                y0: a.y,
                y1: b.y,
                x0: a.x,
                dx_dy: (b.x - a.x) / (b.y - a.y),
            };
            n += 1;
            y_min = y_min.min(a.y);
            y_max = y_max.max(b.y);
        }
        let row_end = row_end.min(STATE_H);
        let (r0, r1) = (
            first_centre_at_or_after(y_min, row_end),
            first_centre_at_or_after(y_max, row_end),
        );
        if r0 >= r1 {
            return;
        }
        // Edge-major: each edge writes its crossings into the rows it spans, [⌈y0 − ½⌉, ⌈y1 − ½⌉),
        // which is exactly the rows whose centre y satisfies y0 ≤ y < y1.
        let (x_left, x_right) = (&mut self.x_left, &mut self.x_right);
        x_left[r0..r1].fill(f64::INFINITY);
        x_right[r0..r1].fill(f64::NEG_INFINITY);
        for e in &edges[..n] {
            let ra = first_centre_at_or_after(e.y0, row_end);
            let rb = first_centre_at_or_after(e.y1, row_end);
            for r in ra..rb {
                let x = e.x0 + (r as f64 + 0.5 - e.y0) * e.dx_dy;
                x_left[r] = x_left[r].min(x);
                x_right[r] = x_right[r].max(x);
            }
        }
        for r in r0..r1 {
            let c0 = first_centre_at_or_after(x_left[r], STATE_W);
            let c1 = first_centre_at_or_after(x_right[r], STATE_W);
            if c0 < c1 {
                self.px[r * STATE_W + c0..r * STATE_W + c1].fill(colour);
            }
        }
    }

    /// Writes the RGB image: pixel i becomes `palette[index_i]`. `out` must hold 96·96·3 bytes.
    /// Four pixels are packed into three little-endian words at a time; byte-wise copying
    /// was half of the frame time.
    pub(super) fn expand(&self, palette: &[[u8; 3]; 256], out: &mut [u8]) {
        let mut packed = [0u32; 256];
        for (w, [r, g, b]) in packed.iter_mut().zip(palette) {
            *w = u32::from(*r) | u32::from(*g) << 8 | u32::from(*b) << 16;
        }
        for (rgb, idx) in out.chunks_exact_mut(12).zip(self.px.chunks_exact(4)) {
            let [a, b, c, d] = [0, 1, 2, 3].map(|k| packed[idx[k] as usize]);
            rgb[0..4].copy_from_slice(&(a | b << 24).to_le_bytes());
            rgb[4..8].copy_from_slice(&(b >> 8 | c << 16).to_le_bytes());
            rgb[8..12].copy_from_slice(&(c >> 16 | d << 8).to_le_bytes());
        }
    }
}

/// Index of the first pixel (row or column) whose centre k + 0.5 is ≥ `v`, i.e. ⌈v − 0.5⌉,
/// clamped into [0, `end`]. Saturates for infinities; NaN gives 0 (NaN crossings never widen a
/// span, see `fill_convex`). The ceiling is done by truncation because `f64::ceil` is a
/// library call on baseline x86-64 and showed up in profiles.
fn first_centre_at_or_after(v: f64, end: usize) -> usize {
    let t = v - 0.5;
    if t >= end as f64 {
        end
    } else if t > 0.0 {
        // 0 < t < end ≤ 96: the truncation is exact and in range.
        let k = t as usize;
        if (k as f64) < t {
            k + 1
        } else {
            k
        }
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(canvas: &Canvas, colour: u8) -> usize {
        canvas.px.iter().filter(|&&c| c == colour).count()
    }

    #[test]
    fn an_aligned_square_fills_exactly_the_pixels_whose_centres_it_holds() {
        let mut c = Canvas::new(0);
        let sq = [
            DVec2::new(10.0, 20.0),
            DVec2::new(14.0, 20.0),
            DVec2::new(14.0, 23.0),
            DVec2::new(10.0, 23.0),
        ];
        c.fill_convex(&sq, 1, STATE_H);
        assert_eq!(count(&c, 1), 12);
        assert_eq!(c.get(10, 20), 1);
        assert_eq!(c.get(13, 22), 1);
        assert_eq!(c.get(14, 22), 0);
        assert_eq!(c.get(13, 23), 0);
    }

    #[test]
    fn two_triangles_sharing_a_diagonal_cover_the_square_once() {
        let (a, b, cc, d) = (
            DVec2::new(3.3, 4.1),
            DVec2::new(60.7, 9.9),
            DVec2::new(55.2, 70.4),
            DVec2::new(1.9, 50.6),
        );
        let mut whole = Canvas::new(0);
        whole.fill_convex(&[a, b, cc, d], 1, STATE_H);
        let mut halves = Canvas::new(0);
        // Opposite windings and start vertices: the shared edge must still agree.
        halves.fill_convex(&[a, b, cc], 1, STATE_H);
        halves.fill_convex(&[d, cc, a], 2, STATE_H);
        let ones = count(&halves, 1);
        let twos = count(&halves, 2);
        assert_eq!(ones + twos, count(&whole, 1));
        for (w, h) in whole.px.iter().zip(halves.px.iter()) {
            assert_eq!(*w == 1, *h != 0);
        }
    }

    #[test]
    fn degenerate_and_non_finite_polygons_fill_nothing() {
        let mut c = Canvas::new(0);
        let line = [DVec2::new(1.0, 1.0), DVec2::new(50.0, 50.0)];
        c.fill_convex(&[line[0], line[1], line[1], line[0]], 1, STATE_H);
        let nan = DVec2::new(f64::NAN, 3.0);
        c.fill_convex(
            &[nan, DVec2::new(40.0, 10.0), DVec2::new(5.0, 60.0)],
            1,
            STATE_H,
        );
        let far = DVec2::new(1e300, -1e300);
        c.fill_convex(&[far, -far, DVec2::new(f64::INFINITY, 0.0)], 1, 10);
        assert!(count(&c, 1) <= 96 * 10);
        let mut d = Canvas::new(0);
        d.fill_convex(&[line[0], line[1], line[1], line[0]], 1, STATE_H);
        assert_eq!(count(&d, 1), 0);
    }

    #[test]
    fn camera_inverse_round_trips() {
        let cam = Affine::camera(
            DVec2::new(100.0, -40.0),
            0.7,
            DVec2::new(1.5, -1.9),
            DVec2::new(48.0, 72.0),
        );
        let body = Affine::pose(DVec2::new(3.0, 4.0), -1.2);
        let m = cam.after(&body);
        let inv = m.inverse().unwrap();
        let p = DVec2::new(-7.5, 2.25);
        assert!((inv.apply(m.apply(p)) - p).length() < 1e-9);
        assert_eq!(cam.apply(DVec2::new(100.0, -40.0)), DVec2::new(48.0, 72.0));
    }
}
