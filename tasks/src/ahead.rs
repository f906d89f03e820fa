//! A wall ahead: each tilted ring meets the tunnel ahead of the UAV, and where
//! it crosses the flight line — a corridor `half_width_m` either side of the
//! heading — it reaches forward to the ceiling (top ring) or the floor (bottom
//! ring). In a tunnel that reach stays the same as the UAV flies; an end cap
//! or a wall across the passage shortens both reaches metre for metre flown.
//! One scan cannot tell a wall at distance D from a tunnel whose ceiling and
//! floor are D away (both cut the ring in the same line), so the step watches
//! the reach over the last `window_m` flown: both rings closing at a slope of
//! at least `closing_slope` (reach lost per metre flown) is a wall. A turn of
//! more than [`MAX_TURN_IN_WINDOW_RAD`] starts that history again (another
//! corridor); a wall seen closing is remembered until a window of the new
//! corridor judges the rings not closing, so a nose swinging before a wall
//! does not forget it.
//!
//! It asks for a stop when the nearer reach, less `margin_m`, is within the
//! braking distance at the speed flown: v²/(2·`brake_mps2`) + v·`latency_s`.
//! The stop holds while the wall is seen: a hovering UAV flies no metres, so
//! the closing reaches stay the evidence, and it goes on only once a ring no
//! longer sees the wall in the corridor (the passage opened, or the UAV was
//! turned away — but not while the nearer reach is within [`STOP_HELD_M`]
//! beyond `margin_m`: a nose swinging before an end cap is no passage), or
//! the nearer reach has grown [`WALL_GONE_M`] beyond its newest sample: the
//! points are levelled, so a wall across the passage stays where it is
//! whatever the pitch, and what grows back is the ceiling or floor of a
//! tunnel whose reach a braking pitch-up had shortened. For
//! [`RELEASED_SIGHT_M`] flown after such an end the UAV flies no faster than it
//! can stop within the reach (as with `sight_limited`): a UAV that drifted back
//! from a real wall sees it again before it can reach it.
//!
//! The rings see a wall only once it is nearer than where they meet the
//! tunnel, about one tunnel radius for 45° tilts, so the speed it can stop
//! from is bounded by the tunnel's size (docs/DESIGN.md, "Stop before walls").
//! With `sight_limited` the step also gives the speed from which the UAV can
//! stop within that reach, which the control law then never exceeds: slower
//! in narrow tunnels, but no wall comes out of sight too close to stop.
//!
//! ```
//! use tunnel_tasks::ahead::{AheadConfig, WallAhead};
//! let mut w = WallAhead::new(AheadConfig::default());
//! // A corridor point of each ring, 1.8 m ahead, then closing at 3 m/s.
//! let mut s = w.step(&[[1.8, 0.0, 1.8]], &[[1.8, 0.0, -1.8]], 0.0, 0.0, 3.0);
//! for k in 1..12 {
//!     let d = 1.8 - 0.075 * k as f32;
//!     s = w.step(&[[d, 0.0, d]], &[[d, 0.1, -d]], 0.0, 0.075, 3.0);
//! }
//! assert!(s.wall && s.stop && (s.free_m - 0.975).abs() < 1e-4);
//! ```

use crate::distance::flown;
use crate::key_error::{KeyError, within};
use heapless::Deque;

/// Reach samples kept (more than a window's worth at any speed and scan rate).
pub const REACH_HISTORY: usize = 32;

/// The heading may turn this much over the history before it starts again,
/// rad (10°).
pub const MAX_TURN_IN_WINDOW_RAD: f32 = 0.175;

/// A stop ends when the nearer reach grows this much beyond its newest
/// sample while hovering, m: no wall across the passage was there.
pub const WALL_GONE_M: f32 = 0.5;

/// A stop holds through a turn while the nearer reach lies within this much
/// beyond `margin_m`, m.
pub const STOP_HELD_M: f32 = 0.5;

/// Distance after a stop ended by a growing reach over which the speed stays
/// one that stops within the reach, m.
pub const RELEASED_SIGHT_M: f32 = 3.0;

/// Points nearer than this ahead are the airframe's own surroundings, m.
const MIN_AHEAD_M: f32 = 0.05;

/// Settings of [`WallAhead`] (`[ahead]`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AheadConfig {
    /// The step runs (false: no stop is ever asked for).
    pub enabled: bool,
    /// Half width of the flight corridor whose ring points give the reach, m.
    pub half_width_m: f32,
    /// Distance flown over which the reach's slope is judged, m.
    pub window_m: f32,
    /// Reach lost per metre flown, by both rings, that makes a wall.
    pub closing_slope: f32,
    /// Distance kept from a wall, m (the airframe's half span and more).
    pub margin_m: f32,
    /// Deceleration the vehicle is trusted to reach when told to hover, m/s².
    pub brake_mps2: f32,
    /// From a scan to the vehicle braking, s (frame, link and attitude).
    pub latency_s: f32,
    /// Never fly faster than the speed that stops within the nearer reach
    /// less the margin (false: only stop once a wall is seen).
    pub sight_limited: bool,
}

impl Default for AheadConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            half_width_m: 0.5,
            window_m: 0.5,
            closing_slope: 0.7,
            margin_m: 0.7,
            brake_mps2: 4.0,
            latency_s: 0.15,
            sight_limited: false,
        }
    }
}

impl AheadConfig {
    /// Checks the ranges: `half_width_m` within [0.1, 2] m, `window_m` within
    /// [0.1, 5] m, `closing_slope` within [0.2, 1] (a wall closes at 1),
    /// `margin_m` within [0.2, 5] m, `brake_mps2` within [0.5, 15] m/s²,
    /// `latency_s` within [0, 1] s.
    pub fn validate(&self) -> Result<(), KeyError> {
        let err = |key, why| Err(KeyError::new("ahead", key, why));
        if !within(self.half_width_m, 0.1, 2.0) {
            return err("half_width_m", "must be within [0.1, 2] m");
        }
        if !within(self.window_m, 0.1, 5.0) {
            return err("window_m", "must be within [0.1, 5] m");
        }
        if !within(self.closing_slope, 0.2, 1.0) {
            return err("closing_slope", "must be within [0.2, 1]");
        }
        if !within(self.margin_m, 0.2, 5.0) {
            return err("margin_m", "must be within [0.2, 5] m");
        }
        if !within(self.brake_mps2, 0.5, 15.0) {
            return err("brake_mps2", "must be within [0.5, 15] m/s²");
        }
        if !within(self.latency_s, 0.0, 1.0) {
            return err("latency_s", "must be within [0, 1] s");
        }
        Ok(())
    }
}

/// What one scan shows ahead.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AheadStep {
    /// The nearer of the two rings' reaches along the flight line, m (NaN
    /// when a ring has no point in the corridor).
    pub free_m: f32,
    /// Both reaches are closing: a wall across the passage.
    pub wall: bool,
    /// The wall is within the braking distance (plus margin): hover.
    pub stop: bool,
    /// The fastest forward speed that stops within the nearer reach less the
    /// margin, m/s (infinite unless `sight_limited`; 0 without a reach).
    pub sight_speed_mps: f32,
    /// That speed whatever `sight_limited` (0 without a reach), m/s.
    pub stoppable_mps: f32,
}

/// One sample of the reach: distance flown, top and bottom reach, m.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Reach {
    flown_m: f32,
    heading_rad: f32,
    top_m: f32,
    bottom_m: f32,
}

/// The reaches over the last metres flown.
#[derive(Debug, Clone)]
pub struct WallAhead {
    config: AheadConfig,
    flown_m: f32,
    history: Deque<Reach, REACH_HISTORY>,
    stopped: bool,
    /// Distance flown since a stop ended by a growing reach, m.
    released_m: Option<f32>,
    /// The corridor seen free ([`Sight`]).
    sight: Option<Sight>,
    /// Both rings were seen closing, and no window since has judged them
    /// otherwise ([`WallAhead::judge_closing`]).
    closing_seen: bool,
}

/// The farthest the corridor was seen free, less the metres flown since, and
/// the heading it was seen on.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sight {
    free_m: f32,
    heading_rad: f32,
}

impl WallAhead {
    /// No history yet.
    pub fn new(config: AheadConfig) -> Self {
        Self {
            config,
            flown_m: 0.0,
            history: Deque::new(),
            stopped: false,
            released_m: None,
            sight: None,
            closing_seen: false,
        }
    }

    /// One scan: the top and bottom rings' stabilized points (x along the
    /// heading, m), the heading (the gyro's yaw, rad), the distance flown since
    /// the previous scan, m, and the forward speed flown, m/s (negative or
    /// non-finite: 0).
    pub fn step(
        &mut self,
        top: &[[f32; 3]],
        bottom: &[[f32; 3]],
        heading_rad: f32,
        travelled_m: f32,
        speed_mps: f32,
    ) -> AheadStep {
        let w = self.config.half_width_m;
        let (top_m, bottom_m) = (ring_reach_m(top, w), ring_reach_m(bottom, w));
        let free_m = top_m.min(bottom_m);
        let seen = top_m.is_finite() && bottom_m.is_finite();
        let none = AheadStep {
            free_m: if seen { free_m } else { f32::NAN },
            wall: false,
            stop: false,
            sight_speed_mps: if self.config.sight_limited {
                0.0
            } else {
                f32::INFINITY
            },
            stoppable_mps: 0.0,
        };
        if !self.config.enabled {
            return none;
        }
        if !seen {
            self.history.clear();
            self.stopped = false;
            self.sight = None;
            self.closing_seen = false;
            return none;
        }
        let sight_m = self.sight_m(free_m, heading_rad, flown(travelled_m));
        self.record(heading_rad, top_m, bottom_m, flown(travelled_m));
        self.released_m = self
            .released_m
            .map(|m| m + flown(travelled_m))
            .filter(|m| *m < RELEASED_SIGHT_M);
        if self.stopped && self.wall_gone(free_m) {
            self.history.clear();
            self.stopped = false;
            self.released_m = Some(0.0);
            self.closing_seen = false;
        }
        let wall = self.judge_closing();
        let v = flown(speed_mps);
        let braking_m = v * v / (2.0 * self.config.brake_mps2) + v * self.config.latency_s;
        let room_m = free_m - self.config.margin_m;
        // A turn starts the history again, but a wall just beyond the margin
        // holds the stop it made: the nose swinging before it is no passage.
        let held = self.stopped && room_m <= STOP_HELD_M;
        // A wall remembered through a turn starts a stop; a stop is held by
        // the wall seen in this corridor (a turn toward a passage ends it).
        self.stopped = if self.stopped {
            wall || held
        } else {
            room_m <= braking_m && (wall || self.closing_seen)
        };
        let stoppable_mps = self.stoppable_mps(sight_m);
        AheadStep {
            wall,
            stop: self.stopped,
            sight_speed_mps: if self.config.sight_limited || self.released_m.is_some() {
                stoppable_mps
            } else {
                f32::INFINITY
            },
            stoppable_mps,
            ..none
        }
    }

    /// The nearer reach `free_m` lies [`WALL_GONE_M`] beyond the newest
    /// sample's.
    fn wall_gone(&self, free_m: f32) -> bool {
        self.history
            .back()
            .is_some_and(|r| free_m > r.top_m.min(r.bottom_m) + WALL_GONE_M)
    }

    /// How far the corridor is known free: this scan's nearer reach
    /// `free_m`, or an earlier scan's less the metres flown since when that
    /// is farther (a wall across the passage nearer than an earlier reach
    /// would have cut that scan's rings too). A pitch that shortens one
    /// ring's reach for a few scans — braking, say — does not shorten the
    /// sight; a turn of more than [`MAX_TURN_IN_WINDOW_RAD`] forgets it (another
    /// corridor).
    fn sight_m(&mut self, free_m: f32, heading_rad: f32, travelled_m: f32) -> f32 {
        let remembered = self
            .sight
            .filter(|s| same_corridor(heading_rad, s.heading_rad))
            .map(|s| Sight {
                free_m: s.free_m - travelled_m,
                ..s
            });
        let sight = match remembered {
            Some(r) if r.free_m > free_m => r,
            _ => Sight {
                free_m,
                heading_rad,
            },
        };
        self.sight = Some(sight);
        sight.free_m
    }

    /// A point `lateral_m` beside the heading lies outside the rings'
    /// corridor (`half_width_m`); NaN is not outside.
    pub fn beside_corridor(&self, lateral_m: f32) -> bool {
        lateral_m.abs() > self.config.half_width_m
    }

    /// The speed v with v²/(2a) + v·latency = `free_m` − margin.
    fn stoppable_mps(&self, free_m: f32) -> f32 {
        let c = &self.config;
        let room_m = (free_m - c.margin_m).max(0.0);
        let (a, t) = (c.brake_mps2, c.latency_s);
        a * ((t * t + 2.0 * room_m / a).sqrt() - t)
    }

    /// Adds this scan's reaches once the UAV has flown on (a hovering UAV
    /// keeps the slope it saw while flying). A turn of more than
    /// [`MAX_TURN_IN_WINDOW_RAD`] from the oldest sample starts the history
    /// again: the reaches of another heading are another corridor.
    fn record(&mut self, heading_rad: f32, top_m: f32, bottom_m: f32, travelled_m: f32) {
        let turned = |r: &Reach| !same_corridor(heading_rad, r.heading_rad);
        if self.history.front().is_some_and(turned) {
            self.history.clear();
        }
        self.flown_m += travelled_m;
        let step_m = self.config.window_m / 8.0;
        let moved = self
            .history
            .back()
            .is_none_or(|r| self.flown_m - r.flown_m >= step_m);
        if !moved {
            return;
        }
        if self.history.is_full() {
            self.history.pop_front();
        }
        let _ = self.history.push_back(Reach {
            flown_m: self.flown_m,
            heading_rad,
            top_m,
            bottom_m,
        });
    }

    /// Whether both rings close over the window, keeping in `closing_seen`
    /// whether they did over the last window that could judge. A turn of
    /// more than [`MAX_TURN_IN_WINDOW_RAD`] starts the history again, and
    /// until a window of the new corridor has been flown nothing is judged:
    /// a wall seen closing stays seen through a nose swinging before it
    /// (before an end cap the CNN's ψd swings by 0.3 rad, and each 10° of
    /// turn used to forget the wall until the UAV reached it). A window
    /// that judges both rings not closing, a growing reach that ends a stop,
    /// or a ring without a reach forgets it.
    fn judge_closing(&mut self) -> bool {
        let (top, bottom) = (self.closing(|r| r.top_m), self.closing(|r| r.bottom_m));
        let wall = top == Some(true) && bottom == Some(true);
        if let (Some(_), Some(_)) = (top, bottom) {
            self.closing_seen = wall;
        }
        wall
    }

    /// Whether the reach `of` fell at least `closing_slope` per metre over the
    /// last `window_m` flown (least squares over at least 3 samples spanning
    /// three quarters of the window; None with fewer).
    fn closing(&self, of: impl Fn(&Reach) -> f32) -> Option<bool> {
        let newest = self.history.back()?;
        let from_m = newest.flown_m - self.config.window_m;
        let window = || self.history.iter().filter(move |r| r.flown_m >= from_m);
        let n = window().count();
        let span_m = newest.flown_m - window().next().map_or(newest.flown_m, |r| r.flown_m);
        if n < 3 || span_m < 0.75 * self.config.window_m {
            return None;
        }
        let mean_s = window().map(|r| r.flown_m).sum::<f32>() / n as f32;
        let mean_d = window().map(&of).sum::<f32>() / n as f32;
        let (sxy, sxx) = window().fold((0.0f32, 0.0f32), |(xy, xx), r| {
            let ds = r.flown_m - mean_s;
            (xy + ds * (of(r) - mean_d), xx + ds * ds)
        });
        Some(sxx > 0.0 && sxy / sxx <= -self.config.closing_slope)
    }
}

/// The nearest forward coordinate among `points` ahead within `half_width_m`
/// of the heading line, m (infinite when none).
pub fn ring_reach_m(points: &[[f32; 3]], half_width_m: f32) -> f32 {
    points
        .iter()
        .filter(|p| p[0] > MIN_AHEAD_M && p[1].abs() <= half_width_m)
        .map(|p| p[0])
        .fold(f32::INFINITY, f32::min)
}

/// A heading `heading_rad` looks down the corridor seen on `seen_rad`:
/// finite and within [`MAX_TURN_IN_WINDOW_RAD`] of it.
fn same_corridor(heading_rad: f32, seen_rad: f32) -> bool {
    heading_rad.is_finite()
        && crate::angle::wrap_pi(heading_rad - seen_rad).abs() <= MAX_TURN_IN_WINDOW_RAD
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The corridor points of both rings for a reach of `top` and `bottom`.
    fn rings(top: f32, bottom: f32) -> ([[f32; 3]; 2], [[f32; 3]; 2]) {
        (
            [[top, -0.2, top], [top + 0.01, 0.3, top]],
            [[bottom, 0.1, -bottom], [bottom, 2.0, -0.5]],
        )
    }

    /// Flies `metres` at `speed` (40 scans/s), the reaches given by `reach(s)`.
    fn fly(
        w: &mut WallAhead,
        metres: f32,
        speed: f32,
        reach: impl Fn(f32) -> (f32, f32),
    ) -> Vec<AheadStep> {
        let ds = speed / 40.0;
        let n = (metres / ds) as usize;
        (0..=n)
            .map(|k| {
                let (t, b) = reach(k as f32 * ds);
                let (top, bottom) = rings(t, b);
                w.step(&top, &bottom, 0.0, if k == 0 { 0.0 } else { ds }, speed)
            })
            .collect()
    }

    #[test]
    fn a_plain_tunnel_is_never_a_wall_at_any_speed() {
        for speed in [1.0, 3.0, 6.0] {
            let mut w = WallAhead::new(AheadConfig::default());
            // Ceiling 2 m, floor 1.4 m; a ceiling undulating by 0.2 m every 3 m.
            let steps = fly(&mut w, 60.0, speed, |s| (2.0 + 0.2 * (s * 2.1).sin(), 1.4));
            assert!(steps.iter().all(|s| !s.wall && !s.stop), "{speed} m/s");
            assert!((steps[10].free_m - 1.4).abs() < 1e-6);
        }
    }

    #[test]
    fn one_ring_closing_alone_is_no_wall() {
        // A floor ramp rising ahead: only the bottom ring closes.
        let mut w = WallAhead::new(AheadConfig::default());
        let steps = fly(&mut w, 3.0, 3.0, |s| (2.0, (1.8 - s).max(0.3)));
        assert!(steps.iter().all(|s| !s.wall));
    }

    #[test]
    fn an_end_cap_stops_in_time_at_3_mps_and_the_stop_holds_while_it_is_seen() {
        let c = AheadConfig::default();
        let mut w = WallAhead::new(c);
        // A 3 m tunnel capped at 20 m: both rings reach the cap once it is
        // nearer than 3 m.
        let cap = |s: f32| {
            let d = (20.0 - s).clamp(0.0, 3.0);
            (d, d)
        };
        let steps = fly(&mut w, 19.0, 3.0, cap);
        let first = steps.iter().position(|s| s.stop).expect("a stop");
        let at_m = first as f32 * 3.0 / 40.0;
        let braking = 9.0 / (2.0 * c.brake_mps2) + 3.0 * c.latency_s;
        let free = 20.0 - at_m;
        assert!(
            free - c.margin_m <= braking && free - c.margin_m > braking - 0.2,
            "{free}"
        );
        // Hovering where the run ended, the stop holds while the cap is seen,
        // and ends once the corridor opens.
        let last_m = steps.last().unwrap().free_m;
        let (top, bottom) = rings(last_m, last_m);
        for _ in 0..100 {
            assert!(w.step(&top, &bottom, 0.0, 0.0, 0.0).stop);
        }
        let open = w.step(&[[1.0, 1.5, 1.0]], &bottom, 0.0, 0.0, 0.0);
        assert!(!open.stop && !open.wall);
    }

    #[test]
    fn a_reach_that_grows_back_while_hovering_was_no_wall() {
        // Braking pitches the nose up: both rings meet the 2 m tunnel's
        // ceiling and floor nearer, 1.5 m → 0.5 m over the last metre flown.
        let mut w = WallAhead::new(AheadConfig::default());
        let steps = fly(&mut w, 1.0, 1.0, |s| {
            let d = 1.5 - s;
            (d, d)
        });
        assert!(steps.last().unwrap().stop, "taken for a wall");
        // Level again and hovering: the reach grows back to 1.4 m.
        let (top, bottom) = rings(0.9, 0.9);
        assert!(
            w.step(&top, &bottom, 0.0, 0.0, 0.0).stop,
            "0.4 m is within the cap's noise"
        );
        let (top, bottom) = rings(1.4, 1.4);
        let s = w.step(&top, &bottom, 0.0, 0.0, 0.0);
        assert!(!s.stop && !s.wall, "{s:?}");
        assert!(w.history.is_empty(), "the history starts again");
        // For the next metres no faster than stops within the reach.
        assert_eq!(s.sight_speed_mps, s.stoppable_mps);
        let steps = fly(&mut w, RELEASED_SIGHT_M + 0.5, 1.0, |_| (1.4, 1.4));
        assert!(steps[10].sight_speed_mps.is_finite());
        assert_eq!(steps.last().unwrap().sight_speed_mps, f32::INFINITY);
    }

    #[test]
    fn no_corridor_point_forgets_the_history_and_bad_inputs_are_zero() {
        let mut w = WallAhead::new(AheadConfig::default());
        fly(&mut w, 1.0, 3.0, |s| (2.0 - s, 2.0 - s));
        let s = w.step(&[[1.0, 1.5, 1.0]], &[[0.9, 0.0, -0.9]], 0.0, 0.075, 3.0);
        assert!(s.free_m.is_nan() && !s.wall);
        assert!(w.history.is_empty());
        assert_eq!(
            ring_reach_m(&[[-1.0, 0.0, 1.0], [0.01, 0.0, 0.0]], 0.5),
            f32::INFINITY
        );
    }

    #[test]
    fn in_an_ideal_tunnel_each_ring_reaches_the_wall_one_radius_ahead() {
        use crate::fusion::Fusion;
        use crate::synthetic::SyntheticTunnel;
        let scan = SyntheticTunnel::circle(2.0).scan();
        let mut cloud = crate::PointCloud::new();
        Fusion::new(&scan)
            .step(&scan, 0.0, 0.0, &mut cloud)
            .unwrap();
        let (top, bottom) = (
            ring_reach_m(cloud.top(), 0.5),
            ring_reach_m(cloud.bottom(), 0.5),
        );
        // The ring meets the wall 0.5 m aside at x = √(4 − 0.25) − 0.1 (the
        // optical centre 0.1 m off the axis).
        let expected = (4.0f32 - 0.25).sqrt() - 0.1;
        assert!((top - expected).abs() < 0.03, "top {top}");
        assert!((bottom - expected).abs() < 0.03, "bottom {bottom}");
    }

    #[test]
    fn the_sight_speed_stops_within_the_reach_and_is_zero_without_one() {
        let c = AheadConfig {
            sight_limited: true,
            ..AheadConfig::default()
        };
        let mut w = WallAhead::new(c);
        let (top, bottom) = rings(2.0, 1.5);
        let v = w.step(&top, &bottom, 0.0, 0.0, 3.0).sight_speed_mps;
        let braking = v * v / (2.0 * c.brake_mps2) + v * c.latency_s;
        assert!((braking - (1.5 - c.margin_m)).abs() < 1e-4, "{v} m/s");
        let s = w.step(&[], &bottom, 0.0, 0.0, 0.0);
        assert_eq!(s.sight_speed_mps, 0.0, "no reach: no speed");
        let (top, bottom) = rings(0.5, 0.5);
        assert_eq!(w.step(&top, &bottom, 0.0, 0.0, 0.0).sight_speed_mps, 0.0);
        let mut off = WallAhead::new(AheadConfig::default());
        assert_eq!(
            off.step(&top, &bottom, 0.0, 0.0, 0.0).sight_speed_mps,
            f32::INFINITY
        );
        // The speed that stops within the reach is given whatever the setting.
        let (top, bottom) = rings(2.0, 1.5);
        let off_step = off.step(&top, &bottom, 0.0, 0.0, 3.0);
        assert_eq!(off_step.stoppable_mps, v);
        assert_eq!(off.step(&[], &bottom, 0.0, 0.0, 0.0).stoppable_mps, 0.0);
    }

    #[test]
    fn a_reach_shortened_for_a_few_scans_keeps_the_sight_an_earlier_scan_had() {
        let mut w = WallAhead::new(AheadConfig::default());
        let stoppable = |w: &mut WallAhead, reach: f32, heading: f32, flown: f32| {
            let (top, bottom) = rings(reach, reach);
            w.step(&top, &bottom, heading, flown, 1.0).stoppable_mps
        };
        let v_2m = stoppable(&mut w, 2.0, 0.0, 0.0);
        // A pitch brings the top ring's reach to 0.8 m: the corridor seen free
        // to 2 m a scan before is still free to 2 m less the 0.1 m flown.
        let v = stoppable(&mut w, 0.8, 0.0, 0.1);
        assert!(v < v_2m && v > stoppable(&mut WallAhead::new(w.config), 1.85, 0.0, 0.0));
        // What was seen runs out metre for metre flown.
        for _ in 0..12 {
            stoppable(&mut w, 0.8, 0.0, 0.1);
        }
        let v_0_8m = stoppable(&mut WallAhead::new(w.config), 0.8, 0.0, 0.0);
        assert_eq!(stoppable(&mut w, 0.8, 0.0, 0.1), v_0_8m);
        // A turn of more than 10° forgets it: another corridor.
        stoppable(&mut w, 2.0, 0.0, 0.0);
        assert_eq!(stoppable(&mut w, 0.8, 0.2, 0.0), v_0_8m);
    }

    #[test]
    fn a_stop_holds_through_a_turn_while_the_wall_is_just_beyond_the_margin() {
        let mut w = WallAhead::new(AheadConfig::default());
        let steps = fly(&mut w, 1.6, 3.0, |s| (2.0 - s, 2.0 - s));
        assert!(steps.last().unwrap().stop);
        // The nose swings 20° before the wall 1.1 m ahead (0.4 m beyond the
        // margin): the stop holds.
        let (top, bottom) = rings(1.1, 1.1);
        let s = w.step(&top, &bottom, 0.35, 0.0, 0.0);
        assert!(s.stop && !s.wall, "{s:?}");
        // Turned toward a passage: the reach beyond the margin ends it.
        let (top, bottom) = rings(3.0, 3.0);
        assert!(!w.step(&top, &bottom, 0.7, 0.0, 0.0).stop);
    }

    #[test]
    fn turning_in_place_starts_the_history_again_and_is_no_wall() {
        let mut w = WallAhead::new(AheadConfig::default());
        fly(&mut w, 2.0, 3.0, |_| (2.0, 2.0));
        // Yawing toward a side wall while creeping: the reaches shorten, but
        // each 10° of turn starts the corridor's history again.
        for k in 0..60 {
            let d = 2.0 - 0.02 * k as f32;
            let (top, bottom) = rings(d, d);
            let s = w.step(&top, &bottom, 0.05 * k as f32, 0.01, 0.4);
            assert!(!s.wall, "turn step {k}");
        }
    }

    #[test]
    fn a_wall_seen_closing_is_remembered_through_a_nose_swinging_before_it() {
        let mut w = WallAhead::new(AheadConfig::default());
        // Closing from 4 m at 1 m/s: a wall, still beyond the braking distance.
        let steps = fly(&mut w, 1.0, 1.0, |s| (4.0 - s, 4.0 - s));
        let last = steps.last().unwrap();
        assert!(last.wall && !last.stop, "{last:?}");
        // The nose swings 15° each 0.1 m flown: every sample starts the
        // history again and no window judges the rings, but the wall seen
        // closing stops the UAV within the braking distance (0.275 m at
        // 1 m/s) plus the margin.
        let mut stopped_at_m = f32::NAN;
        for k in 1..=25 {
            let d = 3.0 - 0.1 * k as f32;
            let (top, bottom) = rings(d, d);
            let heading = if k % 2 == 0 { 0.0 } else { 0.26 };
            let s = w.step(&top, &bottom, heading, 0.1, 1.0);
            assert!(!s.wall, "{k}: {s:?}");
            if s.stop {
                stopped_at_m = d;
                break;
            }
        }
        assert!((0.85..0.98).contains(&stopped_at_m), "{stopped_at_m}");
    }

    #[test]
    fn a_remembered_wall_is_forgotten_once_a_window_judges_the_rings_open() {
        let mut w = WallAhead::new(AheadConfig::default());
        fly(&mut w, 1.0, 1.0, |s| (4.0 - s, 4.0 - s));
        // A bump, not a wall: the reach stays at 3 m for a window and more.
        fly(&mut w, 1.0, 1.0, |_| (3.0, 3.0));
        // At 6 m/s the braking distance (5.4 m) exceeds the room: only a
        // wall would stop it, and none is remembered.
        let steps = fly(&mut w, 0.5, 6.0, |_| (3.0, 3.0));
        assert!(steps.iter().all(|s| !s.stop && !s.wall));
    }

    #[test]
    fn disabled_never_stops() {
        let mut w = WallAhead::new(AheadConfig {
            enabled: false,
            ..AheadConfig::default()
        });
        let steps = fly(&mut w, 1.9, 3.0, |s| (2.0 - s, 2.0 - s));
        assert!(steps.iter().all(|s| !s.stop && !s.wall));
    }

    #[test]
    fn bounds_are_checked_by_key() {
        let bad = [
            AheadConfig {
                half_width_m: 0.0,
                ..Default::default()
            },
            AheadConfig {
                window_m: 9.0,
                ..Default::default()
            },
            AheadConfig {
                closing_slope: 1.5,
                ..Default::default()
            },
            AheadConfig {
                margin_m: 0.0,
                ..Default::default()
            },
            AheadConfig {
                brake_mps2: f32::NAN,
                ..Default::default()
            },
            AheadConfig {
                latency_s: -0.1,
                ..Default::default()
            },
        ];
        let keys: Vec<_> = bad.iter().map(|c| c.validate().unwrap_err().key).collect();
        assert_eq!(
            keys,
            [
                "half_width_m",
                "window_m",
                "closing_slope",
                "margin_m",
                "brake_mps2",
                "latency_s"
            ]
        );
        assert!(AheadConfig::default().validate().is_ok());
    }
}
