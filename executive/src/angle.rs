//! Angles on the circle: [`wrap_pi`], declared once in `tunnel_tasks::angle`
//! (the attitude filter's inclinometer gate uses it too).
//!
//! ```
//! use tunnel_executive::angle::wrap_pi;
//! assert_eq!(wrap_pi(0.25), 0.25);
//! ```

pub use tunnel_tasks::angle::wrap_pi;
