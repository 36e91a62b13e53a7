//! The wasm-bindgen facade: the functions and classes the page in `www/` calls.
//!
//! Thin on purpose: it validates what JavaScript passes in, calls the library and lays results out
//! as flat typed arrays. Every fallible call returns `Result<_, JsError>` with a one-line message
//! the page can show. Methods read their arguments as `JsValue`s ([`args`]), so no JavaScript of
//! the caller's runs while an object is borrowed except through catching calls; every number has
//! a declared range. The wasm build aborts on a panic: the instance traps (a
//! `WebAssembly.RuntimeError`), the object the call had borrowed stays borrowed, and the page
//! restarts its worker; the panic hook keeps the message for [`last_panic`]. The checks here are
//! what keeps arguments from reaching a panic. The items compile natively too, so the layout code
//! is unit-tested without a browser.

use wasm_bindgen::prelude::*;

mod args;
mod bench;
mod car;
mod catalogue;
mod compare;
mod eval;
mod race;
mod snapshot;
mod table;
mod track;
mod train;

pub use bench::{bench_env, bench_learn};
pub use car::car_shape;
pub use catalogue::{catalogue, catalogue_of_library, Catalogue};
pub use compare::{compare_budget, compare_fit, CompareFit, MAX_COMPARED_RUNS, MIN_COMPARED_RUNS};
pub use eval::{agent_info, WasmEvaluator};
pub use race::WasmRace;
pub use snapshot::{car_view_fields, CarView, CAR_VIEW_FIELDS, CAR_VIEW_LEN, SCENE_LEN};
pub use table::{paper_rows, paper_table, PaperRow};
pub use track::{track_geometry, TrackGeometry, FLOATS_PER_QUAD};
pub use train::{preset_config, reference_config, WasmTrainer};

pub(crate) use args::text_arg;

use crate::config::schema::MAX_EXACT_SEED;
use std::sync::Mutex;

/// Most env steps (or evaluation ticks) one `run` call takes: the page asks for a frame's worth.
pub const MAX_STEPS_PER_CALL: u32 = 1_000_000;

/// Longest wall-clock slice one `runFor` call trains for, seconds.
pub const MAX_SLICE_S: f64 = 60.0;

/// Longest wall-clock time one `benchEnv` / `benchLearn` call measures for, seconds.
pub const MAX_BENCH_S: f64 = 600.0;

/// The message of the last Rust panic, kept so the page can show it: after a panic the wasm
/// instance traps, and JavaScript only sees an opaque `RuntimeError: unreachable`.
static LAST_PANIC: Mutex<String> = Mutex::new(String::new());

/// Installs the panic hook once, when the module is instantiated: the message goes to the
/// console (console_error_panic_hook) and into [`last_panic`].
#[wasm_bindgen(start)]
pub fn start() {
    std::panic::set_hook(Box::new(|info| {
        if let Ok(mut last) = LAST_PANIC.lock() {
            *last = info.to_string();
        }
        console_error_panic_hook::hook(info);
    }));
}

/// The last panic's message ("" if none): what the page shows after a `RuntimeError` from wasm.
#[wasm_bindgen(js_name = lastPanic)]
pub fn last_panic() -> String {
    LAST_PANIC.lock().map(|m| m.clone()).unwrap_or_default()
}

/// Any library error as a JavaScript `Error` carrying its message.
pub(crate) fn js_error(e: impl std::fmt::Display) -> JsError {
    JsError::new(&e.to_string())
}

/// A library value as JSON text for JavaScript's `JSON.parse` (so that u64 seeds and `None`
/// arrive as plain numbers and `null`).
pub(crate) fn to_json<T: crate::json::ToJson>(value: &T) -> Result<String, JsError> {
    Ok(crate::json::to_string(value))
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

/// A JavaScript number that must be a whole count from `min` to `max` (wasm-bindgen's own u32
/// conversion wraps: -1 would become 4,294,967,295).
pub fn count_from_js(x: f64, what: &str, min: u32, max: u32) -> Result<u32, BadInput> {
    if x.is_finite() && x.fract() == 0.0 && (f64::from(min)..=f64::from(max)).contains(&x) {
        Ok(x as u32)
    } else {
        Err(BadInput(format!(
            "{what} must be a whole number from {min} to {max}, got {x}"
        )))
    }
}

/// Turns a JavaScript number into a track / episode seed: a whole number in 0 ..= 2^53 - 1.
pub fn seed_from_js(seed: f64) -> Result<u64, BadInput> {
    if seed.is_finite() && seed.fract() == 0.0 && (0.0..=MAX_EXACT_SEED).contains(&seed) {
        Ok(seed as u64)
    } else {
        Err(BadInput(format!(
            "seed must be a whole number from 0 to {MAX_EXACT_SEED}, got {seed}"
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_must_be_whole_safe_non_negative_numbers() {
        assert_eq!(seed_from_js(0.0), Ok(0));
        assert_eq!(seed_from_js(MAX_EXACT_SEED), Ok(9_007_199_254_740_991));
        for bad in [-1.0, 0.5, f64::NAN, f64::INFINITY, MAX_EXACT_SEED + 2.0] {
            let err = seed_from_js(bad).unwrap_err();
            assert!(err.0.contains("seed must be a whole number"), "{err}");
        }
    }
}
