//! Track generation (docs/env.md §3): twelve random checkpoints, a proportional-steering walk around
//! them, the last complete lap cut out of the walk, gym's element-wise "well glued" check,
//! retries, road tiles and the red/white kerbs. Also a spatial grid so that wheel/tile contacts
//! and the grass test only look at nearby polygons.

use core::f64::consts::PI;

use glam::DVec2;

use super::consts::*;
use super::geom::{self, sign};
use crate::rng::Rng;

/// One centre-line point: polar angle about the origin (as the walk stored it), heading β
/// (gym convention, 0 = north, CCW) and position. Point `i` is the forward end of tile `i`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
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

    /// Appends to `out` the tiles whose cells meet the box [lo, hi] (candidates, may repeat
    /// across calls but not within one call).
    pub fn tiles_near(&self, lo: DVec2, hi: DVec2, out: &mut Vec<usize>) {
        out.clear();
        self.grid.visit(lo, hi, |entry| {
            if let Entry::Tile(i) = entry {
                if !out.contains(&(i as usize)) {
                    out.push(i as usize);
                }
            }
        });
    }

    /// True when `p` is strictly inside any tile or kerb quad — the multi-car env's road test,
    /// where kerbs count as road (§8, §9 `is_driving_on_grass`). The sensor adds a 1 µm edge
    /// tolerance on top (`sensors::EDGE_TOLERANCE_M`).
    pub fn on_road_or_kerb(&self, p: DVec2) -> bool {
        let mut inside = false;
        self.grid.visit(p, p, |entry| {
            if inside {
                return;
            }
            let quad = match entry {
                Entry::Tile(i) => &self.tiles[i as usize],
                Entry::Kerb(k) => &self.kerbs[k as usize].quad,
            };
            inside = geom::strictly_inside_convex(p, quad);
        });
        inside
    }

    /// True when `p` is within `tol` m of a tile quad: inside it, on its boundary or just outside.
    /// The grass sensor adds this to the strict test so that a point on the edge two tiles
    /// share counts as road (see `sensors::EDGE_TOLERANCE_M`).
    pub fn near_tile(&self, p: DVec2, tol: f64) -> bool {
        let mut near = false;
        let probe = [p];
        self.grid.visit(p, p, |entry| {
            if let (false, Entry::Tile(i)) = (near, entry) {
                let quad = &self.tiles[i as usize];
                let (lo, hi) = geom::bounds(quad);
                let inside_bounds = p.x >= lo.x - tol
                    && p.y >= lo.y - tol
                    && p.x <= hi.x + tol
                    && p.y <= hi.y + tol;
                near = inside_bounds && geom::separation(&probe, quad) < tol;
            }
        });
        near
    }

    /// Index of the first nearest centre-line point to `p` (brute force, first minimum, as the
    /// sensors define it in docs/env.md, §9).
    pub fn nearest_point(&self, p: DVec2) -> usize {
        let mut best = 0;
        let mut best_d = f64::INFINITY;
        for (j, q) in self.points.iter().enumerate() {
            let d = (q.x - p.x) * (q.x - p.x) + (q.y - p.y) * (q.y - p.y);
            if d < best_d {
                best_d = d;
                best = j;
            }
        }
        best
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

/// What a grid cell lists.
#[derive(Clone, Copy, Debug)]
enum Entry {
    Tile(u32),
    Kerb(u32),
}

/// A uniform grid over the track's bounds; each cell lists the tiles and kerbs whose bounding box
/// (grown by the contact tolerance) meets it.
#[derive(Clone, Debug)]
struct Grid {
    origin: DVec2,
    cols: usize,
    rows: usize,
    cell_starts: Vec<u32>,
    entries: Vec<Entry>,
}

/// Grid cell size, m: a few tiles per cell.
const GRID_CELL: f64 = 8.0;

impl Grid {
    fn build(tiles: &[[DVec2; 4]], kerbs: &[Kerb]) -> Grid {
        let all = tiles.iter().chain(kerbs.iter().map(|k| &k.quad));
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for quad in all.clone() {
            let (a, b) = geom::bounds(quad);
            lo = lo.min(a);
            hi = hi.max(b);
        }
        let origin = lo - DVec2::splat(GRID_CELL);
        let cols = (((hi.x - origin.x) / GRID_CELL) as usize + 2).max(1);
        let rows = (((hi.y - origin.y) / GRID_CELL) as usize + 2).max(1);
        let mut cells: Vec<Vec<Entry>> = vec![Vec::new(); cols * rows];
        let pad = DVec2::splat(CONTACT_TOLERANCE);
        let mut add = |quad: &[DVec2; 4], entry: Entry| {
            let (a, b) = geom::bounds(quad);
            let (c0, r0) = cell_of(origin, a - pad, cols, rows);
            let (c1, r1) = cell_of(origin, b + pad, cols, rows);
            for r in r0..=r1 {
                for c in c0..=c1 {
                    cells[r * cols + c].push(entry);
                }
            }
        };
        for (i, t) in tiles.iter().enumerate() {
            add(t, Entry::Tile(i as u32));
        }
        for (k, kerb) in kerbs.iter().enumerate() {
            add(&kerb.quad, Entry::Kerb(k as u32));
        }
        let mut cell_starts = Vec::with_capacity(cells.len() + 1);
        let mut entries = Vec::new();
        for cell in &cells {
            cell_starts.push(entries.len() as u32);
            entries.extend_from_slice(cell);
        }
        cell_starts.push(entries.len() as u32);
        Grid {
            origin,
            cols,
            rows,
            cell_starts,
            entries,
        }
    }

    /// Calls `f` for every entry of the cells that meet [lo, hi]. An entry spanning several of
    /// those cells is visited once per cell.
    fn visit(&self, lo: DVec2, hi: DVec2, mut f: impl FnMut(Entry)) {
        let (c0, r0) = cell_of(self.origin, lo, self.cols, self.rows);
        let (c1, r1) = cell_of(self.origin, hi, self.cols, self.rows);
        for r in r0..=r1 {
            for c in c0..=c1 {
                let cell = r * self.cols + c;
                let (s, e) = (self.cell_starts[cell], self.cell_starts[cell + 1]);
                for entry in &self.entries[s as usize..e as usize] {
                    f(*entry);
                }
            }
        }
    }
}

/// The cell holding `p`, clamped into the grid (far-away points map to edge cells, which hold
/// no polygons, so lookups there find nothing).
fn cell_of(origin: DVec2, p: DVec2, cols: usize, rows: usize) -> (usize, usize) {
    // No floor(): negatives clamp to 0 anyway and `as` truncates the rest the same way, and
    // floor() is a libm call on baseline x86-64 (it showed up in the env's profile).
    let c = (p.x - origin.x) / GRID_CELL;
    let r = (p.y - origin.y) / GRID_CELL;
    let clamp = |v: f64, n: usize| -> usize {
        if v.is_nan() || v < 0.0 {
            0
        } else {
            (v as usize).min(n - 1)
        }
    };
    (clamp(c, cols), clamp(r, rows))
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
    fn road_lookup_agrees_with_brute_force() {
        let t = Track::generate(3);
        let mut rng = Rng::new(9);
        let mut near = Vec::new();
        for _ in 0..2000 {
            let p = DVec2::new(rng.uniform(-300.0, 300.0), rng.uniform(-300.0, 300.0));
            let brute = t.tiles.iter().any(|q| geom::strictly_inside_convex(p, q))
                || t.kerbs
                    .iter()
                    .any(|k| geom::strictly_inside_convex(p, &k.quad));
            assert_eq!(t.on_road_or_kerb(p), brute, "{p}");
            let close = t.tiles.iter().any(|q| geom::separation(&[p], q) < 1e-6);
            assert_eq!(t.near_tile(p, 1e-6), close, "{p}");
            let lo = p - DVec2::splat(1.0);
            let hi = p + DVec2::splat(1.0);
            t.tiles_near(lo, hi, &mut near);
            let probe = [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)];
            for (i, q) in t.tiles.iter().enumerate() {
                if geom::separation(&probe, q) < 0.0 {
                    assert!(near.contains(&i), "tile {i} missing near {p}");
                }
            }
        }
    }

    #[test]
    fn shared_tile_edges_are_near_a_tile() {
        let t = Track::generate(4);
        for i in 0..t.len() {
            let p = t.points[i].pos();
            assert!(t.near_tile(p, 1e-6), "point {i}");
        }
        assert!(!t.near_tile(DVec2::new(1000.0, 0.0), 1e-6));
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
