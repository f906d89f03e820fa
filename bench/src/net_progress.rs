//! Progress in a mesh flown without an axis: the net displacement along the start heading
//! (level), not the path flown, so a vehicle that turned round and flew back makes none.
//! Once it is [`REVERSAL_M`] behind the furthest point it reached, it has turned back.
//!
//! ```
//! use nalgebra::{Isometry3, Vector3};
//! use tunnel_bench::net_progress::NetProgress;
//! // Start at the origin facing +y.
//! let start = Isometry3::new(Vector3::zeros(), Vector3::z() * std::f64::consts::FRAC_PI_2);
//! let mut p = NetProgress::new(&start);
//! assert!((p.update(&Vector3::new(3.0, 10.0, 1.0)) - 10.0).abs() < 1e-9);
//! assert!(!p.reversed());
//! assert!((p.update(&Vector3::new(0.0, 4.0, 0.0)) - 4.0).abs() < 1e-9);
//! assert!(p.reversed(), "6 m back from the furthest point");
//! ```

use nalgebra::{Isometry3, Vector3};

/// How far behind its furthest point a vehicle has turned back, m.
pub const REVERSAL_M: f64 = 5.0;

/// The start, its level heading, and the furthest point reached along it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NetProgress {
    origin_m: Vector3<f64>,
    heading: Vector3<f64>,
    furthest_m: f64,
    reversed: bool,
}

impl NetProgress {
    /// Progress measured from `start` along its nose, projected level (a nose pointing
    /// straight up or down measures along world x).
    pub fn new(start: &Isometry3<f64>) -> Self {
        let nose = start.rotation * Vector3::x();
        let level = Vector3::new(nose.x, nose.y, 0.0);
        Self {
            origin_m: start.translation.vector,
            heading: level.try_normalize(1e-9).unwrap_or_else(Vector3::x),
            furthest_m: 0.0,
            reversed: false,
        }
    }

    /// The net progress at `position_m`, m; notes a reversal.
    pub fn update(&mut self, position_m: &Vector3<f64>) -> f64 {
        let along = (position_m - self.origin_m).dot(&self.heading);
        self.furthest_m = self.furthest_m.max(along);
        self.reversed |= self.furthest_m - along > REVERSAL_M;
        along
    }

    /// Whether the vehicle was ever [`REVERSAL_M`] behind its furthest point.
    pub fn reversed(&self) -> bool {
        self.reversed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sideways_and_vertical_motion_is_no_progress() {
        let mut p = NetProgress::new(&Isometry3::translation(1.0, 2.0, 3.0));
        assert_eq!(p.update(&Vector3::new(1.0, 50.0, -20.0)), 0.0);
        assert!(!p.reversed());
    }

    #[test]
    fn a_loop_back_past_the_start_is_a_reversal_even_after_going_on() {
        let mut p = NetProgress::new(&Isometry3::identity());
        for x in [10.0, 30.0, 24.0] {
            p.update(&Vector3::new(x, 0.0, 0.0));
        }
        assert!(p.reversed());
        assert_eq!(p.update(&Vector3::new(40.0, 0.0, 0.0)), 40.0);
        assert!(p.reversed(), "a reversal is not undone");
    }
}
