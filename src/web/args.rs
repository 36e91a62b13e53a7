//! Arguments of the facade's methods, read from `JsValue`s without running any JavaScript of
//! the caller's while `self` is borrowed.
//!
//! wasm-bindgen converts an `f64`, `u32`, `usize` or `bool` parameter with JavaScript's own
//! coercion, which calls a `valueOf` the caller supplied, and it does so after reading the
//! object's pointer: a `valueOf` that frees the object would leave the method running on freed
//! memory. The methods therefore take `JsValue` and read it here: a number must already be a
//! number, a flag a boolean, text a string (checks of `typeof`, which run no user code), and an
//! array's length and entries are read through `Reflect.get`, whose exceptions come back as
//! `Err` instead of unwinding through Rust while the object is borrowed.

use wasm_bindgen::prelude::*;

use super::{count_from_js, seed_from_js, BadInput};

/// What `value` is, for a message: its `typeof`, or "null".
fn kind(value: &JsValue) -> String {
    if value.is_null() {
        "null".into()
    } else {
        value.js_typeof().as_string().unwrap_or_default()
    }
}

/// A JavaScript number as it is (no coercion: strings, objects and `valueOf` are refused).
pub(crate) fn number_arg(value: &JsValue, what: &str) -> Result<f64, BadInput> {
    value
        .as_f64()
        .ok_or_else(|| BadInput(format!("{what} must be a number, got {}", kind(value))))
}

/// A whole number from `min` to `max`, given as a JavaScript number.
pub(crate) fn count_arg(value: &JsValue, what: &str, min: u32, max: u32) -> Result<u32, BadInput> {
    count_from_js(number_arg(value, what)?, what, min, max)
}

/// A track or episode seed (0 ..= 2^53 - 1), given as a JavaScript number.
pub(crate) fn seed_arg(value: &JsValue) -> Result<u64, BadInput> {
    seed_from_js(number_arg(value, "seed")?)
}

/// A car's index in a race: a whole number below `max_cars`.
pub(crate) fn car_arg(value: &JsValue, max_cars: usize) -> Result<usize, BadInput> {
    let last = u32::try_from(max_cars.saturating_sub(1)).unwrap_or(u32::MAX);
    count_arg(value, "car", 0, last).map(|c| c as usize)
}

/// `true` or `false` (nothing else: `undefined`, 0 and "" are refused, not read as false).
pub(crate) fn flag_arg(value: &JsValue, what: &str) -> Result<bool, BadInput> {
    value
        .as_bool()
        .ok_or_else(|| BadInput(format!("{what} must be true or false, got {}", kind(value))))
}

/// Exactly `len` numbers from an array or typed array. The length is checked before any entry
/// is read, so no size the caller names is ever allocated; a getter or proxy that throws is
/// refused with a message (the value it threw is not read: reading it could run more code).
pub(crate) fn numbers_arg(value: &JsValue, what: &str, len: usize) -> Result<Vec<f64>, BadInput> {
    let shape = || format!("{what} must be an array of {len} numbers");
    if !value.is_object() {
        return Err(BadInput(format!("{}, got {}", shape(), kind(value))));
    }
    let threw = || BadInput(format!("{what}: reading it threw"));
    let length = js_sys::Reflect::get(value, &JsValue::from_str("length")).map_err(|_| threw())?;
    match length.as_f64() {
        Some(n) if n == len as f64 => {}
        Some(n) => return Err(BadInput(format!("{}, got length {n}", shape()))),
        None => return Err(BadInput(format!("{}, got one without a length", shape()))),
    }
    (0..len as u32)
        .map(|i| {
            let entry = js_sys::Reflect::get_u32(value, i).map_err(|_| threw())?;
            entry.as_f64().ok_or_else(|| {
                BadInput(format!(
                    "{what}[{i}] must be a number, got {}",
                    kind(&entry)
                ))
            })
        })
        .collect()
}

/// Text from JavaScript (a method name, JSON): a string of at most
/// [`crate::config::json::MAX_JSON_BYTES`]. The string's length is checked before it is copied
/// into wasm memory, so a huge one costs no allocation.
pub(crate) fn text_arg(value: &JsValue, what: &str) -> Result<String, BadInput> {
    let max = crate::config::json::MAX_JSON_BYTES;
    let Some(js) = value.dyn_ref::<js_sys::JsString>() else {
        return Err(BadInput(format!(
            "{what} must be a string (JSON text), got {}",
            kind(value)
        )));
    };
    // UTF-8 takes at least one byte per UTF-16 unit: a longer string is too long in bytes too.
    let units = js.length() as usize;
    let too_long = |bytes: String| {
        BadInput(format!(
            "{what}: {bytes} bytes is longer than the {max} this reads"
        ))
    };
    if units > max {
        return Err(too_long(format!("at least {units}")));
    }
    match value.as_string() {
        Some(text) if text.len() <= max => Ok(text),
        Some(text) => Err(too_long(text.len().to_string())),
        None => Err(too_long(format!("at least {units}"))),
    }
}
