//! Typed values from a parsed JSON value, with the path of the field a failure is in
//! (`policy.net.actor_hidden[0]: invalid type: …`).
//!
//! One deserializer over `&Value`, generic over nothing but the visitor, so every type's
//! `Deserialize` is compiled once for it and for no other reader. The path is kept on the stack
//! as the value is walked (one link per key or index) and written out only when something
//! fails: the innermost value whose reading failed names it. Paths read as
//! `stages.speed_cap`, `[0].gym_score` and `.` for the value itself; the messages are serde's
//! own (`invalid type: string "5", expected u32`).

use std::cell::RefCell;
use std::fmt;

use serde::de::{self, DeserializeSeed, Unexpected, Visitor};
use serde_json::Value;

/// A failure: where (the field's path) and what (serde's message).
#[derive(Debug)]
pub struct PathError {
    /// The path of the innermost value whose reading failed; `.` for the value itself.
    pub path: String,
    /// What went wrong there.
    pub message: String,
}

/// Reads a `T` from `value`.
pub fn from_value<T: de::DeserializeOwned>(value: &Value) -> Result<T, PathError> {
    let track = Track(RefCell::new(None));
    T::deserialize(De {
        value,
        chain: &Chain::Root,
        track: &track,
    })
    .map_err(|e| PathError {
        path: track.0.into_inner().unwrap_or_else(|| ".".into()),
        message: e.0,
    })
}

/// serde's message, as the error type the deserializer reports with.
#[derive(Debug)]
pub struct Message(String);

impl fmt::Display for Message {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Message {}

impl de::Error for Message {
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

/// The path of the first failure, set by the innermost value that failed: each key's or index's
/// value is read with its own link in the chain, and a failure on the way out sets the path only
/// if nothing deeper has (a failure of the whole value, at the root, leaves it unset: `.`).
struct Track(RefCell<Option<String>>);

impl Track {
    fn trigger(&self, chain: &Chain, e: Message) -> Message {
        let mut path = self.0.borrow_mut();
        if path.is_none() {
            *path = Some(chain.path());
        }
        e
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

struct De<'v, 'c> {
    value: &'v Value,
    chain: &'c Chain<'c>,
    track: &'c Track,
}

impl<'v, 'c> De<'v, 'c> {
    fn any<V: Visitor<'v>>(self, visitor: V) -> Result<V::Value, Message> {
        match self.value {
            Value::Null => visitor.visit_unit(),
            Value::Bool(b) => visitor.visit_bool(*b),
            Value::Number(n) => match (n.as_u64(), n.as_i64()) {
                (Some(u), _) => visitor.visit_u64(u),
                (None, Some(i)) => visitor.visit_i64(i),
                _ => visitor.visit_f64(n.as_f64().unwrap_or(f64::NAN)),
            },
            Value::String(s) => visitor.visit_borrowed_str(s),
            Value::Array(items) => self.seq(items, visitor),
            Value::Object(map) => self.map(map, visitor),
        }
    }

    fn seq<V: Visitor<'v>>(self, items: &'v [Value], visitor: V) -> Result<V::Value, Message> {
        let mut seq = Seq {
            items: items.iter(),
            index: 0,
            chain: self.chain,
            track: self.track,
        };
        let out = visitor.visit_seq(&mut seq)?;
        if seq.items.len() == 0 {
            Ok(out)
        } else {
            Err(de::Error::invalid_length(
                items.len(),
                &"fewer elements in array",
            ))
        }
    }

    fn map<V: Visitor<'v>>(
        self,
        map: &'v serde_json::Map<String, Value>,
        visitor: V,
    ) -> Result<V::Value, Message> {
        let mut access = Map {
            entries: map.iter(),
            pending: None,
            chain: self.chain,
            track: self.track,
        };
        let out = visitor.visit_map(&mut access)?;
        if access.entries.len() == 0 {
            Ok(out)
        } else {
            Err(de::Error::invalid_length(
                map.len(),
                &"fewer elements in map",
            ))
        }
    }

    fn enumeration<V: Visitor<'v>>(self, visitor: V) -> Result<V::Value, Message> {
        let (variant, value) = match self.value {
            Value::String(s) => (s.as_str(), None),
            Value::Object(map) => {
                let mut entries = map.iter();
                match (entries.next(), entries.next()) {
                    (Some((k, v)), None) => (k.as_str(), Some(v)),
                    _ => {
                        return Err(de::Error::invalid_value(
                            Unexpected::Map,
                            &"map with a single key",
                        ))
                    }
                }
            }
            other => return Err(de::Error::invalid_type(unexpected(other), &"string or map")),
        };
        visitor.visit_enum(Enum {
            variant,
            value,
            chain: self.chain,
            track: self.track,
        })
    }
}

impl De<'_, '_> {
    /// serde's "invalid type: …, expected …" for a value of another kind.
    fn refuse(&self, got: &Value, want: &dyn de::Expected) -> Message {
        de::Error::invalid_type(unexpected(got), want)
    }
}

macro_rules! same_as {
    ($to:ident: $($name:ident)*) => {
        $(fn $name<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Message> {
            self.$to(visitor)
        })*
    };
}

impl<'de> de::Deserializer<'de> for De<'de, '_> {
    type Error = Message;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Message> {
        self.any(visitor)
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Message> {
        match self.value {
            Value::Null => visitor.visit_none(),
            _ => visitor.visit_some(self),
        }
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Message> {
        self.enumeration(visitor)
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, Message> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_ignored_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Message> {
        visitor.visit_unit()
    }

    fn deserialize_bool<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Message> {
        match self.value {
            Value::Bool(b) => visitor.visit_bool(*b),
            other => Err(self.refuse(other, &visitor)),
        }
    }

    fn deserialize_f64<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Message> {
        match self.value {
            Value::Number(n) => match (n.as_u64(), n.as_i64()) {
                (Some(u), _) => visitor.visit_u64(u),
                (None, Some(i)) => visitor.visit_i64(i),
                _ => visitor.visit_f64(n.as_f64().unwrap_or(f64::NAN)),
            },
            other => Err(self.refuse(other, &visitor)),
        }
    }

    fn deserialize_str<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Message> {
        match self.value {
            Value::String(s) => visitor.visit_borrowed_str(s),
            other => Err(self.refuse(other, &visitor)),
        }
    }

    fn deserialize_unit<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Message> {
        match self.value {
            Value::Null => visitor.visit_unit(),
            other => Err(self.refuse(other, &visitor)),
        }
    }

    fn deserialize_seq<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Message> {
        match self.value {
            Value::Array(items) => self.seq(items, visitor),
            other => Err(self.refuse(other, &visitor)),
        }
    }

    fn deserialize_map<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Message> {
        match self.value {
            Value::Object(map) => self.map(map, visitor),
            other => Err(self.refuse(other, &visitor)),
        }
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Message> {
        match self.value {
            // Not an array, as serde_json would allow: a struct is an object in every file here,
            // and reading structs from arrays would compile a second reader for each of them.
            Value::Object(map) => self.map(map, visitor),
            other => Err(self.refuse(other, &visitor)),
        }
    }

    fn deserialize_unit_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, Message> {
        self.deserialize_unit(visitor)
    }

    fn deserialize_tuple<V: Visitor<'de>>(
        self,
        _len: usize,
        visitor: V,
    ) -> Result<V::Value, Message> {
        self.deserialize_seq(visitor)
    }

    fn deserialize_tuple_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _len: usize,
        visitor: V,
    ) -> Result<V::Value, Message> {
        self.deserialize_seq(visitor)
    }

    // The other numbers and strings read as those above do (a visitor that wanted another kind
    // refuses it with serde's "invalid type: …, expected …").
    same_as! { deserialize_f64: deserialize_i8 deserialize_i16 deserialize_i32 deserialize_i64
    deserialize_i128 deserialize_u8 deserialize_u16 deserialize_u32 deserialize_u64
    deserialize_u128 deserialize_f32 }
    same_as! { deserialize_str: deserialize_char deserialize_string deserialize_identifier }
    same_as! { deserialize_any: deserialize_bytes deserialize_byte_buf }
}

/// One field's or element's value. Kept out of line so that each type's reading is compiled once,
/// here, rather than again inside every struct that holds one (a quarter of the wasm module's
/// serde code otherwise).
#[inline(never)]
fn read<'v, T: DeserializeSeed<'v>>(seed: T, de: De<'v, '_>) -> Result<T::Value, Message> {
    seed.deserialize(de)
}

struct Seq<'v, 'c> {
    items: std::slice::Iter<'v, Value>,
    index: usize,
    chain: &'c Chain<'c>,
    track: &'c Track,
}

impl<'v> de::SeqAccess<'v> for Seq<'v, '_> {
    type Error = Message;

    fn next_element_seed<T: DeserializeSeed<'v>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, Message> {
        let Some(value) = self.items.next() else {
            return Ok(None);
        };
        let here = Chain::Index(self.chain, self.index);
        self.index += 1;
        read(
            seed,
            De {
                value,
                chain: &here,
                track: self.track,
            },
        )
        .map(Some)
        .map_err(|e| self.track.trigger(&here, e))
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.items.len())
    }
}

struct Map<'v, 'c> {
    entries: serde_json::map::Iter<'v>,
    pending: Option<(&'v str, &'v Value)>,
    chain: &'c Chain<'c>,
    track: &'c Track,
}

impl<'v> de::MapAccess<'v> for Map<'v, '_> {
    type Error = Message;

    fn next_key_seed<K: DeserializeSeed<'v>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, Message> {
        let Some((key, value)) = self.entries.next() else {
            return Ok(None);
        };
        self.pending = Some((key, value));
        let key_de = de::value::BorrowedStrDeserializer::<Message>::new(key);
        seed.deserialize(key_de)
            .map(Some)
            .map_err(|e| self.track.trigger(&Chain::Key(self.chain, key), e))
    }

    fn next_value_seed<T: DeserializeSeed<'v>>(&mut self, seed: T) -> Result<T::Value, Message> {
        let (key, value) = self
            .pending
            .take()
            .ok_or_else(|| <Message as de::Error>::custom("a value asked for before its key"))?;
        let here = Chain::Key(self.chain, key);
        read(
            seed,
            De {
                value,
                chain: &here,
                track: self.track,
            },
        )
        .map_err(|e| self.track.trigger(&here, e))
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.entries.len())
    }
}

struct Enum<'v, 'c> {
    variant: &'v str,
    value: Option<&'v Value>,
    chain: &'c Chain<'c>,
    track: &'c Track,
}

impl<'v, 'c> de::EnumAccess<'v> for Enum<'v, 'c> {
    type Error = Message;
    type Variant = Self;

    fn variant_seed<T: DeserializeSeed<'v>>(self, seed: T) -> Result<(T::Value, Self), Message> {
        let name = de::value::BorrowedStrDeserializer::<Message>::new(self.variant);
        Ok((seed.deserialize(name)?, self))
    }
}

impl<'v> Enum<'v, '_> {
    /// The variant's content under the variant's name, as a visitor of `shape` wants it.
    fn content<T>(
        self,
        shape: &'static str,
        read: impl FnOnce(De<'v, '_>) -> Result<T, Message>,
    ) -> Result<T, Message> {
        let Some(value) = self.value else {
            return Err(de::Error::invalid_type(Unexpected::UnitVariant, &shape));
        };
        let here = Chain::Key(self.chain, self.variant);
        read(De {
            value,
            chain: &here,
            track: self.track,
        })
        .map_err(|e| self.track.trigger(&here, e))
    }
}

impl<'v> de::VariantAccess<'v> for Enum<'v, '_> {
    type Error = Message;

    fn unit_variant(self) -> Result<(), Message> {
        match self.value {
            None => Ok(()),
            Some(_) => self.content("unit variant", |d| de::Deserialize::deserialize(d)),
        }
    }

    fn newtype_variant_seed<T: DeserializeSeed<'v>>(self, seed: T) -> Result<T::Value, Message> {
        self.content("newtype variant", |d| seed.deserialize(d))
    }

    fn tuple_variant<V: Visitor<'v>>(self, _len: usize, visitor: V) -> Result<V::Value, Message> {
        self.content("tuple variant", |d| match d.value {
            Value::Array(items) => d.seq(items, visitor),
            other => Err(de::Error::invalid_type(unexpected(other), &"tuple variant")),
        })
    }

    fn struct_variant<V: Visitor<'v>>(
        self,
        _fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Message> {
        self.content("struct variant", |d| match d.value {
            Value::Object(map) => d.map(map, visitor),
            other => Err(de::Error::invalid_type(
                unexpected(other),
                &"struct variant",
            )),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;
    use serde_json::json;

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        n: u32,
        x: Option<f32>,
    }

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(rename_all = "lowercase")]
    enum Kind {
        Plain,
        Boxed(Inner),
    }

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Outer {
        list: Vec<Inner>,
        kind: Kind,
    }

    fn fails(v: serde_json::Value) -> (String, String) {
        let e = from_value::<Outer>(&v).unwrap_err();
        (e.path, e.message)
    }

    #[test]
    fn a_good_value_reads_as_serde_json_reads_it() {
        let v = json!({"list": [{"n": 1, "x": 0.1}, {"n": 2, "x": null}], "kind": {"boxed": {"n": 3, "x": 1}}});
        let ours: Outer = from_value(&v).unwrap();
        let theirs: Outer = serde_json::from_value(v).unwrap();
        assert_eq!(ours, theirs);
        assert_eq!(ours.list[0].x.unwrap().to_bits(), 0.1f32.to_bits());
    }

    #[test]
    fn a_failure_names_the_innermost_field_with_serdes_message() {
        let list =
            |inner: serde_json::Value| json!({"list": [{"n": 1, "x": 2}, inner], "kind": "plain"});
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
                list(json!([1, null])),
                "list[1]",
                "invalid type: sequence, expected struct Inner",
            ),
            (
                json!({"list": [], "kind": "loud"}),
                "kind",
                "unknown variant `loud`, expected `plain` or `boxed`",
            ),
            (
                json!({"list": [], "kind": {"boxed": {"n": true, "x": 1}}}),
                "kind.boxed.n",
                "invalid type: boolean `true`, expected u32",
            ),
            (
                json!({"list": [], "kind": {"a": 1, "b": 2}}),
                "kind",
                "invalid value: map, expected map with a single key",
            ),
            (
                json!({"list": [], "kind": 5}),
                "kind",
                "invalid type: integer `5`, expected string or map",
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

    /// Every field of a real configuration given a value of the wrong type, a negative or a
    /// fractional number: the path and message are those `serde_path_to_error` gives over the
    /// same value.
    #[test]
    fn every_wrong_field_of_a_configuration_reads_as_serde_path_to_error_reads_it() {
        use crate::config::preset::{Method, TrainConfig};
        fn leaves(v: &Value, at: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
            match v {
                Value::Object(m) => m.iter().for_each(|(k, x)| {
                    at.push(k.clone());
                    leaves(x, at, out);
                    at.pop();
                }),
                Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| {
                    at.push(i.to_string());
                    leaves(x, at, out);
                    at.pop();
                }),
                _ => out.push(at.clone()),
            }
        }
        let mut checked = 0;
        for method in Method::ALL {
            let good = serde_json::to_value(TrainConfig::preset(method)).unwrap();
            let mut paths = Vec::new();
            leaves(&good, &mut Vec::new(), &mut paths);
            for path in paths {
                for wrong in [
                    json!("x"),
                    json!(-1),
                    json!(0.5),
                    json!([1]),
                    json!({"a": 1}),
                ] {
                    let mut v = good.clone();
                    let mut at = &mut v;
                    for key in &path {
                        at = match at {
                            Value::Array(a) => &mut a[key.parse::<usize>().unwrap()],
                            other => &mut other[key.as_str()],
                        };
                    }
                    *at = wrong;
                    let ours = from_value::<TrainConfig>(&v);
                    let theirs = serde_path_to_error::deserialize::<_, TrainConfig>(&v);
                    match (ours, theirs) {
                        (Ok(a), Ok(b)) => assert_eq!(a, b),
                        (Err(a), Err(b)) => {
                            assert_eq!(a.path, b.path().to_string(), "{path:?}");
                            assert_eq!(a.message, b.inner().to_string(), "{path:?}");
                            checked += 1;
                        }
                        (a, b) => panic!("{path:?}: ours {a:?}, serde_path_to_error {b:?}"),
                    }
                }
            }
        }
        assert!(checked > 500, "{checked} failures compared");
    }
}
