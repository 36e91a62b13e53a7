//! The env's determinism pin, run as wasm on node
//! (`make test-wasm-node`): the scripted rollout must hash to the same
//! golden value as natively, which holds because all physics trig goes through `libm`.
#![cfg(target_arch = "wasm32")]

use ensemble_racer::env::{rollout_hash, ROLLOUT_HASH_GOLDEN};
use wasm_bindgen_test::wasm_bindgen_test;

#[wasm_bindgen_test]
fn the_rollout_hash_matches_native() {
    assert_eq!(rollout_hash(7, 5000), ROLLOUT_HASH_GOLDEN);
}
