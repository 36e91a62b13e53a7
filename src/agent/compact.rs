//! The compact agent file (docs/formats.md): an agent file whose f32 values are base64 text of
//! their little-endian bytes, about half the size of the decimal numbers and read back bit for
//! bit, optionally holding the actor only (what watching, racing and evaluating need).
//!
//! Both directions work on the parsed JSON value, so the typed reader of
//! [`crate::agent::file`] reads a compact file exactly as it reads any other: [`expand`] turns
//! one back into the plain layout before anything is typed.

use serde_json::{Map, Value};

/// Identifies compact agent files.
pub const COMPACT_FORMAT: &str = "ensemble-racer-agent-compact";
/// The compact layout this build reads and writes.
pub const COMPACT_VERSION: u64 = 1;

/// The keys, inside `weights`, whose arrays are f32 values: a dense layer's `weights` and
/// `bias`, a convolution's `kernel` and `bias`, an ensemble's `logits`.
const F32_KEYS: [&str; 4] = ["weights", "bias", "kernel", "logits"];
/// The nets an actor-only file leaves out: every critic, and every target copy.
const LEFT_OUT: [&str; 5] = [
    "target",
    "critic",
    "critics",
    "actor_target",
    "critic_target",
];

/// What a compact file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parts {
    /// Every net, as a plain agent file does.
    All,
    /// The actor's learned nets only: enough to drive, not to train on.
    Actor,
}

impl Parts {
    fn name(self) -> &'static str {
        match self {
            Parts::All => "all",
            Parts::Actor => "actor",
        }
    }
}

/// A plain agent file (as a JSON value, `format` and `version` those of [`super::file`]) in the
/// compact layout holding `parts`.
pub fn compact(mut agent: Value, parts: Parts) -> Result<Value, String> {
    let Value::Object(top) = &mut agent else {
        return Err("an agent file is a JSON object".into());
    };
    top.insert("format".into(), COMPACT_FORMAT.into());
    top.insert("version".into(), COMPACT_VERSION.into());
    top.insert("parts".into(), parts.name().into());
    let weights = top
        .get_mut("weights")
        .ok_or("the agent file has no weights")?;
    if parts == Parts::Actor {
        leave_out(weights);
    }
    encode(weights)?;
    Ok(agent)
}

fn leave_out(v: &mut Value) {
    match v {
        Value::Object(m) => {
            m.retain(|k, _| !LEFT_OUT.contains(&k.as_str()));
            m.values_mut().for_each(leave_out);
        }
        Value::Array(items) => items.iter_mut().for_each(leave_out),
        _ => {}
    }
}

fn encode(v: &mut Value) -> Result<(), String> {
    match v {
        Value::Object(m) => {
            for (key, item) in m.iter_mut() {
                match item {
                    Value::Array(numbers) if F32_KEYS.contains(&key.as_str()) => {
                        let mut bytes = Vec::with_capacity(4 * numbers.len());
                        for n in numbers.iter() {
                            let x = n.as_f64().ok_or_else(|| format!("'{key}' holds {n}"))?;
                            bytes.extend_from_slice(&(x as f32).to_le_bytes());
                        }
                        *item = Value::String(base64(&bytes));
                    }
                    other => encode(other)?,
                }
            }
        }
        Value::Array(items) => {
            for item in items {
                encode(item)?;
            }
        }
        _ => {}
    }
    Ok(())
}

/// A compact file (a JSON value whose `format` is [`COMPACT_FORMAT`]) back in the plain layout,
/// the f32 text decoded; says which parts it holds. Refuses another version, unknown parts and
/// f32 text that is not base64 of whole, finite values, naming the field.
pub fn expand(value: &mut Value, plain_format: &str, plain_version: u64) -> Result<Parts, String> {
    let Value::Object(top) = value else {
        return Err("an agent file is a JSON object".into());
    };
    match top.get("version").and_then(Value::as_u64) {
        Some(COMPACT_VERSION) => {}
        _ => {
            return Err(format!(
                "compact agent file version {} is not supported (this build reads version \
                 {COMPACT_VERSION})",
                crate::text::excerpt(
                    &top.get("version")
                        .map_or("missing".into(), Value::to_string)
                )
            ))
        }
    }
    let parts = match top.remove("parts") {
        Some(Value::String(p)) if p == "all" => Parts::All,
        Some(Value::String(p)) if p == "actor" => Parts::Actor,
        other => {
            return Err(format!(
                "parts must be \"all\" or \"actor\", got {}",
                crate::text::excerpt(&other.map_or("nothing".into(), |p| p.to_string()))
            ))
        }
    };
    top.insert("format".into(), plain_format.into());
    top.insert("version".into(), plain_version.into());
    if let Some(weights) = top.get_mut("weights") {
        decode(weights, "weights")?;
    }
    Ok(parts)
}

fn decode(v: &mut Value, path: &str) -> Result<(), String> {
    match v {
        Value::Object(m) => {
            for (key, item) in m.iter_mut() {
                let here = format!("{path}.{key}");
                if !F32_KEYS.contains(&key.as_str()) {
                    decode(item, &here)?;
                    continue;
                }
                match item {
                    Value::String(text) => *item = Value::Array(f32_values(text, &here)?),
                    Value::Array(_) => {
                        return Err(format!(
                            "{here}: a compact file holds f32 values as base64 text, not an array"
                        ))
                    }
                    other => decode(other, &here)?,
                }
            }
        }
        Value::Array(items) => {
            for (i, item) in items.iter_mut().enumerate() {
                decode(item, &format!("{path}[{i}]"))?;
            }
        }
        _ => {}
    }
    Ok(())
}

fn f32_values(text: &str, path: &str) -> Result<Vec<Value>, String> {
    let bytes = unbase64(text).ok_or_else(|| format!("{path}: not base64 text"))?;
    if !bytes.len().is_multiple_of(4) {
        return Err(format!(
            "{path}: {} bytes is not a whole number of f32 values",
            bytes.len()
        ));
    }
    bytes
        .chunks_exact(4)
        .map(|b| {
            let x = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            if x.is_finite() {
                Ok(Value::from(f64::from(x)))
            } else {
                Err(format!("{path}: holds NaN or infinite values"))
            }
        })
        .collect()
}

/// Fills in the nets an actor-only file leaves out with those of `fresh` (a freshly initialised
/// learner's weights of the same shape): only the keys [`LEFT_OUT`] names, never an actor.
pub fn fill_left_out(have: &mut Value, fresh: &Value) {
    match (have, fresh) {
        (Value::Object(h), Value::Object(f)) => fill_object(h, f),
        (Value::Array(h), Value::Array(f)) => {
            for (a, b) in h.iter_mut().zip(f) {
                fill_left_out(a, b);
            }
        }
        _ => {}
    }
}

fn fill_object(have: &mut Map<String, Value>, fresh: &Map<String, Value>) {
    for (key, value) in fresh {
        match have.get_mut(key) {
            Some(mine) => fill_left_out(mine, value),
            None if LEFT_OUT.contains(&key.as_str()) => {
                have.insert(key.clone(), value.clone());
            }
            None => {}
        }
    }
}

const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 with padding.
fn base64(bytes: &[u8]) -> String {
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * i)) as usize & 63] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The bytes of standard, padded base64 text; `None` for anything else (a wrong length, a
/// character outside the alphabet, padding before the end, bits set past the last byte).
fn unbase64(text: &str) -> Option<Vec<u8>> {
    let text = text.as_bytes();
    if !text.len().is_multiple_of(4) {
        return None;
    }
    let value = |c: u8| ALPHABET.iter().position(|&a| a == c).map(|p| p as u32);
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let quads = text.len() / 4;
    for (q, quad) in text.chunks_exact(4).enumerate() {
        let pad = quad.iter().rev().take_while(|&&c| c == b'=').count();
        if pad > 2 || (pad > 0 && q + 1 != quads) {
            return None;
        }
        let mut n = 0u32;
        for &c in &quad[..4 - pad] {
            n = (n << 6) | value(c)?;
        }
        n <<= 6 * pad as u32;
        let got = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        let keep = 3 - pad;
        if got[keep..].iter().any(|&b| b != 0) {
            return None;
        }
        out.extend_from_slice(&got[..keep]);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_every_length_and_refuses_what_is_not_base64() {
        for len in 0..20 {
            let bytes: Vec<u8> = (0..len).map(|i| (i * 37 + 11) as u8).collect();
            assert_eq!(
                unbase64(&base64(&bytes)).as_deref(),
                Some(&bytes[..]),
                "{len}"
            );
        }
        assert_eq!(base64(b"Man"), "TWFu");
        assert_eq!(base64(b"Ma"), "TWE=");
        assert_eq!(base64(b"M"), "TQ==");
        for bad in ["TWF", "TW=u", "TQ==TQ==", "T===", "TR==", "TW-u", "TWFu\n"] {
            assert_eq!(unbase64(bad), None, "{bad}");
        }
    }
}
