//! Car/tile sensor contacts (docs/env.md §4.2, §4.5, §5.1): which tiles a wheel box touches (friction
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

/// How far, m, a car may move before its candidate tiles are gathered again. The list covers the
/// car's reach plus this margin, so while the car stays within it every tile that can touch the
/// car is still on the list (exact, not a heuristic).
const GATHER_MARGIN_M: f64 = 2.0;

/// Per car: the gathered candidate tiles and a memory of each wheel's last tile.
#[derive(Clone, Debug)]
struct CarContacts {
    /// Where the candidates were gathered (NaN: never).
    centre: DVec2,
    candidates: Vec<usize>,
    /// Per wheel, the tile it touched last (usize::MAX: none); tested first.
    last_tile: [usize; 4],
}

impl Default for CarContacts {
    fn default() -> Self {
        CarContacts {
            centre: DVec2::NAN,
            candidates: Vec::with_capacity(32),
            last_tile: [usize::MAX; 4],
        }
    }
}

/// The tiles of one track prepared for contact tests, plus each car's candidate list.
#[derive(Clone, Debug, Default)]
pub struct TileShapes {
    shapes: Vec<TileShape>,
    cars: Vec<CarContacts>,
}

impl TileShapes {
    /// Prepares the tiles of `track` for `num_cars` cars.
    pub fn new(track: &Track, num_cars: usize) -> TileShapes {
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
            cars: vec![CarContacts::default(); num_cars],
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

    /// Makes sure car `index`'s candidate list covers every tile that may touch `car` at its
    /// current pose; call before the car's step, whose wheel and hull tests use the list.
    pub fn gather(&mut self, track: &Track, index: usize, car: &Car) {
        let c = &mut self.cars[index];
        let p = car.position();
        let moved = (p - c.centre).abs();
        // NaN (never gathered) fails the comparison too.
        if moved.x <= GATHER_MARGIN_M && moved.y <= GATHER_MARGIN_M {
            return;
        }
        let reach = DVec2::splat(CAR_BOUND_RADIUS + CONTACT_TOLERANCE + GATHER_MARGIN_M);
        track.tiles_near(p - reach, p + reach, &mut c.candidates);
        c.centre = p;
    }

    /// Does wheel `wheel` of car `car` (box at `pose`) touch any tile? Each touched tile is
    /// recoloured, and a first touch by this car pays its tile reward (§5.1). Once one touch is
    /// known, tiles the car has already visited can change nothing and are skipped.
    pub fn wheel_touches_road(
        &mut self,
        track: &Track,
        pose: &WheelPose,
        car: usize,
        wheel: usize,
        ledger: &mut TileLedger,
        touched: &mut [bool],
    ) -> bool {
        let half = DVec2::new(WHEEL_W, WHEEL_R);
        let extent = DVec2::new(
            pose.cos.abs() * half.x + pose.sin.abs() * half.y,
            pose.sin.abs() * half.x + pose.cos.abs() * half.y,
        ) + DVec2::splat(CONTACT_TOLERANCE);
        let (lo, hi) = (pose.centre - extent, pose.centre + extent);
        let touches = |t: usize| {
            let s = &self.shapes[t];
            !(s.lo.x > hi.x || s.lo.y > hi.y || s.hi.x < lo.x || s.hi.y < lo.y)
                && self.box_separation(track, t, pose, half) < CONTACT_TOLERANCE
        };
        let contacts = &self.cars[car];
        let last = contacts.last_tile[wheel];
        // The last tile usually still touches; it was visited then, so nothing else to do for it.
        let mut on_road = last < self.shapes.len() && touches(last);
        let mut newest = if on_road { last } else { usize::MAX };
        for &t in &contacts.candidates {
            if on_road && ledger.has_visited(car, t) {
                continue;
            }
            if touches(t) {
                on_road = true;
                newest = t;
                touched[t] = true;
                ledger.visit(car, t);
            }
        }
        self.cars[car].last_tile[wheel] = newest;
        on_road
    }

    /// Marks the tiles that car `index`'s hull polygons touch (hull/tile contacts only recolour,
    /// the hull has no tile set, §4.2).
    pub fn recolour_under_hull(
        &self,
        track: &Track,
        index: usize,
        car: &Car,
        touched: &mut [bool],
    ) {
        let mut hull = None;
        let outline = car.collision_outline();
        let (lo, hi) = geom::bounds(&outline);
        let pad = DVec2::splat(CONTACT_TOLERANCE);
        let (lo, hi) = (lo - pad, hi + pad);
        for &t in &self.cars[index].candidates {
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

    /// The grass sensor (§9) for car `index` with hull origin `p`, using its candidate tiles for
    /// the common on-road case; same answer as [`sensors::on_grass`](super::sensors::on_grass).
    pub fn on_grass(&self, track: &Track, index: usize, p: DVec2) -> bool {
        let c = &self.cars[index];
        let covered = (p - c.centre).abs().max_element() <= CAR_BOUND_RADIUS + GATHER_MARGIN_M;
        if covered {
            for &t in &c.candidates {
                let s = &self.shapes[t];
                if p.x > s.lo.x
                    && p.y > s.lo.y
                    && p.x < s.hi.x
                    && p.y < s.hi.y
                    && geom::strictly_inside_convex(p, &track.tiles[t])
                {
                    return false;
                }
            }
        }
        super::sensors::on_grass(track, p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn the_fast_box_test_agrees_with_geom_separation() {
        let track = Track::generate(2);
        let shapes = TileShapes::new(&track, 1);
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
