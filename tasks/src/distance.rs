//! A distance flown or a speed handed to a step from outside: used only when
//! finite and positive, as 0 otherwise, so a bad value never counts as flight.
//!
//! ```
//! use tunnel_tasks::distance::flown;
//! assert_eq!(flown(0.075), 0.075);
//! for bad in [-1.0, f32::NAN, f32::INFINITY] {
//!     assert_eq!(flown(bad), 0.0);
//! }
//! ```

/// `v` if finite and positive, else 0.
pub fn flown(v: f32) -> f32 {
    if v.is_finite() { v.max(0.0) } else { 0.0 }
}
