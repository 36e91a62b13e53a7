//! Typed values from a parsed JSON value, with the path of the field a failure is in
//! (`policy.net.actor_hidden[0]: invalid type: …`).
//!
//! [`FromJson::read`] takes an [`At`]: the value and the way from the root to it (one link per
//! key or index, on the stack), written out as a path only when something fails there. Paths read
//! as `stages.speed_cap`, `[0].gym_score` and `.` for the value itself. The messages are serde's
//! (`invalid type: string "5", expected u32`), made by its `de::Error` constructors, and a struct
//! reads its keys in the object's order, as serde's derived readers did: the first failure in
//! that order is the one reported.

use std::fmt;

use serde::de::{Error as _, Expected, Unexpected};
use serde_json::Value;

/// A failure: where (the field's path) and what (serde's message).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadError {
    /// The path of the innermost value whose reading failed; `.` for the value itself.
    pub path: String,
    /// What went wrong there.
    pub message: String,
}

/// A type read from JSON; `#[derive(FromJson)]` writes it for structs and enums.
pub trait FromJson: Sized {
    /// Reads the value at `at`.
    fn read(at: At<'_>) -> Result<Self, ReadError>;

    /// The value of a struct field the object leaves out, if it may be left out (`None` for an
    /// `Option`, as serde reads a missing optional field).
    fn missing() -> Option<Self> {
        None
    }
}

/// Reads a `T` from `value`.
pub fn from_value<T: FromJson>(value: &Value) -> Result<T, ReadError> {
    T::read(At {
        value,
        chain: &Chain::Root,
        skip: None,
    })
}

/// serde's message, as the error type its `de::Error` constructors build.
#[derive(Debug)]
struct Message(String);

impl fmt::Display for Message {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Message {}

impl serde::de::Error for Message {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Message(msg.to_string())
    }
}

/// The way from the root to a value: one link per object key or array index.
enum Chain<'a> {
    Root,
    Key(&'a Chain<'a>, &'a str),
    Index(&'a Chain<'a>, usize),
}

impl Chain<'_> {
    fn path(&self) -> String {
        let mut links = Vec::new();
        let mut at = self;
        loop {
            match at {
                Chain::Root => break,
                Chain::Key(parent, key) => {
                    links.push((true, (*key).to_string()));
                    at = parent;
                }
                Chain::Index(parent, i) => {
                    links.push((false, format!("[{i}]")));
                    at = parent;
                }
            }
        }
        if links.is_empty() {
            return ".".into();
        }
        let mut out = String::new();
        for (is_key, link) in links.iter().rev() {
            if *is_key && !out.is_empty() {
                out.push('.');
            }
            out.push_str(link);
        }
        out
    }
}

fn unexpected(v: &Value) -> Unexpected<'_> {
    match v {
        Value::Null => Unexpected::Unit,
        Value::Bool(b) => Unexpected::Bool(*b),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => Unexpected::Unsigned(u),
            (None, Some(i)) => Unexpected::Signed(i),
            _ => Unexpected::Float(n.as_f64().unwrap_or(f64::NAN)),
        },
        Value::String(s) => Unexpected::Str(s),
        Value::Array(_) => Unexpected::Seq,
        Value::Object(_) => Unexpected::Map,
    }
}

/// A value being read and where it is.
#[derive(Clone, Copy)]
pub struct At<'a> {
    value: &'a Value,
    chain: &'a Chain<'a>,
    /// A key of this object that is none of its fields: the tag of an internally tagged enum,
    /// read before the variant's value.
    skip: Option<&'a str>,
}

/// A number as JSON holds it: whole and not negative, negative, or neither.
enum Number {
    Unsigned(u64),
    Signed(i64),
    Float(f64),
}

impl<'a> At<'a> {
    /// The value itself.
    pub fn value(&self) -> &'a Value {
        self.value
    }

    /// Reads a `T` here.
    pub fn read<T: FromJson>(self) -> Result<T, ReadError> {
        T::read(self)
    }

    /// A failure here.
    #[inline(never)]
    pub fn fail(&self, message: String) -> ReadError {
        ReadError {
            path: self.chain.path(),
            message,
        }
    }

    /// serde's "invalid type: …, expected …" for this value.
    #[inline(never)]
    pub fn invalid_type(&self, expected: &dyn Expected) -> ReadError {
        self.fail(Message::invalid_type(unexpected(self.value), expected).0)
    }

    #[inline(never)]
    fn invalid_value(&self, got: Unexpected, expected: &dyn Expected) -> ReadError {
        self.fail(Message::invalid_value(got, expected).0)
    }

    #[inline(never)]
    fn number(&self, expected: &dyn Expected) -> Result<Number, ReadError> {
        match self.value {
            Value::Number(n) => Ok(match (n.as_u64(), n.as_i64()) {
                (Some(u), _) => Number::Unsigned(u),
                (None, Some(i)) => Number::Signed(i),
                _ => Number::Float(n.as_f64().unwrap_or(f64::NAN)),
            }),
            _ => Err(self.invalid_type(expected)),
        }
    }

    /// A whole number from 0 to `max` (serde's reading of the unsigned integers).
    #[inline(never)]
    fn unsigned(&self, max: u64, expected: &str) -> Result<u64, ReadError> {
        match self.number(&expected)? {
            Number::Unsigned(u) if u <= max => Ok(u),
            Number::Unsigned(u) => Err(self.invalid_value(Unexpected::Unsigned(u), &expected)),
            Number::Signed(i) => Err(self.invalid_value(Unexpected::Signed(i), &expected)),
            Number::Float(f) => {
                Err(self.fail(Message::invalid_type(Unexpected::Float(f), &expected).0))
            }
        }
    }

    /// A whole number from `min` to `max` (serde's reading of the signed integers).
    #[inline(never)]
    fn signed(&self, min: i64, max: i64, expected: &str) -> Result<i64, ReadError> {
        match self.number(&expected)? {
            Number::Unsigned(u) if u <= max as u64 => Ok(u as i64),
            Number::Unsigned(u) => Err(self.invalid_value(Unexpected::Unsigned(u), &expected)),
            Number::Signed(i) if i >= min && i <= max => Ok(i),
            Number::Signed(i) => Err(self.invalid_value(Unexpected::Signed(i), &expected)),
            Number::Float(f) => {
                Err(self.fail(Message::invalid_type(Unexpected::Float(f), &expected).0))
            }
        }
    }

    /// serde's "missing field `x`" for a struct field the object leaves out that must be given.
    #[inline(never)]
    pub fn missing<T: FromJson>(&self, field: &'static str) -> Result<T, ReadError> {
        T::missing().ok_or_else(|| self.fail(Message::missing_field(field).0))
    }

    /// The fields of a struct (`expected` is "struct Name"): `field(i, at)` reads the value of
    /// `fields[i]`, in the object's order; a key that is no field is refused with serde's
    /// "unknown field" when `deny_unknown` and skipped otherwise.
    pub fn object(
        self,
        expected: &str,
        fields: &'static [&'static str],
        deny_unknown: bool,
        field: &mut dyn FnMut(usize, At<'_>) -> Result<(), ReadError>,
    ) -> Result<(), ReadError> {
        let Value::Object(map) = self.value else {
            return Err(self.invalid_type(&expected));
        };
        for (key, value) in map {
            if Some(key.as_str()) == self.skip {
                continue;
            }
            let here = Chain::Key(self.chain, key);
            let at = At {
                value,
                chain: &here,
                skip: None,
            };
            match fields.iter().position(|f| f == key) {
                Some(i) => field(i, at)?,
                None if deny_unknown => {
                    return Err(at.fail(Message::unknown_field(key, fields).0));
                }
                None => {}
            }
        }
        Ok(())
    }

    /// The elements of an array (`expected` says what was wanted instead of another kind), each
    /// read by `element(i, at)`.
    fn array(
        self,
        expected: &dyn Expected,
        element: &mut dyn FnMut(usize, At<'_>) -> Result<(), ReadError>,
    ) -> Result<usize, ReadError> {
        let Value::Array(items) = self.value else {
            return Err(self.invalid_type(expected));
        };
        for (i, value) in items.iter().enumerate() {
            let here = Chain::Index(self.chain, i);
            element(
                i,
                At {
                    value,
                    chain: &here,
                    skip: None,
                },
            )?;
        }
        Ok(items.len())
    }

    /// Which of an enum's unit variants this is: its index in `variants` (every spelling, as
    /// serde lists them). A name, or serde's other form, a map of the name to `null`.
    pub fn unit_variant(self, variants: &'static [&'static str]) -> Result<usize, ReadError> {
        let (name, content) = match self.value {
            Value::String(s) => (s.as_str(), None),
            Value::Object(map) => {
                let mut entries = map.iter();
                match (entries.next(), entries.next()) {
                    (Some((k, v)), None) => (k.as_str(), Some(v)),
                    _ => return Err(self.invalid_value(Unexpected::Map, &"map with a single key")),
                }
            }
            _ => return Err(self.invalid_type(&"string or map")),
        };
        let Some(i) = variants.iter().position(|v| *v == name) else {
            return Err(self.fail(Message::unknown_variant(name, variants).0));
        };
        if let Some(value) = content {
            let here = Chain::Key(self.chain, name);
            let at = At {
                value,
                chain: &here,
                skip: None,
            };
            if !value.is_null() {
                return Err(at.invalid_type(&"unit"));
            }
        }
        Ok(i)
    }

    /// An internally tagged enum (`expected` is "internally tagged enum Name"): the index in
    /// `variants` of the name under `tag`, and the object to read the variant's value from,
    /// `tag` left out ([`At::tagged_value`]).
    pub fn tagged(
        self,
        expected: &str,
        tag: &'static str,
        variants: &'static [&'static str],
    ) -> Result<(usize, At<'a>), ReadError> {
        let Value::Object(map) = self.value else {
            return Err(self.invalid_type(&expected));
        };
        let Some((key, name)) = map.get_key_value(tag) else {
            return Err(self.fail(Message::missing_field(tag).0));
        };
        let here = Chain::Key(self.chain, key);
        let at = At {
            value: name,
            chain: &here,
            skip: None,
        };
        let Value::String(name) = name else {
            return Err(at.invalid_type(&"variant identifier"));
        };
        let Some(i) = variants.iter().position(|v| v == name) else {
            return Err(at.fail(Message::unknown_variant(name, variants).0));
        };
        Ok((
            i,
            At {
                skip: Some(tag),
                ..self
            },
        ))
    }

    /// The value of an internally tagged enum's variant, read from `content` ([`At::tagged`]).
    /// A failure inside it names the enum's own path, as serde's reading did (it read the
    /// variant's value from a buffered copy, which knows no paths).
    pub fn tagged_value<T: FromJson>(&self, content: At<'_>) -> Result<T, ReadError> {
        T::read(content).map_err(|e| ReadError {
            path: self.chain.path(),
            message: e.message,
        })
    }
}

impl FromJson for bool {
    #[inline(never)]
    fn read(at: At<'_>) -> Result<Self, ReadError> {
        match at.value {
            Value::Bool(b) => Ok(*b),
            _ => Err(at.invalid_type(&"a boolean")),
        }
    }
}

macro_rules! unsigned {
    ($($t:ty)*) => {$(
        impl FromJson for $t {
            #[inline(never)]
            fn read(at: At<'_>) -> Result<Self, ReadError> {
                at.unsigned(<$t>::MAX as u64, stringify!($t)).map(|u| u as $t)
            }
        }
    )*};
}
unsigned! { u8 u16 u32 u64 usize }

macro_rules! signed {
    ($($t:ty)*) => {$(
        impl FromJson for $t {
            #[inline(never)]
            fn read(at: At<'_>) -> Result<Self, ReadError> {
                at.signed(<$t>::MIN as i64, <$t>::MAX as i64, stringify!($t)).map(|i| i as $t)
            }
        }
    )*};
}
signed! { i8 i16 i32 i64 }

// serde converts each kind of number to the float directly (`u64 as f32`, not through f64).
impl FromJson for f32 {
    #[inline(never)]
    fn read(at: At<'_>) -> Result<Self, ReadError> {
        Ok(match at.number(&"f32")? {
            Number::Unsigned(u) => u as f32,
            Number::Signed(i) => i as f32,
            Number::Float(f) => f as f32,
        })
    }
}

impl FromJson for f64 {
    #[inline(never)]
    fn read(at: At<'_>) -> Result<Self, ReadError> {
        Ok(match at.number(&"f64")? {
            Number::Unsigned(u) => u as f64,
            Number::Signed(i) => i as f64,
            Number::Float(f) => f,
        })
    }
}

impl FromJson for String {
    #[inline(never)]
    fn read(at: At<'_>) -> Result<Self, ReadError> {
        match at.value {
            Value::String(s) => Ok(s.clone()),
            _ => Err(at.invalid_type(&"a string")),
        }
    }
}

impl FromJson for Value {
    fn read(at: At<'_>) -> Result<Self, ReadError> {
        Ok(at.value.clone())
    }
}

impl<T: FromJson> FromJson for Option<T> {
    fn read(at: At<'_>) -> Result<Self, ReadError> {
        match at.value {
            Value::Null => Ok(None),
            _ => T::read(at).map(Some),
        }
    }

    fn missing() -> Option<Self> {
        Some(None)
    }
}

impl<T: FromJson> FromJson for Box<T> {
    fn read(at: At<'_>) -> Result<Self, ReadError> {
        T::read(at).map(Box::new)
    }
}

impl<T: FromJson> FromJson for Vec<T> {
    fn read(at: At<'_>) -> Result<Self, ReadError> {
        let mut out = Vec::with_capacity(match at.value {
            Value::Array(items) => items.len(),
            _ => 0,
        });
        at.array(&"a sequence", &mut |_, element| {
            out.push(element.read()?);
            Ok(())
        })?;
        Ok(out)
    }
}

impl<V: FromJson> FromJson for std::collections::BTreeMap<String, V> {
    fn read(at: At<'_>) -> Result<Self, ReadError> {
        let Value::Object(map) = at.value else {
            return Err(at.invalid_type(&"a map"));
        };
        map.iter()
            .map(|(key, value)| {
                let here = Chain::Key(at.chain, key);
                let at = At {
                    value,
                    chain: &here,
                    skip: None,
                };
                Ok((key.clone(), at.read()?))
            })
            .collect()
    }
}

impl<A: FromJson, B: FromJson> FromJson for (A, B) {
    fn read(at: At<'_>) -> Result<Self, ReadError> {
        let expected = "a tuple of size 2";
        let (mut a, mut b) = (None, None);
        let len = at.array(&expected, &mut |i, element| {
            match i {
                0 => a = Some(element.read()?),
                1 => b = Some(element.read()?),
                _ => {}
            }
            Ok(())
        })?;
        match (a, b) {
            (Some(a), Some(b)) if len == 2 => Ok((a, b)),
            (Some(_), Some(_)) => {
                Err(at.fail(Message::invalid_length(len, &"fewer elements in array").0))
            }
            _ => Err(at.fail(Message::invalid_length(len, &expected).0)),
        }
    }
}

/// serde's "an array of length N".
struct ArrayOf(usize);

impl Expected for ArrayOf {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        if self.0 == 0 {
            f.write_str("an empty array")
        } else {
            write!(f, "an array of length {}", self.0)
        }
    }
}

impl<T: FromJson, const N: usize> FromJson for [T; N] {
    fn read(at: At<'_>) -> Result<Self, ReadError> {
        let mut items = Vec::with_capacity(N);
        let len = at.array(&ArrayOf(N), &mut |i, element| {
            if i < N {
                items.push(element.read()?);
            }
            Ok(())
        })?;
        if len < N {
            return Err(at.fail(Message::invalid_length(len, &ArrayOf(N)).0));
        }
        if len > N {
            return Err(at.fail(Message::invalid_length(len, &"fewer elements in array").0));
        }
        Ok(items
            .try_into()
            .unwrap_or_else(|_| unreachable!("N elements read")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::json::FromJson;
    use serde_json::json;

    #[derive(Debug, FromJson, PartialEq)]
    #[json(deny_unknown_fields)]
    struct Inner {
        n: u32,
        x: Option<f32>,
    }

    #[derive(Debug, FromJson, PartialEq)]
    #[json(rename_all = "lowercase")]
    enum Kind {
        Plain,
        #[json(alias = "Loud")]
        Quiet,
    }

    #[derive(Debug, FromJson, PartialEq)]
    #[json(deny_unknown_fields)]
    struct Outer {
        list: Vec<Inner>,
        kind: Kind,
        pair: [u8; 2],
    }

    fn fails(v: Value) -> (String, String) {
        let e = from_value::<Outer>(&v).unwrap_err();
        (e.path, e.message)
    }

    #[test]
    fn a_good_value_reads_as_serde_json_reads_it() {
        let v = json!({"list": [{"n": 1, "x": 0.1}, {"n": 2, "x": null}, {"n": 3}],
            "kind": {"Loud": null}, "pair": [1, 2]});
        let ours: Outer = from_value(&v).unwrap();
        assert_eq!(ours.list[0].x.unwrap().to_bits(), 0.1f32.to_bits());
        assert_eq!(ours.list[2].x, None);
        assert_eq!(ours.kind, Kind::Quiet);
    }

    #[test]
    fn a_failure_names_the_innermost_field_with_serdes_message() {
        let list = |inner: Value| json!({"list": [{"n": 1, "x": 2}, inner], "kind": "plain", "pair": [1, 2]});
        let with = |key: &str, value: Value| {
            let mut v = json!({"list": [], "kind": "plain", "pair": [1, 2]});
            v[key] = value;
            v
        };
        for (v, path, message) in [
            (
                list(json!({"n": "5", "x": 1})),
                "list[1].n",
                "invalid type: string \"5\", expected u32",
            ),
            (
                list(json!({"n": -1, "x": 1})),
                "list[1].n",
                "invalid value: integer `-1`, expected u32",
            ),
            (
                list(json!({"n": 0.5})),
                "list[1].n",
                "invalid type: floating point `0.5`, expected u32",
            ),
            (
                list(json!({"n": 1, "y": 1})),
                "list[1].y",
                "unknown field `y`, expected `n` or `x`",
            ),
            (list(json!({"x": 1})), "list[1]", "missing field `n`"),
            (
                list(json!(7)),
                "list[1]",
                "invalid type: integer `7`, expected struct Inner",
            ),
            (
                with("kind", json!("loud")),
                "kind",
                "unknown variant `loud`, expected one of `plain`, `Loud`, `quiet`",
            ),
            (
                with("kind", json!({"quiet": 1})),
                "kind.quiet",
                "invalid type: integer `1`, expected unit",
            ),
            (
                with("kind", json!({"a": 1, "b": 2})),
                "kind",
                "invalid value: map, expected map with a single key",
            ),
            (
                with("kind", json!(5)),
                "kind",
                "invalid type: integer `5`, expected string or map",
            ),
            (
                with("pair", json!([1])),
                "pair",
                "invalid length 1, expected an array of length 2",
            ),
            (
                with("pair", json!([1, 2, 3])),
                "pair",
                "invalid length 3, expected fewer elements in array",
            ),
            (
                with("pair", json!([1, 256])),
                "pair[1]",
                "invalid value: integer `256`, expected u8",
            ),
            (
                json!("x"),
                ".",
                "invalid type: string \"x\", expected struct Outer",
            ),
        ] {
            assert_eq!(
                fails(v.clone()),
                (path.to_string(), message.to_string()),
                "{v}"
            );
        }
    }
}
