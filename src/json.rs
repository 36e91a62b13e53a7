//! The project's own JSON reading and writing of its types, through `#[derive(FromJson, ToJson)]`
//! (the `derive/` crate): agent files, configurations, episode logs and what the facade hands
//! JavaScript.
//!
//! Each type's reader and writer is one function, compiled once: the reader walks a parsed
//! [`serde_json::Value`] keeping the path of the field it is in (`policy.net.actor_hidden[0]:
//! invalid type: string "5", expected u32`), the writer emits compact JSON text or a `Value`
//! through one [`Writer`]. The words of every failure are serde's own (its `de::Error`
//! constructors make them), and the text is byte for byte what `serde_json` writes (the same
//! float formatting, escapes and key order), so files written before read and compare alike.

pub mod read;
pub mod write;

pub use ensemble_racer_derive::{FromJson, ToJson};
pub use read::{from_value, At, FromJson, ReadError};
pub use write::{to_string, to_value, ToJson, ToJsonFields, Writer};
