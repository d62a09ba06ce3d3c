//! The crate's error type. Every error names the config key (or argument) at fault and why.

use std::fmt;

/// An invalid configuration, argument or input, naming the `key` and the `reason`.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// Dotted path of the offending key, e.g. `linkage.links[1].agents`.
    pub key: String,
    /// What is wrong with it.
    pub reason: String,
}

impl ConfigError {
    /// An error for `key` with `reason`.
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self { key: key.into(), reason: reason.into() }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() { write!(f, "{}", self.reason) } else { write!(f, "{}: {}", self.key, self.reason) }
    }
}

impl std::error::Error for ConfigError {}

/// Result with a [`ConfigError`].
pub type Result<T> = std::result::Result<T, ConfigError>;

/// Fails with `key: reason` unless `value` is finite and strictly positive.
pub fn require_positive(key: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(key, format!("must be a finite number > 0, got {value}")))
    }
}

/// Fails with `key: reason` unless `value` lies in (0, `max`] (`max` in `unit`): a physical
/// bound, so that what a config asks for can be built and simulated.
pub fn require_up_to(key: &str, value: f64, max: f64, unit: &str) -> Result<()> {
    require_positive(key, value)?;
    require_below(key, value, max, unit)
}

/// Fails with `key: reason` unless `value` lies in [0, `max`] (`max` in `unit`).
pub fn require_at_most(key: &str, value: f64, max: f64, unit: &str) -> Result<()> {
    require_non_negative(key, value)?;
    require_below(key, value, max, unit)
}

fn require_below(key: &str, value: f64, max: f64, unit: &str) -> Result<()> {
    if value <= max {
        return Ok(());
    }
    let got = if value < 1e6 { format!("{value}") } else { format!("{value:e}") };
    let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
    Err(ConfigError::new(key, format!("must be at most {max}{unit}, got {got}")))
}

/// Fails with `key: reason` unless `value` is finite and ≥ 0.
pub fn require_non_negative(key: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(key, format!("must be a finite number >= 0, got {value}")))
    }
}

/// Deserialises a config from parsed JSON or TOML; an error names the key, under `prefix`
/// (e.g. `gallery`) when given.
pub fn from_value<T: serde::de::DeserializeOwned>(value: serde_json::Value, prefix: &str) -> Result<T> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let message = e.inner().to_string();
        let (key, reason) = key_and_reason(e.path(), false, message);
        ConfigError::new(join(prefix, &key), reason)
    })
}

/// The dotted key of an error at `path` (less its first segment if that is an enum variant
/// and `skip_variant`) and its reason, where a reason carrying a path from an inner
/// deserialisation ([`crate::tagged`]) extends the key.
pub(crate) fn key_and_reason(
    path: &serde_path_to_error::Path,
    skip_variant: bool,
    message: String,
) -> (String, String) {
    use serde_path_to_error::Segment;
    let mut key = String::new();
    for (i, segment) in path.iter().enumerate() {
        match segment {
            Segment::Enum { .. } if i == 0 && skip_variant => {}
            s => key = join(&key, &s.to_string()),
        }
    }
    match crate::tagged::decode(&message) {
        Some((inner, reason)) => (join(&key, inner), reason.to_string()),
        None => (key, message),
    }
}

/// `outer.inner` (`outer[i]` for an index), or whichever is not empty.
fn join(outer: &str, inner: &str) -> String {
    match (outer, inner) {
        ("", k) | (k, "") => k.to_string(),
        (o, i) if i.starts_with('[') => format!("{o}{i}"),
        (o, i) => format!("{o}.{i}"),
    }
}

/// Parses JSON text into a config; errors name the key, under `prefix` when given.
pub fn from_json<T: serde::de::DeserializeOwned>(text: &str, prefix: &str) -> Result<T> {
    let value = serde_json::from_str(text).map_err(|e| ConfigError::new(prefix, format!("invalid JSON: {e}")))?;
    from_value(value, prefix)
}
