//! The `--brdf NAME:key=value,...` syntax: the error type and the per-model parameter plumbing.
//!
//! Each model lists its keys once ([`Params::KEYS`]); the parser, the error messages, the
//! round-trip [`Display`](std::fmt::Display) of a [`Brdf`](super::Brdf) and the README table all
//! use that list.

use std::fmt;

/// Why a `--brdf` specification was rejected. The messages name the model, the key and the
/// accepted values.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BrdfSpecError {
    /// The name before `:` is not a model.
    #[error("unknown BRDF '{name}' (expected one of: {})", super::BRDF_NAMES.join(", "))]
    UnknownName {
        /// The name given.
        name: String,
    },
    /// A key the model does not have.
    #[error("{model}: unknown key '{key}' ({})", known_keys(.known))]
    UnknownKey {
        /// The model's name.
        model: &'static str,
        /// The key given.
        key: String,
        /// The model's keys.
        known: Vec<&'static str>,
    },
    /// An item of the list that is not `key=value`.
    #[error("{model}: '{item}' is not KEY=VALUE")]
    NotKeyValue {
        /// The model's name.
        model: &'static str,
        /// The offending item.
        item: String,
    },
    /// Parameters that are fine one by one but not together.
    #[error("{model}: {reason}")]
    Invalid {
        /// The model's name.
        model: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A value that does not parse or is out of range.
    #[error("{model}: {key}={value}: {reason}")]
    BadValue {
        /// The model's name.
        model: &'static str,
        /// The key.
        key: String,
        /// The value given.
        value: String,
        /// What is expected.
        reason: String,
    },
}

fn known_keys(known: &[&'static str]) -> String {
    if known.is_empty() {
        "it takes no parameters".to_string()
    } else {
        format!("keys: {}", known.join(", "))
    }
}

/// One documented parameter of a model.
#[derive(Clone, Copy, Debug)]
pub struct Key {
    /// The key as written on the command line.
    pub key: &'static str,
    /// What it sets, its range and its default.
    pub doc: &'static str,
}

/// The parameters of one model: its keys, how to set one, how to write all of them back.
pub(crate) trait Params: Sized {
    /// The `--brdf` name.
    const NAME: &'static str;
    /// The keys with their documentation.
    const KEYS: &'static [Key];
    /// Keys applied before all others whatever their place in the list (keys that reset
    /// others, like Schlick's `layers`), so that the order of the list does not matter.
    const FIRST: &'static [&'static str] = &[];
    /// Sets `key` to `value`; `Err(reason)` for a bad value, `Ok(false)` for an unknown key.
    fn set(&mut self, key: &str, value: &str) -> Result<bool, String>;
    /// Checks relations between parameters once all keys are set.
    fn check(&self) -> Result<(), String> {
        Ok(())
    }
    /// Writes `key=value` pairs, comma separated (empty for a model without keys).
    fn write_params(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result;

    /// Applies a `key=value,...` list to `self`.
    fn apply(mut self, list: &str) -> Result<Self, BrdfSpecError> {
        let items: Vec<&str> = list.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
        let first = |item: &&str| Self::FIRST.iter().any(|k| item.split('=').next().map(str::trim) == Some(*k));
        let ordered = items.iter().filter(|i| first(i)).chain(items.iter().filter(|i| !first(i)));
        for &item in ordered {
            let Some((key, value)) = item.split_once('=') else {
                return Err(BrdfSpecError::NotKeyValue { model: Self::NAME, item: item.to_string() });
            };
            let (key, value) = (key.trim(), value.trim());
            match self.set(key, value) {
                Ok(true) => {}
                Ok(false) => {
                    return Err(BrdfSpecError::UnknownKey {
                        model: Self::NAME,
                        key: key.to_string(),
                        known: Self::KEYS.iter().map(|k| k.key).collect(),
                    })
                }
                Err(reason) => {
                    return Err(BrdfSpecError::BadValue {
                        model: Self::NAME,
                        key: key.to_string(),
                        value: value.to_string(),
                        reason,
                    })
                }
            }
        }
        self.check().map_err(|reason| BrdfSpecError::Invalid { model: Self::NAME, reason })?;
        Ok(self)
    }
}

/// A finite number in `[lo, hi]`.
pub(crate) fn number(value: &str, lo: f32, hi: f32) -> Result<f32, String> {
    let v: f32 = value.parse().map_err(|_| format!("not a number (expected {lo}..={hi})"))?;
    if !v.is_finite() || v < lo || v > hi {
        return Err(format!("out of range (expected {lo}..={hi})"));
    }
    Ok(v)
}

/// `true/false`, `on/off`, `yes/no` or `1/0`.
pub(crate) fn boolean(value: &str) -> Result<bool, String> {
    match value.to_ascii_lowercase().as_str() {
        "true" | "on" | "yes" | "1" => Ok(true),
        "false" | "off" | "no" | "0" => Ok(false),
        _ => Err("expected true or false".to_string()),
    }
}

/// One of `choices` (returned as its index).
pub(crate) fn choice(value: &str, choices: &[&str]) -> Result<usize, String> {
    choices
        .iter()
        .position(|c| c.eq_ignore_ascii_case(value))
        .ok_or_else(|| format!("expected one of {}", choices.join(", ")))
}
