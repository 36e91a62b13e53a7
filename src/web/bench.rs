//! The `racer bench` numbers, measured inside wasm (node or a browser) so the README can set the
//! wasm rates beside the native ones. The clock is JavaScript's `Date.now()`, in seconds.

use wasm_bindgen::prelude::*;

fn now_s() -> f64 {
    js_sys::Date::now() / 1000.0
}

/// `seconds` if it is more than 0 and at most [`super::MAX_BENCH_S`].
fn bench_seconds(seconds: f64) -> Result<f64, JsError> {
    let max = super::MAX_BENCH_S;
    if seconds > 0.0 && seconds <= max {
        Ok(seconds)
    } else {
        Err(JsError::new(&format!(
            "seconds must be > 0 and at most {max}, got {seconds}"
        )))
    }
}

/// `racer bench env` inside wasm: a JSON string with env_sensor_steps_per_s,
/// env_pixel_steps_per_s and reset_ms.
#[wasm_bindgen(js_name = benchEnv)]
pub fn bench_env(seconds: f64) -> Result<String, JsError> {
    let seconds = bench_seconds(seconds)?;
    Ok(crate::bench::bench_env(seconds, &now_s).to_string())
}

/// `racer bench learn` inside wasm: a JSON string with the updates per second of each learner.
#[wasm_bindgen(js_name = benchLearn)]
pub fn bench_learn(seconds: f64) -> Result<String, JsError> {
    let seconds = bench_seconds(seconds)?;
    crate::bench::bench_learn(seconds, &now_s)
        .map(|v| v.to_string())
        .map_err(|e| JsError::new(&e.to_string()))
}
