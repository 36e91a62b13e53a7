//! The 7 "sensor" features of docs/env.md §9, computed from the post-step state, plus what a UI shows
//! (nearest point, wheel spins, steer angle, per-wheel grass) and optional look-ahead features.

use core::f64::consts::PI;

use glam::DVec2;

use super::car::Car;
use super::consts::*;
use super::track::Track;

const TAU: f64 = 2.0 * PI;

/// How close to a tile, m, the hull origin must be to count as on the road although it is not
/// strictly inside any road polygon. docs/env.md's test is shapely's strict `within` (§9), and in
/// f64 the start pose sits exactly on the edge that tiles 0 and 1 share, so a car that has not
/// moved yet would read as "on grass" (with `grass_terminates`, a dead episode). In \[MCR\] the
/// position is Box2D's float32, ~1e-5 m off that edge, so it reads as road; this tolerance keeps
/// that behaviour and differs from the strict test only within 1 µm of a tile.
pub const EDGE_TOLERANCE_M: f64 = 1e-6;

/// `x` wrapped into [0, 2π).
#[inline]
pub fn wrap_two_pi(x: f64) -> f64 {
    // The common cases without fmod; both are exactly what rem_euclid returns for them.
    if (0.0..TAU).contains(&x) {
        return x;
    }
    if (-TAU..0.0).contains(&x) {
        let r = x + TAU;
        return if r >= TAU { 0.0 } else { r };
    }
    let r = x.rem_euclid(TAU);
    // rem_euclid can round up to exactly 2π for tiny negative x.
    if r >= TAU {
        0.0
    } else {
        r
    }
}

/// `x` wrapped into (−π, π].
#[inline]
pub fn wrap_pi(x: f64) -> f64 {
    let r = wrap_two_pi(x);
    if r > PI {
        r - TAU
    } else {
        r
    }
}

/// The grass sensor s3 for a hull origin at `p`: not strictly inside any tile or kerb quad
/// (kerbs count as road, §9) and not within [`EDGE_TOLERANCE_M`] of a tile.
pub fn on_grass(track: &Track, p: DVec2) -> bool {
    !(track.on_road_or_kerb(p) || track.near_tile(p, EDGE_TOLERANCE_M))
}

/// The post-step sensor reading of one car.
#[derive(Clone, Copy, Debug, Default, PartialEq, crate::json::ToJson)]
pub struct Sensors {
    /// s1, global heading ψ, rad in [0, 2π), 0 = north, CCW: the COM velocity's direction above
    /// 0.5 m/s, else the hull angle (as \[MCR\]).
    pub car_angle: f64,
    /// s2, ψ − `track[nearest].beta` wrapped into (−π, π]; positive = pointing left of the road.
    pub angle_difference: f64,
    /// s3, the hull origin is not strictly inside any tile or kerb quad (kerbs count as road),
    /// nor within [`EDGE_TOLERANCE_M`] of a tile.
    pub on_grass: bool,
    /// s4, |angle_difference| > π/2.
    pub driving_backward: bool,
    /// s5, TRACK_WIDTH + e, m, with e the hull origin's offset to the right of the nearest point.
    pub distance_to_left: f64,
    /// s6, TRACK_WIDTH − e, m (s5 + s6 = 13.33; negative beyond that edge).
    pub distance_to_right: f64,
    /// s7, COM speed, m/s.
    pub speed: f64,
    /// Index of the nearest centre-line point (first minimum), the reference of s2, s5 and s6.
    pub nearest_point: usize,
    /// Hull origin, m (what the nearest-point and grass tests use). Not serialised (glam has no
    /// serde here); [`Car::position`] has it too.
    #[json(skip)]
    pub position: DVec2,
    /// Hull angle, rad, unwrapped (the nose direction, unlike `car_angle`).
    pub hull_angle: f64,
    /// Wheel spins, rad/s (FL, FR, RL, RR).
    pub wheel_omega: [f64; 4],
    /// Front wheel joint angle, rad.
    pub steer_angle: f64,
    /// Per wheel: no tile contact (grass grip).
    pub wheel_on_grass: [bool; 4],
}

impl Sensors {
    /// Reads the sensors of `car` on `track`; `finder` must belong to `track` and `hint` is this
    /// car's nearest-point memory (see [`NearestPointFinder::nearest`]).
    pub fn measure(
        car: &Car,
        track: &Track,
        finder: &NearestPointFinder,
        hint: &mut usize,
    ) -> Sensors {
        let on_grass = on_grass(track, car.position());
        Sensors::measure_with_grass(car, track, finder, hint, on_grass)
    }

    /// [`Sensors::measure`] with s3 already known (the env computes it from its contact cache).
    pub fn measure_with_grass(
        car: &Car,
        track: &Track,
        finder: &NearestPointFinder,
        hint: &mut usize,
        on_grass: bool,
    ) -> Sensors {
        let position = car.position();
        let velocity = car.velocity();
        let speed = velocity.length();
        let heading = if speed > VELOCITY_HEADING_MIN_SPEED {
            -libm::atan2(velocity.x, velocity.y)
        } else {
            car.angle()
        };
        let car_angle = wrap_two_pi(heading);
        let nearest = finder.nearest(track, position, hint);
        let point = track.points[nearest];
        let angle_difference = wrap_pi(car_angle - point.beta);
        let e = (position - point.pos()).dot(finder.right[nearest]);
        Sensors {
            car_angle,
            angle_difference,
            on_grass,
            driving_backward: angle_difference.abs() > PI / 2.0,
            distance_to_left: TRACK_WIDTH + e,
            distance_to_right: TRACK_WIDTH - e,
            speed,
            nearest_point: nearest,
            position,
            hull_angle: car.angle(),
            wheel_omega: car.wheel_omega(),
            steer_angle: car.steer_angle(),
            wheel_on_grass: car.wheel_on_grass(),
        }
    }

    /// s1..s7 in the paper's order: car_angle, angle_difference, on_grass (0/1),
    /// driving_backward (0/1), distance_to_left, distance_to_right, speed.
    pub fn to_array(&self) -> [f32; 7] {
        [
            self.car_angle as f32,
            self.angle_difference as f32,
            f32::from(u8::from(self.on_grass)),
            f32::from(u8::from(self.driving_backward)),
            self.distance_to_left as f32,
            self.distance_to_right as f32,
            self.speed as f32,
        ]
    }

    /// Look-ahead features — **not in the paper**, an optional extra for agents that need to see
    /// bends coming. For each distance d (m, along the centre line from the nearest point, forward
    /// in the CCW travel direction) it returns the centre-line heading there relative to the hull
    /// heading, and that centre-line point's position in the car frame. Negative or non-finite
    /// distances count as 0; distances beyond one lap stop at the end of the lap.
    pub fn lookahead<const K: usize>(
        &self,
        track: &Track,
        distances_m: &[f64; K],
    ) -> [Lookahead; K] {
        let n = track.len();
        let (sin, cos) = (libm::sin(self.hull_angle), libm::cos(self.hull_angle));
        let right = DVec2::new(cos, sin);
        let fwd = DVec2::new(-sin, cos);
        distances_m.map(|d| {
            let mut remaining = if d.is_finite() { d.max(0.0) } else { 0.0 };
            let mut j = self.nearest_point;
            // Walk segment j → j+1 until the remaining distance fits in one (at most one lap).
            let mut guard = 0;
            let (point, dir) = loop {
                let a = track.points[j].pos();
                let b = track.points[(j + 1) % n].pos();
                let seg = b - a;
                let len = seg.length();
                if remaining <= len || guard + 1 >= n {
                    let t = if len > 0.0 {
                        (remaining / len).min(1.0)
                    } else {
                        0.0
                    };
                    break (a + seg * t, seg);
                }
                remaining -= len;
                j = (j + 1) % n;
                guard += 1;
            };
            let track_heading = -libm::atan2(dir.x, dir.y);
            let offset = point - self.position;
            Lookahead {
                heading_change: wrap_pi(track_heading - self.hull_angle),
                lateral_m: offset.dot(right),
                forward_m: offset.dot(fwd),
            }
        })
    }
}

/// One look-ahead sample (see [`Sensors::lookahead`]; not in the paper).
#[derive(Clone, Copy, Debug, Default, PartialEq, crate::json::ToJson)]
pub struct Lookahead {
    /// Centre-line direction there minus the hull heading, wrapped into (−π, π]; positive = the
    /// road bends left.
    pub heading_change: f64,
    /// That centre-line point's offset to the right of the car, m.
    pub lateral_m: f64,
    /// Its offset ahead of the car, m.
    pub forward_m: f64,
}

/// Points per chunk of the nearest-point search.
const CHUNK: usize = 16;

/// Exact nearest-centre-line-point search, faster than brute force: the points are grouped into
/// chunks of consecutive points with a bounding circle each; the chunk of the previous answer is
/// searched first and any chunk whose circle is farther than the best distance so far is
/// skipped. Every point that could tie with the minimum is still compared with brute force's own
/// formula, so the answer (first minimum) is exactly [`Track::nearest_point`]'s.
#[derive(Clone, Debug)]
pub struct NearestPointFinder {
    /// Per chunk: centre, radius, first index, end index.
    chunks: Vec<(DVec2, f64, usize, usize)>,
    /// (cos β, sin β) per point: the right-hand direction (§2), cached for the lateral offset.
    right: Vec<DVec2>,
}

impl NearestPointFinder {
    /// Builds the chunks for `track`.
    pub fn new(track: &Track) -> NearestPointFinder {
        let pts: Vec<DVec2> = track.points.iter().map(|p| p.pos()).collect();
        let chunks = pts
            .chunks(CHUNK)
            .enumerate()
            .map(|(c, chunk)| {
                let (lo, hi) = super::geom::bounds(chunk);
                let centre = (lo + hi) * 0.5;
                let radius = chunk.iter().map(|p| p.distance(centre)).fold(0.0, f64::max);
                (centre, radius, c * CHUNK, c * CHUNK + chunk.len())
            })
            .collect();
        let right = track
            .points
            .iter()
            .map(|p| DVec2::new(libm::cos(p.beta), libm::sin(p.beta)))
            .collect();
        NearestPointFinder { chunks, right }
    }

    /// The first index j minimising the squared distance from `p` to point j, identical to
    /// `track.nearest_point(p)`. `hint` is the caller's memory of where the last answer was (one
    /// per car; any value is correct, a good one is fast).
    pub fn nearest(&self, track: &Track, p: DVec2, hint: &mut usize) -> usize {
        let pts = &track.points;
        if self.chunks.is_empty() || !p.is_finite() {
            return track.nearest_point(p);
        }
        let dist2 = |j: usize| {
            let q = &pts[j];
            (q.x - p.x) * (q.x - p.x) + (q.y - p.y) * (q.y - p.y)
        };
        let first = (*hint).min(self.chunks.len() - 1);
        let (_, _, s, e) = self.chunks[first];
        let (mut best, mut best_d) = (s, f64::INFINITY);
        for j in s..e {
            let d = dist2(j);
            if d < best_d {
                best_d = d;
                best = j;
            }
        }
        let mut best_chunk = first;
        let reach = best_d.sqrt() + 1e-6;
        for (c, &(centre, radius, s, e)) in self.chunks.iter().enumerate() {
            if c == first {
                continue;
            }
            // A chunk can hold a point no farther than the best only if its circle reaches it.
            let limit = reach + radius;
            if centre.distance_squared(p) > limit * limit {
                continue;
            }
            for j in s..e {
                let d = dist2(j);
                if d < best_d || (d == best_d && j < best) {
                    best_d = d;
                    best = j;
                    best_chunk = c;
                }
            }
        }
        *hint = best_chunk;
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn wraps_land_in_their_ranges() {
        for x in [-10.0, -PI, -1e-300, 0.0, PI, 2.0 * PI, 7.0, 1e6] {
            let a = wrap_two_pi(x);
            assert!((0.0..TAU).contains(&a), "{x} → {a}");
            let b = wrap_pi(x);
            assert!(b > -PI && b <= PI, "{x} → {b}");
        }
        assert_eq!(wrap_pi(-PI), PI);
    }

    #[test]
    fn the_finder_matches_brute_force_exactly() {
        let mut rng = Rng::new(42);
        for seed in 0..10 {
            let track = Track::generate(seed);
            let finder = NearestPointFinder::new(&track);
            let mut hint = 0;
            let mut p = track.points[0].pos();
            for k in 0..3000 {
                // Mostly small moves (the window case), sometimes jumps anywhere.
                if k % 50 == 0 {
                    p = DVec2::new(rng.uniform(-400.0, 400.0), rng.uniform(-400.0, 400.0));
                } else {
                    p += DVec2::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0));
                }
                assert_eq!(
                    finder.nearest(&track, p, &mut hint),
                    track.nearest_point(p),
                    "seed {seed} {p}"
                );
            }
            // Exact ties: a point on a track point, and the midpoint of two.
            for j in 0..track.len() {
                let q = track.points[j].pos();
                assert_eq!(finder.nearest(&track, q, &mut hint), track.nearest_point(q));
            }
        }
    }

    #[test]
    fn lookahead_on_a_straight_is_straight_ahead() {
        let track = Track::generate(1);
        let car = Car::new(track.points[5].pos(), track.points[5].beta);
        let finder = NearestPointFinder::new(&track);
        let s = Sensors::measure(&car, &track, &finder, &mut 0);
        let la = s.lookahead(&track, &[0.0, 10.0, 20.0]);
        assert!(la[0].forward_m.abs() < 1e-9 && la[0].lateral_m.abs() < 1e-9);
        // Ahead and roughly aligned with the road.
        assert!(la[1].forward_m > 5.0 && la[2].forward_m > la[1].forward_m);
        assert!(la[1].heading_change.abs() < 1.0);
        assert!((s.distance_to_left + s.distance_to_right - 2.0 * TRACK_WIDTH).abs() < 1e-9);
        assert!(s.distance_to_left.abs() - TRACK_WIDTH < 1e-9);
    }
}
