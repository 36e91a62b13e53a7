//! Car/tile sensor contacts (spec §4.2, §4.5, §5.1): which tiles a wheel box touches (friction
//! and tile reward) and which tiles the hull touches (recolouring only).
//!
//! The test is gym's: shapes closer than CONTACT_TOLERANCE (two 0.01 m polygon skins) touch,
//! measured by the separating-axis distance of [`geom::separation`]. Tiles are stored here as
//! precomputed half-planes so that the wheel-box test — the hot loop of the whole env — needs
//! no square roots; it gives the same separation as `geom::separation` up to rounding.

use glam::DVec2;

use super::car::{Car, WheelPose, CAR_BOUND_RADIUS};
use super::consts::*;
use super::geom;
use super::reward::TileLedger;
use super::track::Track;

/// One tile as bounds plus four outward half-planes n·x ≤ offset.
#[derive(Clone, Copy, Debug)]
struct TileShape {
    lo: DVec2,
    hi: DVec2,
    normals: [DVec2; 4],
    /// +∞ for a degenerate (zero-length) edge, so that it never decides the separation.
    offsets: [f64; 4],
}

impl TileShape {
    /// True when every point of `poly` lies at least CONTACT_TOLERANCE beyond one of the tile's
    /// edges, so the two cannot touch.
    fn beyond_an_edge(&self, poly: &[DVec2]) -> bool {
        self.normals.iter().zip(self.offsets).any(|(n, offset)| {
            offset.is_finite() && poly.iter().all(|p| n.dot(*p) - offset >= CONTACT_TOLERANCE)
        })
    }
}

/// The tiles of one track prepared for contact tests.
#[derive(Clone, Debug, Default)]
pub struct TileShapes {
    shapes: Vec<TileShape>,
    /// Reused candidate list (no allocation per step).
    candidates: Vec<usize>,
}

impl TileShapes {
    /// Prepares the tiles of `track`.
    pub fn new(track: &Track) -> TileShapes {
        let shapes = track
            .tiles
            .iter()
            .map(|quad| {
                let (lo, hi) = geom::bounds(quad);
                let centroid = quad.iter().copied().sum::<DVec2>() * 0.25;
                let mut normals = [DVec2::ZERO; 4];
                let mut offsets = [f64::INFINITY; 4];
                for i in 0..4 {
                    let (a, b) = (quad[i], quad[(i + 1) % 4]);
                    let edge = b - a;
                    let len = edge.length();
                    if len == 0.0 {
                        continue;
                    }
                    let mut n = DVec2::new(edge.y, -edge.x) / len;
                    if (centroid - a).dot(n) > 0.0 {
                        n = -n;
                    }
                    normals[i] = n;
                    offsets[i] = n.dot(a);
                }
                TileShape {
                    lo,
                    hi,
                    normals,
                    offsets,
                }
            })
            .collect();
        TileShapes {
            shapes,
            candidates: Vec::with_capacity(32),
        }
    }

    /// Separation of a box (centre, axes from sin/cos, half-extents) from tile `t`: negative when
    /// they overlap; the same value as `geom::separation` of the box corners and the tile quad.
    pub fn box_separation(&self, track: &Track, t: usize, b: &WheelPose, half: DVec2) -> f64 {
        let shape = &self.shapes[t];
        let right = DVec2::new(b.cos, b.sin);
        let fwd = DVec2::new(-b.sin, b.cos);
        // Box axes: how far the tile lies beyond each face of the box.
        let (mut r_min, mut r_max, mut f_min, mut f_max) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for corner in &track.tiles[t] {
            let d = *corner - b.centre;
            let (r, f) = (d.dot(right), d.dot(fwd));
            r_min = r_min.min(r);
            r_max = r_max.max(r);
            f_min = f_min.min(f);
            f_max = f_max.max(f);
        }
        let mut sep = (r_min - half.x)
            .max(-r_max - half.x)
            .max(f_min - half.y)
            .max(-f_max - half.y);
        // Tile edges: the box's nearest corner against each half-plane.
        for (n, offset) in shape.normals.iter().zip(shape.offsets) {
            let reach = n.dot(right).abs() * half.x + n.dot(fwd).abs() * half.y;
            sep = sep.max(n.dot(b.centre) - reach - offset);
        }
        sep
    }

    /// Collects the tiles that may touch any part of `car` at its current pose; call before the
    /// car's step, whose wheel and hull tests then use this list.
    pub fn gather(&mut self, track: &Track, car: &Car) {
        let reach = DVec2::splat(CAR_BOUND_RADIUS + CONTACT_TOLERANCE);
        let p = car.position();
        track.tiles_near(p - reach, p + reach, &mut self.candidates);
    }

    /// Does the wheel box at `pose` touch any gathered tile? Each touched tile is recoloured, and a
    /// first touch by `car` pays its tile reward (§5.1). Tiles this car has already visited can
    /// change nothing once one touch is known, so they are skipped then.
    pub fn wheel_touches_road(
        &self,
        track: &Track,
        pose: &WheelPose,
        car: usize,
        ledger: &mut TileLedger,
        touched: &mut [bool],
    ) -> bool {
        let half = DVec2::new(WHEEL_W, WHEEL_R);
        let extent = DVec2::new(
            pose.cos.abs() * half.x + pose.sin.abs() * half.y,
            pose.sin.abs() * half.x + pose.cos.abs() * half.y,
        ) + DVec2::splat(CONTACT_TOLERANCE);
        let (lo, hi) = (pose.centre - extent, pose.centre + extent);
        let mut on_road = false;
        for &t in &self.candidates {
            if on_road && ledger.has_visited(car, t) {
                continue;
            }
            let s = &self.shapes[t];
            if s.lo.x > hi.x || s.lo.y > hi.y || s.hi.x < lo.x || s.hi.y < lo.y {
                continue;
            }
            if self.box_separation(track, t, pose, half) < CONTACT_TOLERANCE {
                on_road = true;
                touched[t] = true;
                ledger.visit(car, t);
            }
        }
        on_road
    }

    /// Marks the gathered tiles that the hull polygons touch (hull/tile contacts only recolour,
    /// the hull has no tile set, §4.2).
    pub fn recolour_under_hull(&self, track: &Track, car: &Car, touched: &mut [bool]) {
        let mut hull = None;
        let outline = car.collision_outline();
        let (lo, hi) = geom::bounds(&outline);
        let pad = DVec2::splat(CONTACT_TOLERANCE);
        let (lo, hi) = (lo - pad, hi + pad);
        for &t in &self.candidates {
            let s = &self.shapes[t];
            if touched[t] || s.lo.x > hi.x || s.lo.y > hi.y || s.hi.x < lo.x || s.hi.y < lo.y {
                continue;
            }
            // Cheap first: the convex outline around all hull polygons, against the tile's own
            // edges only (a lower bound of the separation, so "far" is certain).
            if s.beyond_an_edge(&outline) {
                continue;
            }
            let polygons = hull.get_or_insert_with(|| car.hull_polygons());
            if polygons.as_slices().iter().any(|poly| {
                !s.beyond_an_edge(poly)
                    && geom::separation(poly, &track.tiles[t]) < CONTACT_TOLERANCE
            }) {
                touched[t] = true;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn the_fast_box_test_agrees_with_geom_separation() {
        let track = Track::generate(2);
        let shapes = TileShapes::new(&track);
        let mut rng = Rng::new(5);
        let half = DVec2::new(WHEEL_W, WHEEL_R);
        for _ in 0..20_000 {
            let t = rng.below(track.len());
            let base = track.tiles[t][rng.below(4)];
            let centre = base + DVec2::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0));
            let a = rng.uniform(-7.0, 7.0);
            let pose = WheelPose {
                centre,
                sin: libm::sin(a),
                cos: libm::cos(a),
            };
            let corners = geom::oriented_box(centre, pose.sin, pose.cos, half.x, half.y);
            let slow = geom::separation(&corners, &track.tiles[t]);
            let fast = shapes.box_separation(&track, t, &pose, half);
            assert!((slow - fast).abs() < 1e-9, "{slow} vs {fast}");
        }
    }
}
