//! Forward kept: the direction the UAV travels, held against the recent tunnel
//! direction with the gyro's integrated yaw — a short-horizon heading reference,
//! not localization. The paper steers on each scan's ψd alone; at a junction, a
//! gallery mouth or a chamber one scan's ψd can point down another passage, or
//! back the way the UAV came. This step is the executive's own addition.
//!
//! Each scan gives the tunnel axis' heading in the gyro's yaw frame,
//! a = ψgyro − ψd (ψd is the nose left of the axis). The guard keeps F, the
//! heading of travel in the same frame:
//!
//! - **a within `max_turn_rad` of F**: the measurement is taken and ψd passes
//!   unchanged; F follows a with the distance constant `follow_m`
//!   (F += (a − F)·min(1, Δs / follow_m), Δs the distance flown since the last
//!   scan), so a bend that turns the tunnel over metres turns F with it.
//! - **Farther**: refused. The frame steers on ψd = ψgyro − F (along F) and the
//!   scan is marked *held*. A refusal that persists — every measurement within
//!   `confirm_spread_rad` of the first, over `confirm_m` flown — is the tunnel
//!   itself turning: F takes it, provided it lies within
//!   `max_confirmed_turn_rad` of F, which is below a right angle, so the guard
//!   never turns the UAV back on its own.
//!
//! The gyro's drift matters only while measurements are refused (seconds):
//! every accepted scan ties F to the tunnel again.
//!
//! ```
//! use tunnel_tasks::forward::{ForwardConfig, ForwardGuard};
//! let mut g = ForwardGuard::new(ForwardConfig::default());
//! // Flying along the axis, gyro yaw 0.
//! assert!(!g.step(0.0, 0.05, 0.1).held);
//! // One scan says the axis lies 100° to the left: refused, steer along F.
//! let s = g.step(0.0, -1.75, 0.1);
//! assert!(s.held && s.psi_d_rad.abs() < 0.06);
//! ```

use crate::angle::wrap_pi;
use crate::distance::flown;
use crate::key_error::{KeyError, within};

/// Bounds of the [`ForwardGuard`] (`[forward]`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForwardConfig {
    /// The guard runs (false: every ψd passes, as in the paper).
    pub enabled: bool,
    /// A measured axis heading farther than this from F is refused, rad (60°).
    pub max_turn_rad: f32,
    /// Distance constant with which F follows accepted measurements, m.
    pub follow_m: f32,
    /// Distance over which a refused direction must persist to be taken, m.
    pub confirm_m: f32,
    /// How close the measurements of a persisting direction stay to its
    /// first, rad (20°).
    pub confirm_spread_rad: f32,
    /// A persisting direction farther than this from F is never taken, rad
    /// (80°; below π/2, so no reversal).
    pub max_confirmed_turn_rad: f32,
    /// Distance after the last valid ψd over which the frame coasts on F
    /// instead of hovering, m (`crate::coast`; 0: hover at once).
    pub coast_m: f32,
}

impl Default for ForwardConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            max_turn_rad: 60f32.to_radians(),
            follow_m: 3.0,
            confirm_m: 2.0,
            confirm_spread_rad: 20f32.to_radians(),
            max_confirmed_turn_rad: 80f32.to_radians(),
            coast_m: 3.0,
        }
    }
}

impl ForwardConfig {
    /// Checks the bounds: `max_turn_rad` within [10°, 85°], `follow_m` and
    /// `confirm_m` within [0.1, 50] m, `coast_m` within [0, 20] m, `confirm_spread_rad` within (0, 45°],
    /// and `max_turn_rad` ≤ `max_confirmed_turn_rad` < 90°.
    pub fn validate(&self) -> Result<(), KeyError> {
        let err = |key, why| Err(KeyError::new("forward", key, why));
        if !within(self.max_turn_rad, 10f32.to_radians(), 85f32.to_radians()) {
            return err(
                "max_turn_rad",
                "must be within [0.175, 1.484] rad (10°–85°)",
            );
        }
        if !within(self.follow_m, 0.1, 50.0) {
            return err("follow_m", "must be within [0.1, 50] m");
        }
        if !within(self.confirm_m, 0.1, 50.0) {
            return err("confirm_m", "must be within [0.1, 50] m");
        }
        if !within(self.coast_m, 0.0, 20.0) {
            return err("coast_m", "must be within [0, 20] m");
        }
        if !within(self.confirm_spread_rad, 1e-3, 45f32.to_radians()) {
            return err("confirm_spread_rad", "must be within [0.001, 0.785] rad");
        }
        if !within(
            self.max_confirmed_turn_rad,
            self.max_turn_rad,
            89f32.to_radians(),
        ) {
            return err(
                "max_confirmed_turn_rad",
                "must be within [max_turn_rad, 1.553 rad (89°)]",
            );
        }
        Ok(())
    }
}

/// What the guard made of one scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForwardStep {
    /// The ψd to steer on, rad: the measured one, or the one along F when held.
    pub psi_d_rad: f32,
    /// The measured axis heading minus F, rad (NaN without a measurement).
    pub deviation_rad: f32,
    /// The measurement was refused.
    pub held: bool,
    /// A persisting direction was taken this scan (F turned to it).
    pub turned: bool,
}

/// The heading of travel F and the refused direction being watched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForwardGuard {
    config: ForwardConfig,
    forward_rad: Option<f32>,
    /// A refused direction (its first axis heading) and the distance flown
    /// since it first appeared, m.
    candidate: Option<(f32, f32)>,
}

impl ForwardGuard {
    /// A guard with no heading yet (the first measurement sets F).
    pub fn new(config: ForwardConfig) -> Self {
        Self {
            config,
            forward_rad: None,
            candidate: None,
        }
    }

    /// Its bounds.
    pub fn config(&self) -> ForwardConfig {
        self.config
    }

    /// A higher level chose a branch opening `bearing_rad` from the nose
    /// (left +; at most a right angle either way): F turns to it at once and
    /// measurements are judged against the new heading.
    pub fn turn_to(&mut self, gyro_yaw_rad: f32, bearing_rad: f32) {
        if !(gyro_yaw_rad.is_finite() && bearing_rad.is_finite()) {
            return;
        }
        let b = bearing_rad.clamp(-std::f32::consts::FRAC_PI_2, std::f32::consts::FRAC_PI_2);
        self.forward_rad = Some(wrap_pi(gyro_yaw_rad + b));
        self.candidate = None;
    }

    /// F in the gyro's yaw frame, rad (None before the first measurement).
    pub fn forward_rad(&self) -> Option<f32> {
        self.forward_rad
    }

    /// One scan: the gyro's yaw and the measured ψd, rad, and the distance
    /// flown since the previous scan, m (negative or non-finite: 0). A
    /// non-finite yaw or ψd passes through and changes nothing.
    pub fn step(&mut self, gyro_yaw_rad: f32, psi_d_rad: f32, travelled_m: f32) -> ForwardStep {
        let passed = ForwardStep {
            psi_d_rad,
            deviation_rad: f32::NAN,
            held: false,
            turned: false,
        };
        if !(self.config.enabled && gyro_yaw_rad.is_finite() && psi_d_rad.is_finite()) {
            return passed;
        }
        let ds_m = flown(travelled_m);
        let axis_rad = wrap_pi(gyro_yaw_rad - psi_d_rad);
        let Some(forward_rad) = self.forward_rad else {
            self.forward_rad = Some(axis_rad);
            return ForwardStep {
                deviation_rad: 0.0,
                ..passed
            };
        };
        let deviation_rad = wrap_pi(axis_rad - forward_rad);
        if deviation_rad.abs() <= self.config.max_turn_rad {
            self.candidate = None;
            let gain = (ds_m / self.config.follow_m).min(1.0);
            self.forward_rad = Some(wrap_pi(forward_rad + deviation_rad * gain));
            return ForwardStep {
                deviation_rad,
                ..passed
            };
        }
        if self.persisted(axis_rad, ds_m)
            && deviation_rad.abs() <= self.config.max_confirmed_turn_rad
        {
            self.candidate = None;
            self.forward_rad = Some(axis_rad);
            return ForwardStep {
                deviation_rad,
                turned: true,
                ..passed
            };
        }
        ForwardStep {
            psi_d_rad: wrap_pi(gyro_yaw_rad - forward_rad),
            deviation_rad,
            held: true,
            turned: false,
        }
    }

    /// Watches the refused direction `axis_rad`: whether it has stayed within
    /// the spread of its first appearance over `confirm_m` flown.
    fn persisted(&mut self, axis_rad: f32, ds_m: f32) -> bool {
        let spread = self.config.confirm_spread_rad;
        let flown_m = match self.candidate {
            Some((first, flown)) if wrap_pi(axis_rad - first).abs() <= spread => flown + ds_m,
            _ => {
                self.candidate = Some((axis_rad, 0.0));
                return false;
            }
        };
        if let Some(c) = self.candidate.as_mut() {
            c.1 = flown_m;
        }
        flown_m >= self.config.confirm_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DS: f32 = 0.075; // 3 m/s at 40 scans/s

    #[test]
    fn a_bend_turns_forward_with_the_tunnel_without_a_hold() {
        // 90° over 15 m of tunnel (curvature 0.105 rad/m); the nose follows
        // the axis with a 0.1 rad lag.
        let mut g = ForwardGuard::new(ForwardConfig::default());
        let steps = (15.0 / DS) as usize;
        for k in 0..=steps {
            let axis = std::f32::consts::FRAC_PI_2 * k as f32 / steps as f32;
            let s = g.step(axis - 0.1, -0.1, DS);
            assert!(!s.held && !s.turned, "held at {k}: {s:?}");
        }
        // F reaches the new direction within a few follow lengths.
        for _ in 0..200 {
            g.step(std::f32::consts::FRAC_PI_2, 0.0, DS);
        }
        let f = g.forward_rad().unwrap();
        assert!((f - std::f32::consts::FRAC_PI_2).abs() < 0.01, "{f}");
    }

    #[test]
    fn a_reversing_measurement_is_held_for_ever_and_steers_along_forward() {
        let mut g = ForwardGuard::new(ForwardConfig::default());
        g.step(0.0, 0.0, DS);
        // The estimator keeps saying the axis points back (170°), 30 m long.
        let mut yaw = 0.0f32;
        for _ in 0..400 {
            let s = g.step(yaw, wrap_pi(yaw - 170f32.to_radians()), DS);
            assert!(s.held && !s.turned, "{s:?}");
            assert!((s.psi_d_rad - yaw).abs() < 1e-6, "steer back to F = 0");
            yaw = 0.3; // the nose has swung 0.3 rad meanwhile
        }
        assert_eq!(g.forward_rad(), Some(0.0));
    }

    #[test]
    fn a_right_angle_corner_held_over_confirm_m_is_taken() {
        let c = ForwardConfig::default();
        let mut g = ForwardGuard::new(c);
        g.step(0.0, 0.0, DS);
        let axis = -75f32.to_radians();
        let mut turned_at_m = None;
        for k in 1..100 {
            let s = g.step(0.0, -axis, DS);
            if s.turned {
                turned_at_m = Some(k as f32 * DS);
                break;
            }
            assert!(s.held);
        }
        let at = turned_at_m.expect("the corner is taken");
        assert!(at >= c.confirm_m && at < c.confirm_m + 2.0 * DS, "{at}");
        assert!((g.forward_rad().unwrap() - axis).abs() < 1e-6);
    }

    #[test]
    fn a_wandering_refused_direction_never_persists() {
        let mut g = ForwardGuard::new(ForwardConfig::default());
        g.step(0.0, 0.0, DS);
        for k in 0..400 {
            // Alternates between 70° and 110° left: beyond the spread.
            let axis = if k % 2 == 0 { 70f32 } else { 110f32 }.to_radians();
            assert!(!g.step(0.0, -axis, DS).turned);
        }
    }

    #[test]
    fn no_travel_confirms_nothing_and_bad_inputs_change_nothing() {
        let mut g = ForwardGuard::new(ForwardConfig::default());
        g.step(0.0, 0.0, DS);
        for ds in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            for _ in 0..100 {
                assert!(g.step(0.0, -1.3, ds).held);
            }
        }
        let before = g;
        for (yaw, psi) in [(f32::NAN, 0.0), (0.0, f32::NAN), (f32::INFINITY, 0.0)] {
            let s = g.step(yaw, psi, DS);
            assert!(!s.held && s.deviation_rad.is_nan());
        }
        assert_eq!(g, before);
    }

    #[test]
    fn a_chosen_branch_turns_forward_at_once_but_never_beyond_abeam() {
        let mut g = ForwardGuard::new(ForwardConfig::default());
        g.step(0.2, 0.0, DS);
        g.turn_to(0.2, 1.2);
        assert!((g.forward_rad().unwrap() - 1.4).abs() < 1e-6);
        // The axis of the branch, 1.4 rad, is now the heading of travel.
        assert!(!g.step(0.2, 0.2 - 1.4, DS).held);
        g.turn_to(0.0, -3.0);
        assert_eq!(g.forward_rad(), Some(-std::f32::consts::FRAC_PI_2));
        g.turn_to(f32::NAN, 0.5);
        assert_eq!(g.forward_rad(), Some(-std::f32::consts::FRAC_PI_2));
    }

    #[test]
    fn disabled_passes_every_measurement() {
        let mut g = ForwardGuard::new(ForwardConfig {
            enabled: false,
            ..ForwardConfig::default()
        });
        g.step(0.0, 0.0, DS);
        let s = g.step(0.0, 3.0, DS);
        assert!(!s.held && s.psi_d_rad == 3.0);
    }

    #[test]
    fn bounds_are_checked_by_key() {
        let bad = [
            ForwardConfig {
                max_turn_rad: 0.0,
                ..Default::default()
            },
            ForwardConfig {
                follow_m: f32::NAN,
                ..Default::default()
            },
            ForwardConfig {
                confirm_m: 0.0,
                ..Default::default()
            },
            ForwardConfig {
                confirm_spread_rad: 1.0,
                ..Default::default()
            },
            ForwardConfig {
                max_confirmed_turn_rad: 1.6,
                ..Default::default()
            },
            ForwardConfig {
                max_confirmed_turn_rad: 0.5,
                ..Default::default()
            },
        ];
        let keys: Vec<_> = bad.iter().map(|c| c.validate().unwrap_err().key).collect();
        assert_eq!(
            keys,
            [
                "max_turn_rad",
                "follow_m",
                "confirm_m",
                "confirm_spread_rad",
                "max_confirmed_turn_rad",
                "max_confirmed_turn_rad"
            ]
        );
        assert!(ForwardConfig::default().validate().is_ok());
    }
}
