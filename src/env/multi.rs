//! Several cars on one track (docs/env.md §8, \[MCR\]): the start grid, and solid contacts between cars
//! (in Box2D hull vs hull and wheel vs another car's hull, §4.2).
//!
//! Box2D solves those contacts inside its iterative solver; here each touching pair is pushed
//! apart along the axis of least penetration (a SAT test on each car's convex collision outline,
//! [`COLLISION_OUTLINE`](super::car::COLLISION_OUTLINE)) and the
//! approaching part of the relative velocity at the contact point is removed by one impulse with
//! restitution 0 and Coulomb friction 0.2 (the fixtures' friction). Deterministic, and NaN-free
//! for any finite state.

use glam::DVec2;

use super::car::{Car, CAR_BOUND_RADIUS};
use super::consts::*;
use super::track::Track;
use crate::rng::Rng;

/// Track points between grid rows (≈17.5 m): row r is anchored at track point −5·r (§8).
const ROW_SPACING_POINTS: usize = 5;
/// Offset of the two cars of a row from the anchor, m.
const SIDE_OFFSET_M: f64 = 3.0;
/// Friction coefficient of hull fixtures (Box2D default 0.2; mixed as √(0.2·0.2)).
const CONTACT_FRICTION: f64 = 0.2;
/// Passes over all pairs per step, so that a car squeezed between two others settles.
const CONTACT_PASSES: usize = 3;

/// Start poses (hull origin, hull angle) of `num_cars` cars.
///
/// One car starts exactly where CarRacing-v0 puts it: `track[0]` with its beta (§4.1). Two or more
/// use \[MCR\]'s grid (§8): a permutation of slots drawn from `rng` (the env's seeded generator,
/// where \[MCR\] used numpy's unseeded global one); slot o is in row ⌊o/2⌋, anchored at track point
/// −5·row, and offset by 3·side·(−cos β, sin β) with side = 2·(o mod 2) − 1. That offset is
/// \[MCR\]'s, perpendicular to the road only when β is a multiple of π/2 — reproduced as is.
/// Counter-clockwise only (no CW mode).
pub fn start_grid(track: &Track, num_cars: usize, rng: &mut Rng) -> Vec<(DVec2, f64)> {
    let n = track.len();
    if num_cars <= 1 || n == 0 {
        let (p, beta) = if n == 0 {
            (DVec2::ZERO, 0.0)
        } else {
            track.start()
        };
        return vec![(p, beta); num_cars];
    }
    // Fisher–Yates: car id → slot.
    let mut order: Vec<usize> = (0..num_cars).collect();
    for i in (1..num_cars).rev() {
        let j = rng.below(i + 1);
        order.swap(i, j);
    }
    order
        .iter()
        .map(|&slot| {
            let line = slot / 2;
            let side = (2 * (slot % 2)) as f64 - 1.0;
            let back = (ROW_SPACING_POINTS * line) % n;
            let anchor = track.points[(n - back) % n];
            let beta = anchor.beta;
            let offset = DVec2::new(-libm::cos(beta), libm::sin(beta)) * (SIDE_OFFSET_M * side);
            (anchor.pos() + offset, beta)
        })
        .collect()
}

/// A contact between two convex polygons: unit normal from the first to the second, depth, and a
/// world contact point.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Contact {
    normal: DVec2,
    depth: f64,
    point: DVec2,
}

/// Separating-axis test that also reports the axis of least overlap (None when disjoint).
fn penetration(a: &[DVec2], b: &[DVec2]) -> Option<Contact> {
    let mut best: Option<(f64, DVec2)> = None;
    for poly in [a, b] {
        let n = poly.len();
        for i in 0..n {
            let edge = poly[(i + 1) % n] - poly[i];
            let len = edge.length();
            if len == 0.0 {
                continue;
            }
            let axis = DVec2::new(edge.y, -edge.x) / len;
            let (amin, amax) = project(a, axis);
            let (bmin, bmax) = project(b, axis);
            let overlap = amax.min(bmax) - amin.max(bmin);
            if overlap <= 0.0 {
                return None;
            }
            if best.is_none_or(|(d, _)| overlap < d) {
                best = Some((overlap, axis));
            }
        }
    }
    let (depth, mut normal) = best?;
    if (centroid(b) - centroid(a)).dot(normal) < 0.0 {
        normal = -normal;
    }
    // Deepest point of each polygon into the other; the contact is midway.
    let deepest_a = support(a, normal);
    let deepest_b = support(b, -normal);
    Some(Contact {
        normal,
        depth,
        point: (deepest_a + deepest_b) * 0.5,
    })
}

fn project(poly: &[DVec2], axis: DVec2) -> (f64, f64) {
    poly.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            let d = p.dot(axis);
            (lo.min(d), hi.max(d))
        })
}

fn centroid(poly: &[DVec2]) -> DVec2 {
    poly.iter().copied().sum::<DVec2>() / poly.len() as f64
}

/// The vertex farthest along `dir` (first on ties).
fn support(poly: &[DVec2], dir: DVec2) -> DVec2 {
    let mut best = poly[0];
    for p in &poly[1..] {
        if p.dot(dir) > best.dot(dir) {
            best = *p;
        }
    }
    best
}

/// Pushes touching cars apart and removes their approaching velocity (see the module docs).
/// Call after every car has integrated its step.
pub fn resolve_contacts(cars: &mut [Car]) {
    let reach = 2.0 * CAR_BOUND_RADIUS;
    for _ in 0..CONTACT_PASSES {
        let mut any = false;
        for i in 0..cars.len() {
            for j in i + 1..cars.len() {
                if cars[i].position().distance_squared(cars[j].position()) > reach * reach {
                    continue;
                }
                let (a, b) = (cars[i].collision_outline(), cars[j].collision_outline());
                let Some(c) = penetration(&a, &b) else {
                    continue;
                };
                any = true;
                let (left, right) = cars.split_at_mut(j);
                resolve_pair(&mut left[i], &mut right[0], &c);
            }
        }
        if !any {
            break;
        }
    }
}

fn resolve_pair(a: &mut Car, b: &mut Car, c: &Contact) {
    // Equal masses: each car takes half the correction.
    let half = c.normal * (0.5 * c.depth);
    a.translate(-half);
    b.translate(half);
    let (ra, rb) = (c.point - a.com(), c.point - b.com());
    let relative = b.point_velocity(c.point) - a.point_velocity(c.point);
    let vn = relative.dot(c.normal);
    if vn >= 0.0 {
        return;
    }
    let inv_mass =
        |n: DVec2| 2.0 / CAR_MASS + (ra.perp_dot(n).powi(2) + rb.perp_dot(n).powi(2)) / CAR_INERTIA;
    let jn = -vn / inv_mass(c.normal);
    let tangent = c.normal.perp();
    let vt = relative.dot(tangent);
    let jt = (-vt / inv_mass(tangent)).clamp(-CONTACT_FRICTION * jn, CONTACT_FRICTION * jn);
    let impulse = c.normal * jn + tangent * jt;
    a.apply_impulse(-impulse, c.point);
    b.apply_impulse(impulse, c.point);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Action;

    #[test]
    fn the_grid_is_seeded_and_rows_are_five_points_apart() {
        let track = Track::generate(3);
        let a = start_grid(&track, 4, &mut Rng::new(1));
        let b = start_grid(&track, 4, &mut Rng::new(1));
        assert_eq!(a, b);
        let n = track.len();
        let mut anchors: Vec<usize> = a
            .iter()
            .map(|(p, _)| {
                (0..n)
                    .min_by(|&i, &j| {
                        let di = (track.points[i].pos() - *p).length();
                        let dj = (track.points[j].pos() - *p).length();
                        di.total_cmp(&dj)
                    })
                    .unwrap_or(0)
            })
            .collect();
        anchors.sort_unstable();
        // Pairs 6 m apart around point 0 and point −5.
        for (p, q) in a.iter().zip(a.iter().skip(1)) {
            assert!(p.0.distance(q.0) > 5.0);
        }
        assert_eq!(start_grid(&track, 1, &mut Rng::new(1))[0], track.start());
        assert!(anchors.iter().all(|&i| i < 3 || i > n - 9), "{anchors:?}");
    }

    #[test]
    fn penetration_finds_the_shallow_axis() {
        let sq = |o: DVec2| [o, o + DVec2::X, o + DVec2::ONE, o + DVec2::Y];
        let c = penetration(&sq(DVec2::ZERO), &sq(DVec2::new(0.9, 0.3))).unwrap();
        assert!((c.depth - 0.1).abs() < 1e-12);
        assert!((c.normal - DVec2::X).length() < 1e-12);
        assert!(penetration(&sq(DVec2::ZERO), &sq(DVec2::new(1.5, 0.0))).is_none());
    }

    #[test]
    fn a_car_cannot_drive_through_a_parked_one() {
        let mut cars = vec![
            Car::new(DVec2::new(0.0, 0.0), 0.0),
            Car::new(DVec2::new(0.0, 12.0), 0.0),
        ];
        for car in &mut cars {
            car.step(|_, _| true);
        }
        for _ in 0..200 {
            cars[0].apply_action(&Action {
                gas: 1.0,
                ..Action::default()
            });
            for car in &mut cars {
                car.step(|_, _| true);
            }
            resolve_contacts(&mut cars);
            assert!(cars
                .iter()
                .all(|c| c.position().is_finite() && c.speed().is_finite()));
            // Never deeply inside each other.
            let (a, b) = (cars[0].collision_outline(), cars[1].collision_outline());
            assert!(penetration(&a, &b).is_none_or(|c| c.depth < 0.5));
        }
        // The parked car got pushed ahead, the pusher stays behind it.
        assert!(cars[1].position().y > 12.5);
        assert!(cars[0].position().y < cars[1].position().y);
    }
}

#[cfg(test)]
mod observation_tests {
    use crate::env::consts::CAR_COLORS;
    use crate::env::{Action, Env, EnvConfig};

    /// Hull colour of car `i` as the raster draws it.
    fn colour(i: usize) -> [u8; 3] {
        if i == 0 {
            [204, 0, 0]
        } else {
            CAR_COLORS[i].map(|v| (v * 255.0).round() as u8)
        }
    }

    /// Pixels of each of the first three cars' colours in `ego`'s view, one second after a
    /// reset of track 4 with `cars` cars standing still (the view has zoomed in by then).
    fn car_pixels(cars: usize, ego: usize) -> Vec<usize> {
        let mut env = Env::new(EnvConfig {
            num_cars: cars,
            grass_terminates: false,
            max_steps: 1000,
            ..EnvConfig::default()
        })
        .unwrap();
        env.reset(4);
        let idle = vec![
            Action {
                steer: 0.0,
                gas: 0.0,
                brake: 0.0
            };
            cars
        ];
        for _ in 0..60 {
            env.step(&idle).unwrap();
        }
        let mut frame = vec![0u8; 96 * 96 * 3];
        env.observation(ego, &mut frame).unwrap();
        (0..3)
            .map(|i| frame.chunks_exact(3).filter(|p| **p == colour(i)).count())
            .collect()
    }

    #[test]
    fn an_observation_draws_every_car_in_its_own_colour() {
        // On the start grid cars 1 and 2 stand beside and behind car 0, inside its view.
        let three = car_pixels(3, 0);
        assert!(three.iter().all(|&n| n > 0), "car 0 sees {three:?}");
        // In car 1's own view its hull has its own colour.
        assert!(car_pixels(3, 1)[1] > 0, "car 1 is drawn in its colour");
        let alone = car_pixels(1, 0);
        assert!(
            alone[0] > 0 && alone[1] == 0 && alone[2] == 0,
            "alone: {alone:?}"
        );
    }
}
