//! The wasm-bindgen facade: the functions and classes the page in `www/` calls.
//!
//! Thin on purpose: it validates what JavaScript passes in, calls the library and lays results out
//! as flat typed arrays. Every fallible call returns `Result<_, JsError>` with a message the page
//! can show, and a panic hook turns any remaining panic into a console error with a Rust message
//! instead of an opaque `unreachable` trap. The items compile natively too, so the layout code is
//! unit-tested without a browser.

use wasm_bindgen::prelude::*;

mod bench;
mod car;
mod env;
mod track;

pub use bench::{bench_env, bench_learn};
pub use car::car_shape;
pub use env::{WasmEnv, ACTION_LEN, CAR_STATE_FIELDS, CAR_STATE_LEN};
pub use track::{track_geometry, TrackGeometry, FLOATS_PER_QUAD};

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
}
