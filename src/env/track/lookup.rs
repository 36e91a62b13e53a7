//! Where a point is on a track: a uniform grid over the tiles and kerbs, so that wheel/tile
//! contacts, the grass test and the sensors only look at nearby polygons.

use glam::DVec2;

use super::{Kerb, Track};
use crate::env::consts::CONTACT_TOLERANCE;
use crate::env::geom;

impl Track {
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

/// What a grid cell lists.
#[derive(Clone, Copy, Debug)]
enum Entry {
    Tile(u32),
    Kerb(u32),
}

/// A uniform grid over the track's bounds; each cell lists the tiles and kerbs whose bounding box
/// (grown by the contact tolerance) meets it.
#[derive(Clone, Debug)]
pub(super) struct Grid {
    origin: DVec2,
    cols: usize,
    rows: usize,
    cell_starts: Vec<u32>,
    entries: Vec<Entry>,
}

/// Grid cell size, m: a few tiles per cell.
const GRID_CELL: f64 = 8.0;

impl Grid {
    pub(super) fn build(tiles: &[[DVec2; 4]], kerbs: &[Kerb]) -> Grid {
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
    use crate::rng::Rng;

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
}
