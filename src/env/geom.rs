//! Small 2-D geometry for convex polygons: the wheel-box/tile overlap test and the
//! "strictly inside a road polygon" test of the grass sensor; and numpy's `sign`, which the
//! car, the track and the renderer share.

use glam::DVec2;

/// numpy's `sign`: −1, 0 or +1 (0 for ±0; NaN gives 0), as gym's formulas use it.
#[inline]
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The corners of a box of half-extents (`half_w`, `half_h`) centred at `centre` and rotated by
/// `angle` (gym convention: local +y is forward along (−sin, cos)). Corners are counter-clockwise.
pub fn oriented_box(centre: DVec2, sin: f64, cos: f64, half_w: f64, half_h: f64) -> [DVec2; 4] {
    let right = DVec2::new(cos, sin);
    let fwd = DVec2::new(-sin, cos);
    let (rx, fy) = (right * half_w, fwd * half_h);
    [
        centre - rx - fy,
        centre + rx - fy,
        centre + rx + fy,
        centre - rx + fy,
    ]
}

/// Largest separation of two convex polygons along the edge normals of either (the separating
/// axis test). Negative means they overlap; for disjoint shapes it is a lower bound on the gap,
/// exact whenever the closest features are a vertex and an edge. Winding may be either way.
pub fn separation(a: &[DVec2], b: &[DVec2]) -> f64 {
    one_sided_separation(a, b).max(one_sided_separation(b, a))
}

fn one_sided_separation(a: &[DVec2], b: &[DVec2]) -> f64 {
    let n = a.len();
    let mut best = f64::NEG_INFINITY;
    for i in 0..n {
        let p = a[i];
        let edge = a[(i + 1) % n] - p;
        let len = edge.length();
        if len == 0.0 {
            continue;
        }
        // Normal pointing away from the polygon, whichever the winding.
        let mut normal = DVec2::new(edge.y, -edge.x) / len;
        let centre_side = a
            .iter()
            .map(|q| (*q - p).dot(normal))
            .fold(0.0, |acc: f64, d| if d.abs() > acc.abs() { d } else { acc });
        if centre_side > 0.0 {
            normal = -normal;
        }
        let min_b = b
            .iter()
            .map(|q| (*q - p).dot(normal))
            .fold(f64::INFINITY, f64::min);
        best = best.max(min_b);
    }
    best
}

/// True when `p` lies strictly inside the convex polygon `poly` (on an edge counts as outside,
/// like shapely's `within`). Winding may be either way; a degenerate polygon contains nothing.
pub fn strictly_inside_convex(p: DVec2, poly: &[DVec2]) -> bool {
    let n = poly.len();
    let mut sign = 0.0;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        let c = (b - a).perp_dot(p - a);
        if c == 0.0 {
            // On this edge's line: outside if the edge is real, skip a zero-length edge.
            if a == b {
                continue;
            }
            return false;
        }
        if sign == 0.0 {
            sign = c.signum();
        } else if c.signum() != sign {
            return false;
        }
    }
    sign != 0.0
}

/// Axis-aligned bounds (min, max) of a point set.
pub fn bounds(points: &[DVec2]) -> (DVec2, DVec2) {
    points.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_square(offset: DVec2) -> [DVec2; 4] {
        [
            offset,
            offset + DVec2::X,
            offset + DVec2::ONE,
            offset + DVec2::Y,
        ]
    }

    #[test]
    fn separation_measures_the_gap_and_the_overlap() {
        let a = unit_square(DVec2::ZERO);
        let b = unit_square(DVec2::new(1.5, 0.2));
        assert!((separation(&a, &b) - 0.5).abs() < 1e-12);
        let c = unit_square(DVec2::new(0.75, 0.0));
        assert!((separation(&a, &c) + 0.25).abs() < 1e-12);
        // Winding does not matter.
        let mut rev = c;
        rev.reverse();
        assert!((separation(&a, &rev) + 0.25).abs() < 1e-12);
    }

    #[test]
    fn rotated_box_has_the_right_corners() {
        let half = core::f64::consts::FRAC_PI_2;
        let corners = oriented_box(DVec2::ZERO, libm::sin(half), libm::cos(half), 1.0, 2.0);
        // Facing west: forward is −x, so the box spans x in [−2, 2] and y in [−1, 1].
        let (lo, hi) = bounds(&corners);
        assert!((lo - DVec2::new(-2.0, -1.0)).length() < 1e-12);
        assert!((hi - DVec2::new(2.0, 1.0)).length() < 1e-12);
    }

    #[test]
    fn inside_is_strict() {
        let sq = unit_square(DVec2::ZERO);
        assert!(strictly_inside_convex(DVec2::splat(0.5), &sq));
        assert!(!strictly_inside_convex(DVec2::new(1.0, 0.5), &sq));
        assert!(!strictly_inside_convex(DVec2::new(1.5, 0.5), &sq));
        let mut rev = sq;
        rev.reverse();
        assert!(strictly_inside_convex(DVec2::splat(0.5), &rev));
    }
}
