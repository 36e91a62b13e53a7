//! JSON from the project's types: compact text byte for byte as `serde_json::to_string` writes
//! it, or a [`serde_json::Value`] as `serde_json::to_value` builds it, through one [`Writer`].
//!
//! The two differ in one thing the files depend on: text writes an `f32` as the shortest decimal
//! that reads back as that `f32` (`0.1`), a `Value` holds it widened to `f64`
//! (`0.10000000149011612`), as serde_json does.

use serde_json::{Map, Value};

/// A type written as JSON; `#[derive(ToJson)]` writes it for structs and enums.
pub trait ToJson {
    /// Writes the value.
    fn write(&self, w: &mut Writer);
}

/// A struct's fields without the braces around them: what a `#[json(flatten)]` field and an
/// internally tagged enum's variant write into the object around them.
pub trait ToJsonFields {
    /// Writes `"key":value` for each field.
    fn write_fields(&self, w: &mut Writer);
}

/// Compact JSON text of `value`.
pub fn to_string<T: ToJson + ?Sized>(value: &T) -> String {
    let mut w = Writer(Out::Text(String::new()));
    value.write(&mut w);
    match w.0 {
        Out::Text(text) => text,
        Out::Tree { .. } => unreachable!("a text writer"),
    }
}

/// `value` as a JSON value.
pub fn to_value<T: ToJson + ?Sized>(value: &T) -> Value {
    let mut w = Writer(Out::Tree {
        open: Vec::new(),
        done: None,
    });
    value.write(&mut w);
    match w.0 {
        Out::Tree { done, .. } => done.unwrap_or(Value::Null),
        Out::Text(_) => unreachable!("a tree writer"),
    }
}

/// Where a [`Writer`] puts what it is given.
enum Out {
    Text(String),
    Tree {
        /// The arrays and objects begun and not yet ended, innermost last; an object with the
        /// key its next value goes under.
        open: Vec<(Value, Option<String>)>,
        done: Option<Value>,
    },
}

/// Writes JSON, as text or as a [`Value`]: one value, an array's elements or an object's keys
/// and values in turn.
pub struct Writer(Out);

/// The characters serde_json escapes, and how: `u` for `\u00XX`.
fn escape(byte: u8) -> Option<u8> {
    Some(match byte {
        b'"' => b'"',
        b'\\' => b'\\',
        0x08 => b'b',
        0x0c => b'f',
        b'\n' => b'n',
        b'\r' => b'r',
        b'\t' => b't',
        0x00..=0x1f => b'u',
        _ => return None,
    })
}

fn quoted(text: &mut String, s: &str) {
    const HEX: &[u8; 16] = b"0123456789abcdef";
    text.push('"');
    let mut start = 0;
    for (i, &byte) in s.as_bytes().iter().enumerate() {
        let Some(e) = escape(byte) else { continue };
        text.push_str(&s[start..i]);
        text.push('\\');
        text.push(char::from(e));
        if e == b'u' {
            text.push_str("00");
            text.push(char::from(HEX[usize::from(byte >> 4)]));
            text.push(char::from(HEX[usize::from(byte & 0xf)]));
        }
        start = i + 1;
    }
    text.push_str(&s[start..]);
    text.push('"');
}

impl Writer {
    /// Text: the comma before a value or key that follows another in the same array or object.
    fn separate(text: &mut String) {
        if !matches!(text.as_bytes().last(), None | Some(b'[' | b'{' | b':')) {
            text.push(',');
        }
    }

    /// Text: `raw` as the next value; tree: `value`.
    fn put(&mut self, raw: &str, value: impl FnOnce() -> Value) {
        match &mut self.0 {
            Out::Text(text) => {
                Writer::separate(text);
                text.push_str(raw);
            }
            Out::Tree { open, done } => {
                let value = value();
                match open.last_mut() {
                    None => *done = Some(value),
                    Some((Value::Array(items), _)) => items.push(value),
                    Some((Value::Object(map), key)) => {
                        map.insert(key.take().unwrap_or_default(), value);
                    }
                    Some(_) => unreachable!("only arrays and objects are open"),
                }
            }
        }
    }

    /// `null`.
    pub fn null(&mut self) {
        self.put("null", || Value::Null);
    }

    /// `true` or `false`.
    pub fn bool(&mut self, b: bool) {
        self.put(if b { "true" } else { "false" }, || Value::Bool(b));
    }

    /// A whole number.
    pub fn u64(&mut self, n: u64) {
        self.put(itoa::Buffer::new().format(n), || n.into());
    }

    /// A whole number that may be negative.
    pub fn i64(&mut self, n: i64) {
        self.put(itoa::Buffer::new().format(n), || n.into());
    }

    /// An `f32`: in text its shortest decimal, in a value widened to `f64`; `null` if not finite.
    pub fn f32(&mut self, x: f32) {
        if x.is_finite() {
            self.put(zmij::Buffer::new().format_finite(x), || x.into());
        } else {
            self.null();
        }
    }

    /// An `f64`; `null` if not finite.
    pub fn f64(&mut self, x: f64) {
        if x.is_finite() {
            self.put(zmij::Buffer::new().format_finite(x), || x.into());
        } else {
            self.null();
        }
    }

    /// A string.
    pub fn str(&mut self, s: &str) {
        match &mut self.0 {
            Out::Text(text) => {
                Writer::separate(text);
                quoted(text, s);
            }
            Out::Tree { .. } => self.put("", || Value::String(s.into())),
        }
    }

    /// A JSON value as it is.
    pub fn value(&mut self, v: &Value) {
        match v {
            Value::Null => self.null(),
            Value::Bool(b) => self.bool(*b),
            Value::Number(n) => self.put(&n.to_string(), || Value::Number(n.clone())),
            Value::String(s) => self.str(s),
            Value::Array(items) => {
                self.begin_array();
                items.iter().for_each(|x| self.value(x));
                self.end_array();
            }
            Value::Object(map) => {
                self.begin_object();
                for (k, x) in map {
                    self.key(k);
                    self.value(x);
                }
                self.end_object();
            }
        }
    }

    fn begin(&mut self, bracket: char, empty: Value) {
        match &mut self.0 {
            Out::Text(text) => {
                Writer::separate(text);
                text.push(bracket);
            }
            Out::Tree { open, .. } => open.push((empty, None)),
        }
    }

    fn end(&mut self, bracket: char) {
        match &mut self.0 {
            Out::Text(text) => text.push(bracket),
            Out::Tree { open, .. } => {
                let (value, _) = open.pop().expect("an array or object begun");
                self.put("", || value);
            }
        }
    }

    /// `[`: the elements follow, then [`Writer::end_array`].
    pub fn begin_array(&mut self) {
        self.begin('[', Value::Array(Vec::new()));
    }

    /// `]`.
    pub fn end_array(&mut self) {
        self.end(']');
    }

    /// `{`: keys and their values follow, then [`Writer::end_object`].
    pub fn begin_object(&mut self) {
        self.begin('{', Value::Object(Map::new()));
    }

    /// `}`.
    pub fn end_object(&mut self) {
        self.end('}');
    }

    /// The key the next value goes under.
    pub fn key(&mut self, key: &str) {
        match &mut self.0 {
            Out::Text(text) => {
                Writer::separate(text);
                quoted(text, key);
                text.push(':');
            }
            Out::Tree { open, .. } => {
                if let Some((_, pending)) = open.last_mut() {
                    *pending = Some(key.into());
                }
            }
        }
    }
}

impl ToJson for bool {
    fn write(&self, w: &mut Writer) {
        w.bool(*self);
    }
}

macro_rules! whole {
    ($($t:ty => $how:ident as $wide:ty),*) => {$(
        impl ToJson for $t {
            fn write(&self, w: &mut Writer) {
                w.$how(*self as $wide);
            }
        }
    )*};
}
whole! { u8 => u64 as u64, u16 => u64 as u64, u32 => u64 as u64, u64 => u64 as u64,
usize => u64 as u64, i8 => i64 as i64, i16 => i64 as i64, i32 => i64 as i64, i64 => i64 as i64 }

impl ToJson for f32 {
    fn write(&self, w: &mut Writer) {
        w.f32(*self);
    }
}

impl ToJson for f64 {
    fn write(&self, w: &mut Writer) {
        w.f64(*self);
    }
}

impl ToJson for str {
    fn write(&self, w: &mut Writer) {
        w.str(self);
    }
}

impl ToJson for String {
    fn write(&self, w: &mut Writer) {
        w.str(self);
    }
}

impl ToJson for Value {
    fn write(&self, w: &mut Writer) {
        w.value(self);
    }
}

impl<T: ToJson + ?Sized> ToJson for &T {
    fn write(&self, w: &mut Writer) {
        (**self).write(w);
    }
}

impl<T: ToJson + ?Sized> ToJson for Box<T> {
    fn write(&self, w: &mut Writer) {
        (**self).write(w);
    }
}

impl<T: ToJsonFields + ?Sized> ToJsonFields for Box<T> {
    fn write_fields(&self, w: &mut Writer) {
        (**self).write_fields(w);
    }
}

impl<T: ToJsonFields + ?Sized> ToJsonFields for &T {
    fn write_fields(&self, w: &mut Writer) {
        (**self).write_fields(w);
    }
}

impl<T: ToJson> ToJson for Option<T> {
    fn write(&self, w: &mut Writer) {
        match self {
            Some(v) => v.write(w),
            None => w.null(),
        }
    }
}

impl<T: ToJson> ToJson for [T] {
    fn write(&self, w: &mut Writer) {
        w.begin_array();
        self.iter().for_each(|x| x.write(w));
        w.end_array();
    }
}

impl<T: ToJson, const N: usize> ToJson for [T; N] {
    fn write(&self, w: &mut Writer) {
        self.as_slice().write(w);
    }
}

impl<T: ToJson> ToJson for Vec<T> {
    fn write(&self, w: &mut Writer) {
        self.as_slice().write(w);
    }
}

impl<V: ToJson> ToJson for std::collections::BTreeMap<String, V> {
    fn write(&self, w: &mut Writer) {
        w.begin_object();
        for (key, value) in self {
            w.key(key);
            value.write(w);
        }
        w.end_object();
    }
}

impl<A: ToJson, B: ToJson> ToJson for (A, B) {
    fn write(&self, w: &mut Writer) {
        w.begin_array();
        self.0.write(w);
        self.1.write(w);
        w.end_array();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn text_and_values_are_serde_jsons() {
        let v = json!({"b": [1, -2, 0.5, 1e300, "q\"\\\n\u{1}\u{7f}é", null, true], "a": {}});
        assert_eq!(to_string(&v), serde_json::to_string(&v).unwrap());
        assert_eq!(to_value(&v), v);
        let floats = [0.1f32, 1e-10, 3.4e38, f32::NAN, -0.0];
        assert_eq!(
            to_string(&floats[..]),
            serde_json::to_string(&floats).unwrap()
        );
        assert_eq!(to_value(&floats[..]), serde_json::to_value(floats).unwrap());
        let doubles = [0.1f64, 1e-300, f64::INFINITY, 123456789.0];
        assert_eq!(
            to_string(&doubles[..]),
            serde_json::to_string(&doubles).unwrap()
        );
    }
}
