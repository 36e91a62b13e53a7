//! The wasm-bindgen facade, run as wasm on node (`wasm-pack test --node -- --test wasm_node`).
//! Not `run_in_browser`: node is enough for everything that does not draw, and is fast.
#![cfg(target_arch = "wasm32")]

use ensemble_racer::web::{track_geometry, FLOATS_PER_QUAD};
use wasm_bindgen::JsValue;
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
