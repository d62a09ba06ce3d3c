//! Config enums tagged by a `kind` field, whose errors keep the path to the bad field.
//!
//! serde buffers an internally tagged enum before it reads the tag, and an error inside loses
//! its path (`gallery` instead of `gallery.difficulty`). So these enums derive the externally
//! tagged form (`{"random": {..}}`) as inherent functions (`#[serde(remote = "Self")]`), and
//! [`kind_tagged!`] implements the traits by moving `kind` out of and back into the table. An
//! error inside is tracked on its own and carries its path out in its message, which
//! [`crate::error::from_value`] turns back into the key.

use crate::error::key_and_reason;
use serde::Deserialize;
use serde_json::{Map, Value};

/// Opens and closes the path at the front of a message.
const MARK: char = '\u{1}';

/// A message for the field at `key` (relative to the enum), saying `reason`.
fn encode(key: &str, reason: &str) -> String {
    format!("{MARK}{key}{MARK}{reason}")
}

/// The key and reason of a message from [`encode`].
pub(crate) fn decode(message: &str) -> Option<(&str, &str)> {
    message.strip_prefix(MARK)?.split_once(MARK)
}

/// An enum's externally tagged deserialiser (the inherent one [`kind_tagged!`] wraps).
pub trait External: Sized {
    /// Deserialises `{variant: {..}}`.
    fn from_external<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error>;
}

/// `{"kind": k, ..}` as `{k: {..}}`, or (key, reason) of what is wrong.
fn to_external(value: Value) -> Result<Value, (&'static str, String)> {
    let Value::Object(mut table) = value else {
        return Err(("", format!("expected a table with a `kind`, got {value}")));
    };
    match table.remove("kind") {
        Some(Value::String(kind)) => Ok(Value::Object(Map::from_iter([(kind, Value::Object(table))]))),
        Some(other) => Err(("kind", format!("expected a string, got {other}"))),
        None => Err(("", "missing field `kind`".into())),
    }
}

/// `{k: {..}}` as `{"kind": k, ..}`.
pub fn to_internal(value: Value) -> Value {
    let Value::Object(outer) = value else { unreachable!("an enum's externally tagged form is a table") };
    let (kind, inner) = outer.into_iter().next().expect("one variant");
    let mut table = match inner {
        Value::Object(t) => t,
        _ => unreachable!("every config variant holds a table"),
    };
    table.insert("kind".into(), Value::String(kind));
    Value::Object(table)
}

/// Deserialises a `kind`-tagged enum through its externally tagged twin; an error names its
/// path below the enum.
pub fn deserialize<'de, D: serde::Deserializer<'de>, T: External>(d: D) -> Result<T, D::Error> {
    use serde::de::Error;
    let fail = |key: &str, reason: &str| D::Error::custom(encode(key, reason));
    let external = to_external(Value::deserialize(d)?).map_err(|(key, reason)| fail(key, &reason))?;
    let mut track = serde_path_to_error::Track::new();
    T::from_external(serde_path_to_error::Deserializer::new(external, &mut track)).map_err(|e| {
        let (key, reason) = key_and_reason(&track.path(), true, e.to_string());
        // The externally tagged form reads `kind` as the table's one key.
        let key = if key.is_empty() && reason.starts_with("unknown variant") { "kind".into() } else { key };
        fail(&key, &reason)
    })
}

/// Implements `Serialize` and `Deserialize` in the `kind`-tagged form for an enum that derives
/// them with `#[serde(remote = "Self")]` (externally tagged, as inherent functions).
macro_rules! kind_tagged {
    ($t:ty) => {
        impl $crate::tagged::External for $t {
            fn from_external<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
                <$t>::deserialize(d)
            }
        }
        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
                $crate::tagged::deserialize(d)
            }
        }
        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
                let external =
                    <$t>::serialize(self, serde_json::value::Serializer).map_err(serde::ser::Error::custom)?;
                $crate::tagged::to_internal(external).serialize(s)
            }
        }
    };
}
pub(crate) use kind_tagged;
