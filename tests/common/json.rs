//! Reading report fields so that a missing or mistyped field fails the test.
//!
//! `serde_json::Value::as_f64` returns an `Option`, and `Option` orders `None` below every
//! `Some`: `a.as_f64() <= b.as_f64()` holds when `a` is missing. These readers panic instead,
//! naming the field, so every comparison is between numbers that were really reported.

use serde_json::Value;

/// `v[key]` as a number.
pub fn f64_at(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number: {}", v[key]))
}

/// `v[key]` as an unsigned integer.
pub fn u64_at(v: &Value, key: &str) -> u64 {
    v[key]
        .as_u64()
        .unwrap_or_else(|| panic!("{key} is not an unsigned integer: {}", v[key]))
}

/// `v[key]` as a boolean.
pub fn bool_at(v: &Value, key: &str) -> bool {
    v[key]
        .as_bool()
        .unwrap_or_else(|| panic!("{key} is not a boolean: {}", v[key]))
}

/// `v[key]` as a string.
pub fn str_at<'a>(v: &'a Value, key: &str) -> &'a str {
    v[key]
        .as_str()
        .unwrap_or_else(|| panic!("{key} is not a string: {}", v[key]))
}

/// `v[key]` as an array.
pub fn array_at<'a>(v: &'a Value, key: &str) -> &'a [Value] {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("{key} is not an array: {}", v[key]))
}
