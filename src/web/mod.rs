//! The wasm-bindgen facade: the functions and classes the page in `www/` calls.
//!
//! Thin on purpose: it validates what JavaScript passes in, calls the library and lays results out
//! as flat typed arrays. Every fallible call returns `Result<_, JsError>` with a message the page
//! can show, and a panic hook turns any remaining panic into a console error with a Rust message
//! instead of an opaque `unreachable` trap. The items compile natively too, so the layout code is
//! unit-tested without a browser.

use wasm_bindgen::prelude::*;

use crate::env::track::Track;

/// Installs the panic hook once, when the module is instantiated.
#[wasm_bindgen(start)]
pub fn start() {
    console_error_panic_hook::set_once();
}

/// A value from JavaScript that the library cannot accept; the message says what was expected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

/// Largest integer a JavaScript number holds exactly (2^53 - 1): the page passes seeds as plain
/// numbers, not BigInts, so seeds above this cannot be typed in without silently changing.
pub const MAX_JS_SEED: f64 = 9_007_199_254_740_991.0;

/// Turns a JavaScript number into a track / episode seed: a whole number in 0 ..= 2^53 - 1.
pub fn seed_from_js(seed: f64) -> Result<u64, BadInput> {
    if seed.is_finite() && seed.fract() == 0.0 && (0.0..=MAX_JS_SEED).contains(&seed) {
        Ok(seed as u64)
    } else {
        Err(BadInput(format!(
            "seed must be a whole number from 0 to {MAX_JS_SEED}, got {seed}"
        )))
    }
}

/// Number of `f64`s per quad in the flat arrays: 4 corners, x then y, in the track's own order.
pub const FLOATS_PER_QUAD: usize = 8;

/// A quad's corners as x0, y0, … x3, y3.
fn flat_corners(quad: &[glam::DVec2; 4]) -> [f64; FLOATS_PER_QUAD] {
    let [a, b, c, d] = quad;
    [a.x, a.y, b.x, b.y, c.x, c.y, d.x, d.y]
}

/// A generated track laid out for drawing: road tiles and kerbs as flat corner arrays, in metres,
/// world coordinates (x right, y up).
#[wasm_bindgen]
#[derive(Debug, Clone, PartialEq)]
pub struct TrackGeometry {
    tiles: Vec<f64>,
    kerbs: Vec<f64>,
    kerb_red: Vec<u8>,
    start: [f64; 3],
    length_m: f64,
    attempts: u32,
}

impl TrackGeometry {
    /// Lays out `track` for the page.
    pub fn from_track(track: &Track) -> TrackGeometry {
        let (start, heading) = track.start();
        TrackGeometry {
            tiles: track.tiles.iter().flat_map(flat_corners).collect(),
            kerbs: track
                .kerbs
                .iter()
                .flat_map(|k| flat_corners(&k.quad))
                .collect(),
            kerb_red: track.kerbs.iter().map(|k| u8::from(k.red)).collect(),
            start: [start.x, start.y, heading],
            length_m: track.length_m(),
            attempts: track.attempts,
        }
    }
}

#[wasm_bindgen]
impl TrackGeometry {
    /// Road tiles, `FLOATS_PER_QUAD` numbers each (x0, y0, … x3, y3), in track order from the start.
    #[wasm_bindgen(getter)]
    pub fn tiles(&self) -> Vec<f64> {
        self.tiles.clone()
    }

    /// Kerb quads, laid out like `tiles`.
    #[wasm_bindgen(getter)]
    pub fn kerbs(&self) -> Vec<f64> {
        self.kerbs.clone()
    }

    /// One entry per kerb: 1 for a red kerb, 0 for a white one.
    #[wasm_bindgen(getter, js_name = kerbRed)]
    pub fn kerb_red(&self) -> Vec<u8> {
        self.kerb_red.clone()
    }

    /// Number of road tiles.
    #[wasm_bindgen(getter, js_name = tileCount)]
    pub fn tile_count(&self) -> usize {
        self.tiles.len() / FLOATS_PER_QUAD
    }

    /// Start pose of the first car: x and y in metres and heading in radians (the hull angle:
    /// 0 faces north, counter-clockwise positive; the body's forward axis is its local +y).
    #[wasm_bindgen(getter)]
    pub fn start(&self) -> Vec<f64> {
        self.start.to_vec()
    }

    /// Length of the centre line, metres.
    #[wasm_bindgen(getter, js_name = lengthM)]
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// How many generation attempts the seed needed (gym retries tracks that fail to close).
    #[wasm_bindgen(getter)]
    pub fn attempts(&self) -> u32 {
        self.attempts
    }

    /// Half the side of the square playfield, metres (the grass extends from -this to +this).
    #[wasm_bindgen(getter, js_name = playfieldM)]
    pub fn playfield_m(&self) -> f64 {
        crate::env::consts::PLAYFIELD
    }
}

/// What the page needs to draw a car, all from `env::consts` so that no dimension is repeated in
/// JavaScript: hull polygons and wheel boxes in the hull frame (metres, forward = +y) and the
/// hull colour of each car id (0..1 RGB).
#[derive(serde::Serialize)]
struct CarShape {
    hull: Vec<Vec<[f64; 2]>>,
    wheels: Vec<[[f64; 2]; 4]>,
    colors: Vec<[f64; 3]>,
}

fn car_shape_value() -> CarShape {
    use crate::env::consts::*;
    let metres = |poly: &[[f64; 2]]| poly.iter().map(|&[x, y]| [x * SIZE, y * SIZE]).collect();
    CarShape {
        hull: vec![
            metres(&HULL_POLY1),
            metres(&HULL_POLY2),
            metres(&HULL_POLY3),
            metres(&HULL_POLY4),
        ],
        wheels: WHEEL_POS
            .iter()
            .map(|&[x, y]| {
                [
                    [x - WHEEL_W, y + WHEEL_R],
                    [x + WHEEL_W, y + WHEEL_R],
                    [x + WHEEL_W, y - WHEEL_R],
                    [x - WHEEL_W, y - WHEEL_R],
                ]
            })
            .collect(),
        colors: CAR_COLORS.to_vec(),
    }
}

/// The car's drawing: `{ hull: [[[x, y], …], …], wheels: [[[x, y] ×4], …], colors: [[r, g, b], …] }`.
#[wasm_bindgen(js_name = carShape)]
pub fn car_shape() -> Result<JsValue, JsError> {
    Ok(serde_wasm_bindgen::to_value(&car_shape_value())?)
}

/// Generates the track for `seed` (a whole number, 0 ..= 2^53 - 1) and lays it out for drawing.
#[wasm_bindgen(js_name = trackGeometry)]
pub fn track_geometry(seed: f64) -> Result<TrackGeometry, JsError> {
    let seed = seed_from_js(seed)?;
    Ok(TrackGeometry::from_track(&Track::generate(seed)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_must_be_whole_safe_non_negative_numbers() {
        assert_eq!(seed_from_js(0.0), Ok(0));
        assert_eq!(seed_from_js(MAX_JS_SEED), Ok(9_007_199_254_740_991));
        for bad in [-1.0, 0.5, f64::NAN, f64::INFINITY, MAX_JS_SEED + 2.0] {
            let err = seed_from_js(bad).unwrap_err();
            assert!(err.0.contains("seed must be a whole number"), "{err}");
        }
    }

    #[test]
    fn car_shape_is_in_metres() {
        let shape = car_shape_value();
        assert_eq!(
            shape.hull.iter().map(Vec::len).collect::<Vec<_>>(),
            [4, 4, 8, 4]
        );
        let front = shape.hull[0].iter().map(|p| p[1]).fold(f64::MIN, f64::max);
        assert!(
            (front - 2.6).abs() < 1e-12,
            "front wing at 130 SIZE units = 2.6 m"
        );
        assert_eq!(shape.wheels.len(), 4);
    }

    #[test]
    fn geometry_has_one_quad_per_tile_and_kerb() {
        let track = Track::generate(3);
        let geometry = TrackGeometry::from_track(&track);
        assert_eq!(geometry.tile_count(), track.tiles.len());
        assert_eq!(geometry.tiles().len(), FLOATS_PER_QUAD * track.tiles.len());
        assert_eq!(geometry.kerbs().len(), FLOATS_PER_QUAD * track.kerbs.len());
        assert_eq!(geometry.kerb_red().len(), track.kerbs.len());
        assert!(geometry.tiles().iter().all(|v| v.is_finite()));
    }
}
