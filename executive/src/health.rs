//! The watchdog: decides Nominal / Degraded / Hover every frame from what the
//! frame observed, with the reason recorded (docs/DESIGN.md, "Health and fallback").
//!
//! Hover reasons (stale or missing scan, a LiDAR missing from the pair, stale IMU, repeated overrun or a
//! late release, invalid
//! estimate, too few points, free radius below the UAV half span, a scan
//! declaring other sensors) stop the vehicle at once. Degraded reasons (CNN
//! and geometric ψd disagreeing, a scan outside the envelope) make it fly on
//! at vmin. After the last bad frame the watchdog waits for
//! `recovery_frames` good frames, flying Degraded, before it returns to Nominal.
//!
//! ```
//! use tunnel_executive::health::{FrameObservation, HealthConfig, Watchdog};
//! use tunnel_ipc::{Mode, Reason};
//! let mut w = Watchdog::new(HealthConfig::default());
//! let good = FrameObservation::good();
//! assert_eq!(w.update(&good).mode, Mode::Degraded); // startup: recovering first
//! let stale = FrameObservation { scan_fresh: false, ..good };
//! for _ in 0..10 { w.update(&stale); }
//! assert!(w.update(&stale).reason.contains(Reason::STALE_SCAN));
//! ```

use tunnel_ipc::{Mode, Reason};
use tunnel_tasks::key_error::KeyError;

/// Thresholds of the watchdog.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HealthConfig {
    /// Frames in a row without a new scan before Hover. A 40 Hz LiDAR under a
    /// 60 Hz frame leaves at most one frame without a new scan, so ≥ 2.
    pub stale_scan_frames: u32,
    /// Frames in a row without a new IMU sample before Hover.
    pub stale_imu_frames: u32,
    /// Oldest scan the frame takes, ms: time-triggered, its stamp against
    /// the frame clock; lock-step, against the previous scan's stamp
    /// ([`crate::freshness`]).
    pub max_scan_age_ms: f32,
    /// Time-triggered on SCHED_FIFO: a frame released more than this many
    /// frame periods late was held off its CPU (a higher-priority thread, the
    /// platform): Hover (OVERRUN) at once, until `recovery_frames` frames in a
    /// row are released on time. Within 0.1..=1 (later than one period, the
    /// frame has missed its deadline).
    pub max_release_lateness_periods: f32,
    /// Consecutive frames a task's CPU time may exceed its budget before Hover.
    pub overrun_frames: u32,
    /// Fewer valid LiDAR points than this is Hover.
    pub min_points: u32,
    /// |ψd(CNN) − ψd(geometric)| above this is Degraded, rad.
    pub disagree_rad: f32,
    /// Good frames needed after the last bad one to return to Nominal.
    pub recovery_frames: u32,
    /// The UAV's half span, m: a free radius rc below it is Hover (while
    /// turning into a chosen branch, no forward speed: [`HealthConfig::narrow`]).
    pub half_span_m: f32,
    /// Forward speed while Degraded, m/s (paper's vmin).
    pub degraded_speed_mps: f32,
}

impl Default for HealthConfig {
    fn default() -> Self {
        Self {
            stale_scan_frames: 2,
            stale_imu_frames: 3,
            max_scan_age_ms: 100.0,
            max_release_lateness_periods: 0.5,
            overrun_frames: 3,
            min_points: 100,
            disagree_rad: 0.35,
            recovery_frames: 10,
            half_span_m: 0.4,
            degraded_speed_mps: 1.0,
        }
    }
}

impl HealthConfig {
    /// Circle C's radius `rc_m` leaves the UAV no room: below the half span.
    /// Hover, except while the frame turns into a chosen branch: then no
    /// forward speed, the yaw and the centring going on (Degraded), since at a
    /// fork's septum the section across the branch's heading is narrow until
    /// the nose has turned to it.
    pub fn narrow(&self, rc_m: f32) -> bool {
        rc_m.is_finite() && rc_m < self.half_span_m
    }

    /// `max_release_lateness_periods` in ns, for frames of `period_ns`.
    pub fn max_release_lateness_ns(&self, period_ns: u64) -> u64 {
        (f64::from(self.max_release_lateness_periods) * period_ns as f64) as u64
    }

    /// `max_scan_age_ms` in ns.
    pub fn max_scan_age_ns(&self) -> u64 {
        (f64::from(self.max_scan_age_ms) * 1e6) as u64
    }

    /// Checks every threshold is in range. The upper bounds keep every check
    /// able to trip: `stale_scan_frames`, `stale_imu_frames` and
    /// `overrun_frames` ≤ 30 (0.5 s at 60 Hz: a dead sensor or a starved
    /// frame must stop the vehicle within half a second); `disagree_rad` ≤
    /// π/4 (a CNN 45° off steers into the wall of a 1 m tunnel within a
    /// second at 3 m/s; beyond it the cross-check could never engage in
    /// time); `recovery_frames` within 1..=600 (at least one good frame
    /// before Nominal, at most 10 s at 60 Hz); `half_span_m` ≤ 5 m (no
    /// airframe of this class is wider; a larger one would hover in every
    /// tunnel); `degraded_speed_mps` finite and > 0 (at 0 a Degraded frame, such
    /// as every frame of a heading held at the start, never moves; its bound by vmax is
    /// checked with `[control]`); `max_scan_age_ms` ≤ 1000 (above 1 s a
    /// frozen sensor flies a second on old walls).
    pub fn validate(&self) -> Result<(), KeyError> {
        let err = |key, why| Err(KeyError::new("health", key, why));
        if !(2..=30).contains(&self.stale_scan_frames) {
            return err(
                "stale_scan_frames",
                "must be within 2..=30 (a 40 Hz LiDAR skips one 60 Hz frame; 30 = 0.5 s at 60 Hz)",
            );
        }
        if !(1..=30).contains(&self.stale_imu_frames) {
            return err("stale_imu_frames", "must be within 1..=30 (0.5 s at 60 Hz)");
        }
        if !(1..=30).contains(&self.overrun_frames) {
            return err("overrun_frames", "must be within 1..=30 (0.5 s at 60 Hz)");
        }
        if self.min_points < 3 {
            return err("min_points", "must be at least 3 (a polygon)");
        }
        if !(self.disagree_rad.is_finite()
            && self.disagree_rad > 0.0
            && self.disagree_rad <= core::f32::consts::FRAC_PI_4)
        {
            return err("disagree_rad", "must be within (0, π/4] rad");
        }
        if !(1..=600).contains(&self.recovery_frames) {
            return err("recovery_frames", "must be within 1..=600 (10 s at 60 Hz)");
        }
        if !(self.half_span_m.is_finite() && self.half_span_m > 0.0 && self.half_span_m <= 5.0) {
            return err("half_span_m", "must be within (0, 5] m");
        }
        if !(self.degraded_speed_mps.is_finite() && self.degraded_speed_mps > 0.0) {
            return err("degraded_speed_mps", "must be a speed > 0 in m/s");
        }
        if !(self.max_release_lateness_periods >= 0.1 && self.max_release_lateness_periods <= 1.0) {
            return err(
                "max_release_lateness_periods",
                "must be within 0.1..=1 frame periods (later than one, a frame missed its deadline)",
            );
        }
        if !(self.max_scan_age_ms >= 1.0 && self.max_scan_age_ms <= 1000.0) {
            return err("max_scan_age_ms", "must be within 1..=1000 ms");
        }
        Ok(())
    }
}

/// What one frame saw, as far as health is concerned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameObservation {
    /// A scan newer than the previous frame's arrived.
    pub scan_fresh: bool,
    /// A new scan arrived with an implausible stamp (not used).
    pub scan_stale_stamp: bool,
    /// No pair of sweeps can be formed although a LiDAR speaks
    /// ([`crate::pairing`]).
    pub lidar_missing: bool,
    /// The flight-controller bridge reports the autopilot's heartbeat lost.
    pub fc_link_lost: bool,
    /// The frame was released later than `max_release_lateness_periods`
    /// (time-triggered on SCHED_FIFO only).
    pub late_release: bool,
    /// An IMU sample newer than the previous frame's arrived.
    pub imu_fresh: bool,
    /// Some task's CPU time exceeded its budget, or the frame's wall time
    /// the frame budget, this frame.
    pub overrun: bool,
    /// Every estimate (attitude, ψd, circle C) is finite and valid.
    pub estimates_valid: bool,
    /// Valid LiDAR points after fusion.
    pub valid_points: u32,
    /// |ψd(CNN) − ψd(geometric)|, rad; NaN when one of them did not run.
    pub disagreement_rad: f32,
    /// Radius rc of circle C, m (NaN when the section failed).
    pub radius_m: f32,
    /// The scan is outside the envelope for an estimator in use
    /// ([`crate::envelope`]).
    pub outside_envelope: bool,
    /// The scan declares other sensors than the configuration's.
    pub implausible_scan: bool,
    /// The forward guard refused the scan's ψd (the frame steers along the
    /// heading of travel).
    pub heading_held: bool,
    /// A wall across the passage lies within the braking distance.
    pub wall_ahead: bool,
    /// The frame steers into a chosen side branch (a wall ahead then only
    /// stops forward flight, so the nose can turn to the branch).
    pub turning_into_branch: bool,
    /// The wall ahead was seen with circle C's centre outside the rings'
    /// corridor: it may stand beside the passage (a chamber's far wall by its
    /// exit), so it only stops forward flight while the UAV centres on C.
    pub wall_beside_passage: bool,
}

impl FrameObservation {
    /// A frame with nothing wrong (fresh data, 720 points, a 2 m free radius).
    pub fn good() -> Self {
        Self {
            scan_fresh: true,
            scan_stale_stamp: false,
            lidar_missing: false,
            fc_link_lost: false,
            late_release: false,
            imu_fresh: true,
            overrun: false,
            estimates_valid: true,
            valid_points: 720,
            disagreement_rad: 0.0,
            radius_m: 2.0,
            outside_envelope: false,
            implausible_scan: false,
            heading_held: false,
            wall_ahead: false,
            turning_into_branch: false,
            wall_beside_passage: false,
        }
    }

    /// A wall ahead stops forward flight only (Degraded) rather than the UAV
    /// (Hover): while the nose turns into a branch, or while it centres on a
    /// passage the wall stands beside.
    fn wall_stops_forward_only(&self) -> bool {
        self.turning_into_branch || self.wall_beside_passage
    }
}

/// The watchdog's decision for one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decision {
    /// Mode to command.
    pub mode: Mode,
    /// Why (empty when Nominal).
    pub reason: Reason,
    /// True when mode or reason changed this frame (log it).
    pub changed: bool,
}

/// The watchdog state machine. Fixed-size state, no allocation.
#[derive(Debug, Clone)]
pub struct Watchdog {
    config: HealthConfig,
    frames_without_scan: u32,
    frames_without_imu: u32,
    consecutive_overruns: u32,
    max_consecutive_overruns: u32,
    late_hold_frames: u32,
    good_frames: u32,
    seen_scan: bool,
    seen_imu: bool,
    last: Decision,
}

impl Watchdog {
    /// A watchdog that starts in Hover for reason STARTUP.
    pub fn new(config: HealthConfig) -> Self {
        Self {
            config,
            frames_without_scan: 0,
            frames_without_imu: 0,
            consecutive_overruns: 0,
            max_consecutive_overruns: 0,
            late_hold_frames: 0,
            good_frames: 0,
            seen_scan: false,
            seen_imu: false,
            last: Decision {
                mode: Mode::Hover,
                reason: Reason::STARTUP,
                changed: false,
            },
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &HealthConfig {
        &self.config
    }

    /// The longest run of consecutive frames with an overrun (any task over
    /// its budget, or the frame over its own) so far: what is compared with
    /// `overrun_frames`.
    pub fn max_consecutive_overrun_frames(&self) -> u32 {
        self.max_consecutive_overruns
    }

    /// The previous frame's decision.
    pub fn last(&self) -> Decision {
        self.last
    }

    /// Decides this frame's mode.
    pub fn update(&mut self, o: &FrameObservation) -> Decision {
        self.count(o);
        let hover = self.timing_reasons(o) | self.estimate_reasons(o);
        let degrade = self.degrade_reasons(o);
        self.decide(hover, degrade)
    }

    /// Counts this frame: what was ever seen, the frames since fresh data,
    /// the run of overruns, and the hold after a late release
    /// (`recovery_frames` on-time frames).
    fn count(&mut self, o: &FrameObservation) {
        self.seen_scan |= o.scan_fresh;
        self.seen_imu |= o.imu_fresh;
        self.frames_without_scan = if o.scan_fresh {
            0
        } else {
            self.frames_without_scan.saturating_add(1)
        };
        self.frames_without_imu = if o.imu_fresh {
            0
        } else {
            self.frames_without_imu.saturating_add(1)
        };
        self.consecutive_overruns = if o.overrun {
            self.consecutive_overruns.saturating_add(1)
        } else {
            0
        };
        self.max_consecutive_overruns =
            self.max_consecutive_overruns.max(self.consecutive_overruns);
        self.late_hold_frames = if o.late_release {
            self.config.recovery_frames
        } else {
            self.late_hold_frames.saturating_sub(1)
        };
    }

    /// The Hover reasons of the inputs and of time: startup, stale or
    /// missing data, a lost flight-controller link, overruns and late
    /// releases.
    fn timing_reasons(&self, o: &FrameObservation) -> Reason {
        let c = &self.config;
        let mut hover = Reason::NONE;
        if !self.seen_scan || !self.seen_imu {
            hover |= Reason::STARTUP;
        }
        if (self.seen_scan && self.frames_without_scan >= c.stale_scan_frames) || o.scan_stale_stamp
        {
            hover |= Reason::STALE_SCAN;
        }
        if o.lidar_missing {
            hover |= Reason::LIDAR_MISSING;
        }
        if o.fc_link_lost {
            hover |= Reason::FC_LINK_LOST;
        }
        if self.seen_imu && self.frames_without_imu >= c.stale_imu_frames {
            hover |= Reason::STALE_IMU;
        }
        if self.consecutive_overruns >= c.overrun_frames
            || o.late_release
            || self.late_hold_frames > 0
        {
            hover |= Reason::OVERRUN;
        }
        hover
    }

    /// The Hover reasons of the scan's estimates. Estimates of a frame
    /// without fresh data are last frame's: they are judged only once a scan
    /// has been seen.
    fn estimate_reasons(&self, o: &FrameObservation) -> Reason {
        let c = &self.config;
        let mut hover = Reason::NONE;
        if !self.seen_scan {
            return hover;
        }
        if !o.estimates_valid || !o.radius_m.is_finite() {
            hover |= Reason::INVALID_ESTIMATE;
        }
        if o.valid_points < c.min_points {
            hover |= Reason::TOO_FEW_POINTS;
        }
        if c.narrow(o.radius_m) && !o.turning_into_branch {
            hover |= Reason::NARROW;
        }
        if o.implausible_scan {
            hover |= Reason::IMPLAUSIBLE_SCAN;
        }
        if o.wall_ahead && !o.wall_stops_forward_only() {
            hover |= Reason::WALL_AHEAD;
        }
        hover
    }

    /// The Degraded reasons: the estimators disagreeing, a scan outside the
    /// envelope, a held heading, a narrow section met while turning into a
    /// branch, and a wall met then or beside the passage.
    fn degrade_reasons(&self, o: &FrameObservation) -> Reason {
        let c = &self.config;
        let mut degrade = Reason::NONE;
        // NaN (one estimator absent or invalid) compares false: no
        // disagreement claimed — the envelope judges that case.
        if o.disagreement_rad > c.disagree_rad {
            degrade |= Reason::ESTIMATOR_DISAGREE;
        }
        if !self.seen_scan {
            return degrade;
        }
        if o.outside_envelope {
            degrade |= Reason::ENVELOPE;
        }
        if o.heading_held {
            degrade |= Reason::HEADING_HELD;
        }
        if o.wall_ahead && o.wall_stops_forward_only() {
            degrade |= Reason::WALL_AHEAD;
        }
        if c.narrow(o.radius_m) && o.turning_into_branch {
            degrade |= Reason::NARROW;
        }
        degrade
    }

    /// The mode of this frame's reasons: Hover on any Hover reason, Degraded
    /// on any other, then Degraded (RECOVERING) for `recovery_frames` good
    /// frames before Nominal.
    fn decide(&mut self, hover: Reason, degrade: Reason) -> Decision {
        let decision = if !hover.is_empty() {
            self.good_frames = 0;
            (Mode::Hover, hover | degrade)
        } else if !degrade.is_empty() {
            self.good_frames = 0;
            (Mode::Degraded, degrade)
        } else if self.good_frames < self.config.recovery_frames {
            self.good_frames += 1;
            (Mode::Degraded, Reason::RECOVERING)
        } else {
            (Mode::Nominal, Reason::NONE)
        };
        let changed = decision.0 != self.last.mode || decision.1 != self.last.reason;
        self.last = Decision {
            mode: decision.0,
            reason: decision.1,
            changed,
        };
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> HealthConfig {
        HealthConfig {
            recovery_frames: 3,
            ..HealthConfig::default()
        }
    }

    fn run(w: &mut Watchdog, o: FrameObservation, n: usize) -> Decision {
        let mut d = w.last();
        for _ in 0..n {
            d = w.update(&o);
        }
        d
    }

    #[test]
    fn starts_in_hover_then_recovers_to_nominal() {
        let mut w = Watchdog::new(cfg());
        assert_eq!(w.last().mode, Mode::Hover);
        let d = w.update(&FrameObservation::good());
        assert_eq!((d.mode, d.reason), (Mode::Degraded, Reason::RECOVERING));
        assert!(d.changed);
        let d = run(&mut w, FrameObservation::good(), 2);
        assert_eq!(d.mode, Mode::Degraded);
        let d = w.update(&FrameObservation::good());
        assert_eq!((d.mode, d.reason), (Mode::Nominal, Reason::NONE));
        assert!(d.changed);
        assert!(!w.update(&FrameObservation::good()).changed);
    }

    #[test]
    fn no_data_yet_is_startup_hover() {
        let mut w = Watchdog::new(cfg());
        let nothing = FrameObservation {
            scan_fresh: false,
            imu_fresh: false,
            ..FrameObservation::good()
        };
        let d = run(&mut w, nothing, 20);
        assert_eq!((d.mode, d.reason), (Mode::Hover, Reason::STARTUP));
    }

    #[test]
    fn a_slower_lidar_does_not_trip_the_stale_scan_watchdog() {
        // 40 Hz scans under a 60 Hz frame: fresh, fresh, missing, repeating.
        let mut w = Watchdog::new(cfg());
        for k in 0..600 {
            let o = FrameObservation {
                scan_fresh: k % 3 != 2,
                ..FrameObservation::good()
            };
            let d = w.update(&o);
            assert!(!d.reason.contains(Reason::STALE_SCAN), "frame {k}");
        }
        assert_eq!(w.last().mode, Mode::Nominal);
    }

    #[test]
    fn stale_scan_hovers_after_n_frames_and_recovers_after_m() {
        let c = cfg();
        let mut w = Watchdog::new(c);
        run(&mut w, FrameObservation::good(), 10);
        let stale = FrameObservation {
            scan_fresh: false,
            ..FrameObservation::good()
        };
        for k in 1..c.stale_scan_frames {
            assert_eq!(w.update(&stale).mode, Mode::Nominal, "frame {k}");
        }
        let d = w.update(&stale);
        assert_eq!((d.mode, d.reason), (Mode::Hover, Reason::STALE_SCAN));
        let d = w.update(&FrameObservation::good());
        assert_eq!((d.mode, d.reason), (Mode::Degraded, Reason::RECOVERING));
        let d = run(&mut w, FrameObservation::good(), c.recovery_frames as usize);
        assert_eq!(d.mode, Mode::Nominal);
    }

    #[test]
    fn stale_imu_hovers() {
        let mut w = Watchdog::new(cfg());
        run(&mut w, FrameObservation::good(), 10);
        let o = FrameObservation {
            imu_fresh: false,
            ..FrameObservation::good()
        };
        let d = run(&mut w, o, 3);
        assert!(d.reason.contains(Reason::STALE_IMU) && d.mode == Mode::Hover);
    }

    #[test]
    fn a_lost_flight_controller_link_hovers_while_it_lasts() {
        let mut w = Watchdog::new(cfg());
        run(&mut w, FrameObservation::good(), 10);
        let lost = FrameObservation {
            fc_link_lost: true,
            ..FrameObservation::good()
        };
        let d = run(&mut w, lost, 1);
        assert_eq!((d.mode, d.reason), (Mode::Hover, Reason::FC_LINK_LOST));
        let d = run(&mut w, FrameObservation::good(), 1);
        assert!(d.mode != Mode::Nominal && d.reason.contains(Reason::RECOVERING));
    }

    #[test]
    fn overrun_needs_k_consecutive_frames() {
        let mut w = Watchdog::new(cfg());
        run(&mut w, FrameObservation::good(), 10);
        let over = FrameObservation {
            overrun: true,
            ..FrameObservation::good()
        };
        // Alternating overruns never reach K consecutive.
        for _ in 0..20 {
            assert_eq!(w.update(&over).mode, Mode::Nominal);
            assert_eq!(w.update(&FrameObservation::good()).mode, Mode::Nominal);
        }
        assert_eq!(w.max_consecutive_overrun_frames(), 1);
        let d = run(&mut w, over, 3);
        assert_eq!((d.mode, d.reason), (Mode::Hover, Reason::OVERRUN));
        assert_eq!(w.max_consecutive_overrun_frames(), 3);
    }

    #[test]
    fn a_late_release_hovers_at_once_until_enough_frames_are_on_time() {
        let c = cfg();
        let mut w = Watchdog::new(c);
        run(&mut w, FrameObservation::good(), 10);
        let late = FrameObservation {
            late_release: true,
            ..FrameObservation::good()
        };
        let d = w.update(&late);
        assert_eq!((d.mode, d.reason), (Mode::Hover, Reason::OVERRUN));
        // On-time frames between late ones keep it in Hover.
        for _ in 0..5 {
            assert_eq!(w.update(&FrameObservation::good()).mode, Mode::Hover);
            assert_eq!(w.update(&late).mode, Mode::Hover);
        }
        for k in 1..c.recovery_frames {
            let d = w.update(&FrameObservation::good());
            assert_eq!((d.mode, d.reason), (Mode::Hover, Reason::OVERRUN), "{k}");
        }
        let d = w.update(&FrameObservation::good());
        assert_eq!((d.mode, d.reason), (Mode::Degraded, Reason::RECOVERING));
    }

    #[test]
    fn each_bad_estimate_has_its_reason() {
        let cases = [
            (
                FrameObservation {
                    estimates_valid: false,
                    ..FrameObservation::good()
                },
                Reason::INVALID_ESTIMATE,
                Mode::Hover,
            ),
            (
                FrameObservation {
                    radius_m: f32::NAN,
                    ..FrameObservation::good()
                },
                Reason::INVALID_ESTIMATE,
                Mode::Hover,
            ),
            (
                FrameObservation {
                    valid_points: 10,
                    ..FrameObservation::good()
                },
                Reason::TOO_FEW_POINTS,
                Mode::Hover,
            ),
            (
                FrameObservation {
                    radius_m: 0.3,
                    ..FrameObservation::good()
                },
                Reason::NARROW,
                Mode::Hover,
            ),
            (
                FrameObservation {
                    disagreement_rad: 0.5,
                    ..FrameObservation::good()
                },
                Reason::ESTIMATOR_DISAGREE,
                Mode::Degraded,
            ),
            (
                FrameObservation {
                    outside_envelope: true,
                    ..FrameObservation::good()
                },
                Reason::ENVELOPE,
                Mode::Degraded,
            ),
            (
                FrameObservation {
                    heading_held: true,
                    ..FrameObservation::good()
                },
                Reason::HEADING_HELD,
                Mode::Degraded,
            ),
            (
                FrameObservation {
                    wall_ahead: true,
                    ..FrameObservation::good()
                },
                Reason::WALL_AHEAD,
                Mode::Hover,
            ),
            (
                FrameObservation {
                    wall_ahead: true,
                    turning_into_branch: true,
                    ..FrameObservation::good()
                },
                Reason::WALL_AHEAD,
                Mode::Degraded,
            ),
            (
                FrameObservation {
                    wall_ahead: true,
                    wall_beside_passage: true,
                    ..FrameObservation::good()
                },
                Reason::WALL_AHEAD,
                Mode::Degraded,
            ),
            (
                FrameObservation {
                    radius_m: 0.3,
                    turning_into_branch: true,
                    ..FrameObservation::good()
                },
                Reason::NARROW,
                Mode::Degraded,
            ),
            (
                FrameObservation {
                    implausible_scan: true,
                    ..FrameObservation::good()
                },
                Reason::IMPLAUSIBLE_SCAN,
                Mode::Hover,
            ),
        ];
        for (o, reason, mode) in cases {
            let mut w = Watchdog::new(cfg());
            run(&mut w, FrameObservation::good(), 10);
            let d = w.update(&o);
            assert_eq!((d.mode, d.reason), (mode, reason), "{o:?}");
        }
    }

    #[test]
    fn config_errors_name_the_key() {
        let bad = HealthConfig {
            stale_scan_frames: 1,
            ..HealthConfig::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .starts_with("health.stale_scan_frames")
        );
        let bad = HealthConfig {
            half_span_m: f32::NAN,
            ..HealthConfig::default()
        };
        assert_eq!(bad.validate().unwrap_err().key, "half_span_m");
        assert!(HealthConfig::default().validate().is_ok());
    }
}
