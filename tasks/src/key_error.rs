//! [`KeyError`]: a configuration value out of range, named by its section and
//! key, as every `validate` of a configuration section reports it.
//!
//! ```
//! use tunnel_tasks::key_error::KeyError;
//! let e = KeyError::new("health", "disagree_rad", "must be within (0, π/4] rad");
//! assert_eq!(e.to_string(), "health.disagree_rad: must be within (0, π/4] rad");
//! assert_eq!(e.dotted_key(), "health.disagree_rad");
//! ```

/// A value of `[section] key` is out of range, and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{section}.{key}: {why}")]
pub struct KeyError {
    /// The configuration section (`health` for `[health]`).
    pub section: &'static str,
    /// The key under it.
    pub key: &'static str,
    /// What is wrong with its value.
    pub why: &'static str,
}

impl KeyError {
    /// `[section] key` is out of range for `why`.
    pub const fn new(section: &'static str, key: &'static str, why: &'static str) -> Self {
        Self { section, key, why }
    }

    /// `section.key`.
    pub fn dotted_key(&self) -> String {
        format!("{}.{}", self.section, self.key)
    }
}

/// `v` is finite and within `lo..=hi`: the range test of every section's `validate`.
pub fn within(v: f32, lo: f32, hi: f32) -> bool {
    v.is_finite() && v >= lo && v <= hi
}
