//! The wasm-bindgen facade, run as wasm on node (`wasm-pack test --node -- --test wasm_node`).
//! Not `run_in_browser`: node is enough for everything that does not draw, and is fast.
#![cfg(target_arch = "wasm32")]

use ensemble_racer::web::{track_geometry, WasmEnv, CAR_STATE_LEN, FLOATS_PER_QUAD};
use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_test::wasm_bindgen_test;

fn message(err: wasm_bindgen::JsError) -> String {
    let value = JsValue::from(err);
    js_sys::Reflect::get(&value, &JsValue::from_str("message"))
        .ok()
        .and_then(|m| m.as_string())
        .unwrap_or_default()
}

#[wasm_bindgen_test]
fn same_seed_gives_the_same_geometry() {
    let a = track_geometry(7.0).expect("seed 7 is valid");
    let b = track_geometry(7.0).expect("seed 7 is valid");
    assert_eq!(a.tiles(), b.tiles());
    assert_eq!(a.kerbs(), b.kerbs());
    assert_eq!(a.kerb_red(), b.kerb_red());
    assert_eq!(a.start(), b.start());
}

#[wasm_bindgen_test]
fn geometry_is_laid_out_in_whole_quads() {
    let g = track_geometry(1.0).expect("seed 1 is valid");
    assert!(
        g.tile_count() > 100,
        "a CarRacing track has hundreds of tiles"
    );
    assert_eq!(g.tiles().len(), FLOATS_PER_QUAD * g.tile_count());
    assert_eq!(g.kerbs().len(), FLOATS_PER_QUAD * g.kerb_red().len());
    assert_eq!(g.start().len(), 3);
    assert!(g.length_m() > 0.0 && g.attempts() >= 1);
}

#[wasm_bindgen_test]
fn different_seeds_give_different_tracks() {
    let a = track_geometry(1.0).expect("valid");
    let b = track_geometry(2.0).expect("valid");
    assert_ne!(a.tiles(), b.tiles());
}

#[wasm_bindgen_test]
fn bad_seeds_are_errors_not_panics() {
    for bad in [-1.0, 0.5, f64::NAN, f64::INFINITY, 1e300] {
        let err = track_geometry(bad).expect_err("bad seed must be rejected");
        assert!(message(err).contains("seed must be a whole number"));
    }
}

/// The message of the error `result` must be.
fn rejection<T>(result: Result<T, wasm_bindgen::JsError>) -> String {
    match result {
        Ok(_) => panic!("expected an error"),
        Err(err) => message(err),
    }
}

fn env_with(options: &str) -> Result<WasmEnv, wasm_bindgen::JsError> {
    WasmEnv::new(js_sys::JSON::parse(options).expect("test options are JSON"))
}

#[wasm_bindgen_test]
fn env_state_is_readable_through_a_view_of_wasm_memory() {
    let mut env = WasmEnv::new(JsValue::UNDEFINED).expect("defaults are valid");
    env.reset(3.0).expect("seed 3 is valid");
    for _ in 0..25 {
        assert!(!env.step(&[0.0, 1.0, 0.0]).expect("valid action"));
    }
    let memory: js_sys::WebAssembly::Memory = wasm_bindgen::memory().unchecked_into();
    let view = js_sys::Float64Array::new_with_byte_offset_and_length(
        &memory.buffer(),
        env.state_ptr() as u32,
        env.state_len() as u32,
    );
    assert_eq!(view.to_vec(), env.state());
    assert_eq!(env.state_len(), CAR_STATE_LEN);
    assert_eq!(WasmEnv::car_state_fields().len(), CAR_STATE_LEN);
    assert!(env.state()[3] > 0.0, "speed after 0.5 s of gas");
}

#[wasm_bindgen_test]
fn env_rejects_bad_options_and_actions_with_messages() {
    assert!(rejection(env_with(r#"{"num_cars": 9}"#)).contains("at most"));
    assert!(rejection(env_with(r#"{"num_cars": "two"}"#)).contains("bad env options"));

    let mut env = env_with(r#"{"num_cars": 2}"#).expect("2 cars are fine");
    assert!(rejection(env.step(&[0.0, 1.0, 0.0])).contains("per car"));
    assert!(rejection(env.step(&[0.0, f32::NAN, 0.0, 0.0, 0.0, 0.0])).contains("gas is NaN"));
    assert!(rejection(env.reset(-3.0)).contains("seed must be a whole number"));
}
