//! Angles on the circle.
//!
//! ```
//! use tunnel_tasks::angle::wrap_pi;
//! assert!((wrap_pi(3.0 * core::f32::consts::PI) - core::f32::consts::PI).abs() < 1e-5);
//! ```

/// Wraps an angle to (−π, π], rad.
pub fn wrap_pi(a: f32) -> f32 {
    use core::f32::consts::{PI, TAU};
    if !a.is_finite() {
        return a;
    }
    let w = a - TAU * (a / TAU).round();
    if w <= -PI { w + TAU } else { w }
}

/// [`wrap_pi`] in double precision, rad (for filters that keep f64 state).
pub fn wrap_pi_f64(a: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    if !a.is_finite() {
        return a;
    }
    let w = a - TAU * (a / TAU).round();
    if w <= -PI { w + TAU } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_pi_maps_into_the_half_open_interval() {
        use core::f32::consts::PI;
        for (a, w) in [
            (0.0, 0.0),
            (PI, PI),
            (-PI, PI),
            (3.0 * PI, PI),
            (0.5 - 2.0 * PI, 0.5),
        ] {
            assert!((wrap_pi(a) - w).abs() < 1e-5, "{a} -> {}", wrap_pi(a));
        }
        assert!(wrap_pi(f32::NAN).is_nan());
        assert!((wrap_pi_f64(-core::f64::consts::PI) - core::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_pi_f64(0.5 - 4.0 * core::f64::consts::PI) - 0.5).abs() < 1e-12);
    }
}
