//! The track, laid out for drawing: tiles and kerbs as flat corner arrays.

use wasm_bindgen::prelude::*;

use super::seed_from_js;
use crate::env::track::Track;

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
