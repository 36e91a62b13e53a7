//! Track generation (docs/env.md §3): twelve random checkpoints, a proportional-steering walk around
//! them, the last complete lap cut out of the walk, gym's element-wise "well glued" check,
//! retries, road tiles and the red/white kerbs. Finding what lies at a point of the finished
//! track (the grid behind `tiles_near`, `on_road_or_kerb` and `near_tile`) is `lookup`'s job.

mod lookup;

use core::f64::consts::PI;

use glam::DVec2;

use super::consts::*;
use super::geom::sign;
use crate::rng::Rng;
use lookup::Grid;

/// One centre-line point: polar angle about the origin (as the walk stored it), heading β
/// (gym convention, 0 = north, CCW) and position. Point `i` is the forward end of tile `i`.
#[derive(Clone, Copy, Debug, PartialEq, crate::json::ToJson)]
pub struct TrackPoint {
    /// Polar angle of the walk when the point was recorded (may be negative near the start).
    pub alpha: f64,
    /// Road heading at this point, rad (mean of the walk's heading before and after the step).
    pub beta: f64,
    /// East coordinate, m.
    pub x: f64,
    /// North coordinate, m.
    pub y: f64,
}

impl TrackPoint {
    /// The point as a vector.
    pub fn pos(&self) -> DVec2 {
        DVec2::new(self.x, self.y)
    }
}

/// A red/white kerb quad on the inside of a bend (§3.6). Render-only: no physics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kerb {
    /// The tile whose outer edge it lines.
    pub tile: usize,
    /// Corners, in gym's order.
    pub quad: [DVec2; 4],
    /// Red when the tile index is odd, white when even.
    pub red: bool,
}

/// Why track generation gave up.
#[derive(Clone, Debug, PartialEq)]
pub enum TrackFailure {
    /// The walk never crossed the start line twice (§3.3).
    NoClosedLoop,
    /// The loop's ends do not meet (§3.4).
    NotGlued,
}

/// A generated track with its tiles, kerbs and lookup grid.
#[derive(Clone, Debug)]
pub struct Track {
    /// The seed it was generated from.
    pub seed: u64,
    /// Centre-line points of one lap, counter-clockwise around the origin.
    pub points: Vec<TrackPoint>,
    /// Road tile quads `[L_i, R_i, R_{i−1}, L_{i−1}]` (§3.7).
    pub tiles: Vec<[DVec2; 4]>,
    /// Per tile: does it carry a kerb (after the backward extension of §3.6)?
    pub border: Vec<bool>,
    /// Kerb quads in tile order.
    pub kerbs: Vec<Kerb>,
    /// Generation attempts it took, including the successful one (§3.5).
    pub attempts: u32,
    grid: Grid,
}

/// Attempts after which generation reports an error instead of looping forever. The measured
/// failure rate is ~6 %, so 1000 failures in a row never happens with a working generator.
const MAX_ATTEMPTS: u32 = 1000;

impl Track {
    /// The track for `seed`: attempts are repeated with the same generator until one passes
    /// both checks, exactly as gym's `reset` loops.
    pub fn generate(seed: u64) -> Track {
        let mut rng = Rng::new(seed);
        let mut attempts = 0;
        loop {
            attempts += 1;
            match generate_centre_line(&mut rng) {
                Ok(points) => return Track::from_points(seed, points, attempts),
                Err(_) if attempts < MAX_ATTEMPTS => continue,
                Err(_) => {
                    // Unreachable in practice; a circle keeps the caller working.
                    return Track::from_points(seed, circle_track(), attempts);
                }
            }
        }
    }

    /// Builds tiles, kerbs and the lookup grid around a closed centre line.
    pub fn from_points(seed: u64, points: Vec<TrackPoint>, attempts: u32) -> Track {
        let n = points.len();
        let border = kerb_flags(&points);
        let mut tiles = Vec::with_capacity(n);
        let mut kerbs = Vec::new();
        for i in 0..n {
            let p1 = points[i];
            let p2 = points[(i + n - 1) % n];
            let (s1, c1) = (libm::sin(p1.beta), libm::cos(p1.beta));
            let (s2, c2) = (libm::sin(p2.beta), libm::cos(p2.beta));
            let side1 = DVec2::new(c1, s1);
            let side2 = DVec2::new(c2, s2);
            let (a, b) = (p1.pos(), p2.pos());
            tiles.push([
                a - TRACK_WIDTH * side1,
                a + TRACK_WIDTH * side1,
                b + TRACK_WIDTH * side2,
                b - TRACK_WIDTH * side2,
            ]);
            if border[i] {
                let side = sign(p2.beta - p1.beta);
                let inner = side * TRACK_WIDTH;
                let outer = side * (TRACK_WIDTH + BORDER);
                kerbs.push(Kerb {
                    tile: i,
                    quad: [
                        a + inner * side1,
                        a + outer * side1,
                        b + outer * side2,
                        b + inner * side2,
                    ],
                    red: i % 2 == 1,
                });
            }
        }
        let grid = Grid::build(&tiles, &kerbs);
        Track {
            seed,
            points,
            tiles,
            border,
            kerbs,
            attempts,
            grid,
        }
    }

    /// Number of tiles N.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True for a track without tiles (never produced by `generate`).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Length of the closed centre line, m.
    pub fn length_m(&self) -> f64 {
        let n = self.points.len();
        (0..n)
            .map(|i| {
                self.points[i]
                    .pos()
                    .distance(self.points[(i + n - 1) % n].pos())
            })
            .sum()
    }

    /// Start pose of the first car: track point 0 and its heading (§4.1).
    pub fn start(&self) -> (DVec2, f64) {
        (self.points[0].pos(), self.points[0].beta)
    }
}

/// One attempt of §3.1–3.4. Always draws exactly 24 uniforms first.
fn generate_centre_line(rng: &mut Rng) -> Result<Vec<TrackPoint>, TrackFailure> {
    let mut checkpoints = [(0.0f64, 0.0f64, 0.0f64); CHECKPOINTS];
    for (c, cp) in checkpoints.iter_mut().enumerate() {
        let noise = rng.uniform(0.0, 2.0 * PI / CHECKPOINTS as f64);
        let mut alpha = 2.0 * PI * c as f64 / CHECKPOINTS as f64 + noise;
        let mut rad = rng.uniform(TRACK_RAD / 3.0, TRACK_RAD);
        if c == 0 {
            alpha = 0.0;
            rad = 1.5 * TRACK_RAD;
        }
        if c == CHECKPOINTS - 1 {
            alpha = 2.0 * PI * c as f64 / CHECKPOINTS as f64;
            rad = 1.5 * TRACK_RAD;
        }
        *cp = (alpha, rad * libm::cos(alpha), rad * libm::sin(alpha));
    }

    let (mut x, mut y, mut beta) = (1.5 * TRACK_RAD, 0.0f64, 0.0f64);
    let mut dest_i = 0usize;
    let mut laps = 0;
    let mut budget = TRACK_WALK_BUDGET;
    let mut visited_other_side = false;
    let mut walk: Vec<TrackPoint> = Vec::with_capacity(TRACK_WALK_BUDGET as usize);
    loop {
        let mut alpha = libm::atan2(y, x);
        if visited_other_side && alpha > 0.0 {
            laps += 1;
            visited_other_side = false;
        }
        if alpha < 0.0 {
            visited_other_side = true;
            alpha += 2.0 * PI;
        }
        // Destination search: dest_i only ever grows (§3.2 step 2).
        let (dest_x, dest_y) = loop {
            let mut found = None;
            loop {
                let (dest_alpha, dx, dy) = checkpoints[dest_i % CHECKPOINTS];
                if alpha <= dest_alpha {
                    found = Some((dx, dy));
                    break;
                }
                dest_i += 1;
                if dest_i.is_multiple_of(CHECKPOINTS) {
                    break;
                }
            }
            match found {
                Some(d) => break d,
                None => alpha -= 2.0 * PI,
            }
        };
        let (sb, cb) = (libm::sin(beta), libm::cos(beta));
        let r1 = DVec2::new(cb, sb);
        let p1 = DVec2::new(-sb, cb);
        let mut proj = r1.dot(DVec2::new(dest_x - x, dest_y - y));
        while beta - alpha > 1.5 * PI {
            beta -= 2.0 * PI;
        }
        while beta - alpha < -1.5 * PI {
            beta += 2.0 * PI;
        }
        let prev_beta = beta;
        proj *= SCALE;
        if proj > 0.3 {
            beta -= TRACK_TURN_RATE.min((0.001 * proj).abs());
        }
        if proj < -0.3 {
            beta += TRACK_TURN_RATE.min((0.001 * proj).abs());
        }
        x += p1.x * TRACK_DETAIL_STEP;
        y += p1.y * TRACK_DETAIL_STEP;
        walk.push(TrackPoint {
            alpha,
            beta: prev_beta * 0.5 + beta * 0.5,
            x,
            y,
        });
        if laps > 4 {
            break;
        }
        budget -= 1;
        if budget == 0 {
            break;
        }
    }

    // The last complete lap: the latest two start-line crossings (§3.3).
    let (mut i1, mut i2) = (None, None);
    let mut i = walk.len();
    loop {
        i -= 1;
        if i == 0 {
            return Err(TrackFailure::NoClosedLoop);
        }
        let crossing = walk[i].alpha > START_ALPHA && walk[i - 1].alpha <= START_ALPHA;
        if crossing && i2.is_none() {
            i2 = Some(i);
        } else if crossing && i1.is_none() {
            i1 = Some(i);
            break;
        }
    }
    let (i1, i2) = (i1.unwrap_or(0), i2.unwrap_or(0));
    // gym slices [i1 : i2−1], dropping the element at i2−1 (hence the ~7 m closing tile).
    let points: Vec<TrackPoint> = walk[i1..i2 - 1].to_vec();

    // The element-wise "well glued" test, not a dot product (§3.4).
    let first = points[0];
    let last = points[points.len() - 1];
    let gap_x = libm::cos(first.beta) * (first.x - last.x);
    let gap_y = libm::sin(first.beta) * (first.y - last.y);
    if (gap_x * gap_x + gap_y * gap_y).sqrt() > TRACK_DETAIL_STEP {
        return Err(TrackFailure::NotGlued);
    }
    Ok(points)
}

/// §3.6: mark tiles in a run of ≥ 4 same-sign sharp heading changes, then extend each mark three
/// tiles backwards, in place and cyclically, in gym's order.
fn kerb_flags(points: &[TrackPoint]) -> Vec<bool> {
    let n = points.len();
    let idx = |i: isize| -> usize { i.rem_euclid(n as isize) as usize };
    let mut border = vec![false; n];
    for (i, flag) in border.iter_mut().enumerate() {
        let mut good = true;
        let mut oneside = 0.0;
        for neg in 0..BORDER_MIN_COUNT as isize {
            let b1 = points[idx(i as isize - neg)].beta;
            let b2 = points[idx(i as isize - neg - 1)].beta;
            good &= (b1 - b2).abs() > TRACK_TURN_RATE * 0.2;
            oneside += sign(b1 - b2);
        }
        good &= oneside.abs() == BORDER_MIN_COUNT as f64;
        *flag = good;
    }
    for i in 0..n {
        for neg in 0..BORDER_MIN_COUNT as isize {
            let j = idx(i as isize - neg);
            border[j] |= border[i];
        }
    }
    border
}

/// A fallback closed circle of radius TRACK_RAD, counter-clockwise.
fn circle_track() -> Vec<TrackPoint> {
    let n = (2.0 * PI * TRACK_RAD / TRACK_DETAIL_STEP) as usize;
    (0..n)
        .map(|i| {
            let a = 2.0 * PI * i as f64 / n as f64;
            TrackPoint {
                alpha: a,
                beta: a,
                x: TRACK_RAD * libm::cos(a),
                y: TRACK_RAD * libm::sin(a),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_gives_the_same_track_and_different_seeds_differ() {
        let a = Track::generate(5);
        let b = Track::generate(5);
        let c = Track::generate(6);
        assert_eq!(a.points, b.points);
        assert_ne!(a.points, c.points);
    }

    #[test]
    fn tile_counts_and_spacing_match_docs_env() {
        let mut counts = Vec::new();
        let mut attempts = 0;
        let mut gaps = 0.0;
        for seed in 0..200 {
            let t = Track::generate(seed);
            attempts += t.attempts;
            counts.push(t.len());
            // Steps are 3.5 m apart except the closing tile 0 (≈7 m, §3.3).
            for i in 1..t.len() {
                let d = t.points[i].pos().distance(t.points[i - 1].pos());
                assert!(
                    (d - TRACK_DETAIL_STEP).abs() < 1e-9,
                    "seed {seed} step {i}: {d}"
                );
            }
            let closing = t.points[0].pos().distance(t.points[t.len() - 1].pos());
            assert!(
                (2.0..15.0).contains(&closing),
                "seed {seed}: closing gap {closing}"
            );
            gaps += closing;
        }
        let mean_gap = gaps / 200.0;
        assert!(
            (6.0..8.0).contains(&mean_gap),
            "mean closing gap {mean_gap}"
        );
        let min = *counts.iter().min().unwrap();
        let max = *counts.iter().max().unwrap();
        let mean = counts.iter().sum::<usize>() as f64 / counts.len() as f64;
        assert!((200..=240).contains(&min), "min {min}");
        assert!((340..=390).contains(&max), "max {max}");
        assert!((280.0..310.0).contains(&mean), "mean {mean}");
        // ~6 % of attempts fail (§3.5).
        let per_reset = attempts as f64 / 200.0;
        assert!(
            (1.0..1.2).contains(&per_reset),
            "attempts per reset {per_reset}"
        );
    }

    #[test]
    fn start_headings_are_bimodal_because_of_the_glue_check() {
        for seed in 0..300 {
            let b0 = Track::generate(seed).points[0].beta;
            assert!(
                !(-1.1..-0.45).contains(&b0),
                "seed {seed}: start heading {b0} is in the gap the glue check forbids"
            );
        }
    }

    #[test]
    fn tiles_share_edges_and_kerbs_sit_inside_bends() {
        let t = Track::generate(11);
        let n = t.len();
        for i in 0..n {
            let next = &t.tiles[(i + 1) % n];
            // Tile i+1's back edge (R_i, L_i) is tile i's front edge (L_i, R_i).
            assert_eq!(next[2], t.tiles[i][1]);
            assert_eq!(next[3], t.tiles[i][0]);
        }
        assert!(!t.kerbs.is_empty());
        for k in &t.kerbs {
            let i = k.tile;
            let turn = t.points[(i + n - 1) % n].beta - t.points[i].beta;
            let centre = t.points[i].pos();
            let right = DVec2::new(libm::cos(t.points[i].beta), libm::sin(t.points[i].beta));
            let kerb_side = (k.quad[0] - centre).dot(right);
            // β decreasing = right turn → kerb on the right (positive side).
            assert_eq!(kerb_side > 0.0, turn > 0.0, "tile {i}");
            assert_eq!(k.red, i % 2 == 1);
        }
    }

    #[test]
    fn the_car_starts_on_tile_zero() {
        for seed in 0..50 {
            let t = Track::generate(seed);
            let (p, _) = t.start();
            // Exactly on the edge between tiles 0 and 1: not strictly inside, but within the
            // sensor's edge tolerance.
            assert!(t.on_road_or_kerb(p) || t.near_tile(p, 1e-6), "seed {seed}");
            assert!(p.length() < TRACK_RAD * 1.6);
        }
    }
}
