//! Roll and pitch from the IMU: a Mahony-style complementary filter on gyro +
//! accelerometer, or the inclinometer when the IMU provides one (paper, "Roll
//! and Pitch").
//!
//! In flight the accelerometer measures specific force (gravity *and* the
//! vehicle's own acceleration), so its correction is applied only while
//! |a| is within [`AttitudeConfig::accel_gate_mps2`] of g, with the
//! proportional gain `kp`; between those moments the gyro carries the
//! estimate. Yaw is integrated but never corrected (nothing observes it here);
//! it is reported as the gyro's heading, a short-horizon reference only.
//!
//! The inclinometer, when the IMU carries one, is the more precise source,
//! but a sensor field that steers the vehicle is never taken on trust. Its
//! roll and pitch are used only when they are finite, within
//! [`AttitudeConfig::inclinometer_max_rad`] of level (no tunnel flight tilts
//! further; beyond it the scans could not be stabilized anyway) and each
//! within [`AttitudeConfig::inclinometer_gate_rad`] of the filter's own
//! gyro-propagated prediction for this sample
//! ([`AttitudeConfig::inclinometer_acquire_rad`] of the accelerometer's tilt
//! on a sample that (re)initialises the filter). Then they are the reported
//! attitude, and they correct the filter in place of the accelerometer, with
//! the same gain `kp`; the filter is never overwritten by them. Otherwise the
//! reading is refused and counted ([`AttitudeFilter::inclinometer_rejections`])
//! and the filter's estimate is reported. One IMU period of gyro integration
//! moves the prediction by far less than the gate, so a jump or garbage is
//! refused at once; a reading that sticks (or drifts) while the gyro turns
//! is refused once the gyro has carried the filter a gate away from it,
//! which it does for any rate above `kp × gate` (0.2 rad/s by default). A
//! drift slower than that is not detected; the tilt bound caps its effect.
//!
//! Time only moves forward: a sample stamped at or before the previous one is
//! refused and counted ([`AttitudeFilter::stamp_rejections`]) — it never
//! resets the filter, whatever it says. A gap forward longer than
//! `max_dt_s` is not integrated across: the filter starts again from the
//! accelerometer. A source that really restarted (a new publisher, whose
//! clock began again) is announced by the transport, not guessed from
//! stamps: [`AttitudeFilter::restart`]. Against the frame clock
//! ([`AttitudeFilter::update_at`]) a sample stamped more than `max_dt_s`
//! ahead is refused too, so one stamp from the future cannot refuse every
//! later sample. A gyro reading beyond [`AttitudeConfig::max_rate_radps`]
//! (the sensor's full scale) is refused: integrated, it would turn the
//! gyro's heading for good.
//!
//! ```
//! use tunnel_ipc::ImuSample;
//! use tunnel_tasks::attitude::{AttitudeConfig, AttitudeFilter};
//! let mut f = AttitudeFilter::new(AttitudeConfig::default());
//! let imu = ImuSample {
//!     seq: 0, stamp_ns: 0, gyro_radps: [0.0; 3], accel_mps2: [0.0, 0.0, 9.81],
//!     inclinometer_rad: [0.0; 2], inclinometer_valid: 0, _pad: [0; 7],
//! };
//! let est = f.update(&imu);
//! assert!(est.valid && est.roll_rad.abs() < 1e-6 && est.pitch_rad.abs() < 1e-6);
//! ```

use crate::angle::wrap_pi;
use crate::key_error::{KeyError, within};
use nalgebra::{UnitQuaternion, Vector3};
use tunnel_ipc::ImuSample;

/// Standard gravity, m/s².
pub const GRAVITY_MPS2: f32 = 9.806_65;

/// Gains and guards of the [`AttitudeFilter`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeConfig {
    /// Proportional gain of the accelerometer correction, rad/s per unit of
    /// direction error (2.0: roll/pitch errors decay with a ~0.5 s time constant).
    pub kp: f32,
    /// Integral gain of the gyro-bias estimate, rad/s² per unit of direction
    /// error (small against kp², so the bias loop adds only a tiny slow mode).
    pub ki: f32,
    /// The accelerometer corrects only while | |a| − g | is below this, m/s².
    pub accel_gate_mps2: f32,
    /// A time step longer than this (or ≤ 0) is not integrated, s.
    pub max_dt_s: f32,
    /// Bound on the estimated gyro bias per axis, rad/s.
    pub max_bias_radps: f32,
    /// A gyro reading beyond this on any axis is refused, rad/s: the gyro's
    /// full scale. No airframe turns that fast; one such reading integrated
    /// would turn the gyro's heading for good (nothing corrects yaw).
    pub max_rate_radps: f32,
    /// An inclinometer roll or pitch beyond this (in magnitude) is refused, rad.
    pub inclinometer_max_rad: f32,
    /// An inclinometer roll or pitch farther than this from the
    /// gyro-propagated estimate is refused, rad.
    pub inclinometer_gate_rad: f32,
    /// On a sample that (re)initialises the filter, an inclinometer roll or
    /// pitch farther than this from the accelerometer's tilt is refused, rad
    /// (wider than the gate: the accelerometer also sees the vehicle's own
    /// acceleration).
    pub inclinometer_acquire_rad: f32,
}

impl Default for AttitudeConfig {
    fn default() -> Self {
        Self {
            kp: 2.0,
            ki: 0.01,
            accel_gate_mps2: 1.5,
            max_dt_s: 0.1,
            max_bias_radps: 0.1,
            // 2000 °/s, the usual MEMS full scale; the yaw-rate limit is 2.5 rad/s.
            max_rate_radps: 35.0,
            // 40°: far beyond any tunnel manoeuvre (≈ 10° in the tightest bend at 3 m/s).
            inclinometer_max_rad: 0.7,
            // ≈ 6°: one IMU period (5 ms) of gyro integration at the 2.5 rad/s
            // yaw-rate limit moves the estimate by 0.0125 rad.
            inclinometer_gate_rad: 0.1,
            // 20°: covers the tilt of a 2 m/s² acceleration the accelerometer cannot tell from gravity.
            inclinometer_acquire_rad: 0.35,
        }
    }
}

impl AttitudeConfig {
    /// Checks every gain and guard is in range. Upper bounds: `kp` ≤ 50 /s
    /// (a 20 ms time constant, about the IMU period; beyond it the correction
    /// oscillates), `ki` ≤ 1 /s² (the bias loop stays slow against kp),
    /// `accel_gate_mps2` ≤ g/2 (a wider gate trusts the accelerometer while
    /// it mostly sees the vehicle's own acceleration), `max_dt_s` ≤ 0.5 s
    /// (longer gyro integration is no estimate), `max_bias_radps` ≤ 0.5 rad/s
    /// (beyond any MEMS gyro's bias), `max_rate_radps` within [1, 100] rad/s
    /// (from a fraction of a turn a second to beyond any gyro's full scale),
    /// tilt bound ≤ 80° (Euler angles degrade near 90°), gate < acquisition
    /// gate ≤ tilt bound.
    pub fn validate(&self) -> Result<(), KeyError> {
        let err = |key, why| Err(KeyError::new("attitude", key, why));
        if !within(self.kp, 0.0, 50.0) || self.kp == 0.0 {
            return err("kp", "must be within (0, 50] rad/s");
        }
        if !within(self.ki, 0.0, 1.0) {
            return err("ki", "must be within [0, 1] rad/s²");
        }
        if !within(self.accel_gate_mps2, 0.0, GRAVITY_MPS2 / 2.0) || self.accel_gate_mps2 == 0.0 {
            return err("accel_gate_mps2", "must be within (0, g/2] m/s²");
        }
        if !within(self.max_dt_s, 0.001, 0.5) {
            return err("max_dt_s", "must be within [0.001, 0.5] s");
        }
        if !within(self.max_bias_radps, 0.0, 0.5) {
            return err("max_bias_radps", "must be within [0, 0.5] rad/s");
        }
        if !within(self.max_rate_radps, 1.0, 100.0) {
            return err("max_rate_radps", "must be within [1, 100] rad/s");
        }
        if !within(self.inclinometer_max_rad, 0.05, 80f32.to_radians()) {
            return err(
                "inclinometer_max_rad",
                "must be within [0.05, 1.396] rad (80°)",
            );
        }
        if !within(
            self.inclinometer_acquire_rad,
            0.001,
            self.inclinometer_max_rad,
        ) {
            return err(
                "inclinometer_acquire_rad",
                "must be within [0.001 rad, inclinometer_max_rad]",
            );
        }
        if !within(
            self.inclinometer_gate_rad,
            0.001,
            self.inclinometer_acquire_rad,
        ) {
            return err(
                "inclinometer_gate_rad",
                "must be within [0.001 rad, inclinometer_acquire_rad]",
            );
        }
        Ok(())
    }
}

/// Where the latest estimate came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AttitudeSource {
    /// No good sample yet.
    None,
    /// The inclinometer of the IMU.
    Inclinometer,
    /// Gyro integration corrected by the accelerometer.
    GyroAccel,
    /// Gyro integration only (accelerometer gated out: |a| far from g).
    GyroOnly,
    /// Initialised from the accelerometer alone (first sample or after a gap).
    AccelInit,
}

/// Roll and pitch of the body, as the stabilization needs them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeEstimate {
    /// Roll φ, rad (R = Rz(ψ)·Ry(θ)·Rx(φ)).
    pub roll_rad: f32,
    /// Pitch θ, rad.
    pub pitch_rad: f32,
    /// Yaw ψ integrated from the gyro since the filter started, rad, wrapped
    /// to (−π, π]: never corrected, so it drifts with the residual gyro bias.
    /// A short-horizon heading reference ([`crate::forward`]), never the yaw
    /// in the world.
    pub gyro_yaw_rad: f32,
    /// False when this sample could not be used (non-finite values, time
    /// going backwards, no sample yet): the angles are then the last good ones.
    pub valid: bool,
    /// What produced the angles.
    pub source: AttitudeSource,
}

/// Mahony-style complementary filter; all state is inline (no allocation).
#[derive(Debug, Clone)]
pub struct AttitudeFilter {
    config: AttitudeConfig,
    q: UnitQuaternion<f32>,
    bias: Vector3<f32>,
    body_rate_radps: Vector3<f32>,
    last_stamp_ns: Option<u64>,
    last: AttitudeEstimate,
    inclinometer_rejections: u64,
    stamp_rejections: u64,
}

impl AttitudeFilter {
    /// A filter with no estimate yet (the first usable sample initialises it).
    pub fn new(config: AttitudeConfig) -> Self {
        Self {
            config,
            q: UnitQuaternion::identity(),
            bias: Vector3::zeros(),
            body_rate_radps: Vector3::zeros(),
            last_stamp_ns: None,
            last: AttitudeEstimate {
                roll_rad: 0.0,
                pitch_rad: 0.0,
                gyro_yaw_rad: 0.0,
                valid: false,
                source: AttitudeSource::None,
            },
            inclinometer_rejections: 0,
            stamp_rejections: 0,
        }
    }

    /// The last estimate (without consuming a sample).
    pub fn estimate(&self) -> AttitudeEstimate {
        self.last
    }

    /// The body's angular rate at the last usable sample, rad/s (body frame,
    /// FLU): the gyro with the estimated bias taken out; zero before the first.
    /// The fusion task de-skews each beam of a sweep by it.
    pub fn body_rate_radps(&self) -> [f32; 3] {
        self.body_rate_radps.into()
    }

    /// Inclinometer readings refused so far (non-finite, beyond the tilt
    /// bound, or outside the gate around the filter's estimate).
    pub fn inclinometer_rejections(&self) -> u64 {
        self.inclinometer_rejections
    }

    /// Samples refused so far for a stamp at or before the previous one.
    pub fn stamp_rejections(&self) -> u64 {
        self.stamp_rejections
    }

    /// The IMU source restarted (the transport saw a new publisher, whose
    /// clock began again): forget its stamps and estimate, so its next usable
    /// sample initialises the filter. The rejection counts are kept.
    pub fn restart(&mut self) {
        *self = Self {
            inclinometer_rejections: self.inclinometer_rejections,
            stamp_rejections: self.stamp_rejections,
            ..Self::new(self.config)
        };
    }

    /// As [`AttitudeFilter::update`], judging the stamp against the frame
    /// clock `now_ns` too: a sample stamped more than `max_dt_s` after it is
    /// refused and counted like a stamp going back. Stored, it would put
    /// every later sample before it and so refuse the IMU for good.
    pub fn update_at(&mut self, imu: &ImuSample, now_ns: u64) -> AttitudeEstimate {
        let ahead_s = imu.stamp_ns.saturating_sub(now_ns) as f64 * 1e-9;
        if ahead_s > f64::from(self.config.max_dt_s) {
            self.stamp_rejections = self.stamp_rejections.saturating_add(1);
            return self.invalid();
        }
        self.update(imu)
    }

    /// Consumes one IMU sample and returns roll and pitch. Never panics: a
    /// sample with non-finite gyro or accelerometer values, a gyro reading
    /// beyond `max_rate_radps`, or a stamp not after the previous one, leaves
    /// the state untouched and returns the last estimate with `valid =
    /// false`. The inclinometer is used only through its gate (module doc).
    pub fn update(&mut self, imu: &ImuSample) -> AttitudeEstimate {
        if self.last_stamp_ns.is_some_and(|t| imu.stamp_ns <= t) {
            self.stamp_rejections = self.stamp_rejections.saturating_add(1);
            return self.invalid();
        }
        let claimed = (imu.inclinometer_valid == 1).then_some(imu.inclinometer_rad);
        let gyro = Vector3::from(imu.gyro_radps);
        let accel = Vector3::from(imu.accel_mps2);
        let finite = gyro.iter().chain(accel.iter()).all(|v| v.is_finite());
        if !finite || gyro.amax() > self.config.max_rate_radps {
            self.count_rejection(claimed.is_some());
            return self.invalid();
        }
        let dt_s = self
            .last_stamp_ns
            .map(|t| imu.stamp_ns.saturating_sub(t) as f64 * 1e-9)
            .unwrap_or(0.0) as f32;
        let a_norm = accel.norm();
        let accel_ok = (a_norm - GRAVITY_MPS2).abs() <= self.config.accel_gate_mps2;
        let dt_ok = dt_s > 0.0 && dt_s <= self.config.max_dt_s;
        let stepped = if !dt_ok || self.last.source == AttitudeSource::None {
            self.initialise(accel, accel_ok, claimed)
        } else {
            self.integrate(gyro, accel, accel_ok, dt_s, claimed)
        };
        let Some((q, source, inclinometer)) = stepped else {
            self.count_rejection(claimed.is_some());
            return self.invalid();
        };
        self.q = q;
        self.body_rate_radps = gyro - self.bias;
        self.last_stamp_ns = Some(imu.stamp_ns);
        match inclinometer {
            Some([roll, pitch]) => self.publish_angles(roll, pitch, AttitudeSource::Inclinometer),
            None => {
                self.count_rejection(claimed.is_some());
                self.publish(source)
            }
        }
    }

    /// Counts a claimed inclinometer reading that was not used.
    fn count_rejection(&mut self, claimed: bool) {
        if claimed {
            self.inclinometer_rejections = self.inclinometer_rejections.saturating_add(1);
        }
    }

    /// The inclinometer's roll and pitch, if finite, within the tilt bound and
    /// each within `gate_rad` of the estimate `q`.
    fn gated(
        &self,
        claimed: Option<[f32; 2]>,
        q: &UnitQuaternion<f32>,
        gate_rad: f32,
    ) -> Option<[f32; 2]> {
        let [roll, pitch] = claimed?;
        let bound = self.config.inclinometer_max_rad;
        let in_bound = |a: f32| a.is_finite() && a.abs() <= bound;
        let (est_roll, est_pitch, _) = q.euler_angles();
        let near = |a: f32, b: f32| wrap_pi(a - b).abs() <= gate_rad;
        (in_bound(roll) && in_bound(pitch) && near(roll, est_roll) && near(pitch, est_pitch))
            .then_some([roll, pitch])
    }

    /// First sample, or a gap forward too long to integrate across: the
    /// accelerometer's tilt (the inclinometer's, if it agrees with it within
    /// the acquisition gate); without a usable accelerometer the previous
    /// attitude is kept (`None` before any estimate).
    fn initialise(
        &self,
        accel: Vector3<f32>,
        accel_ok: bool,
        claimed: Option<[f32; 2]>,
    ) -> Option<(UnitQuaternion<f32>, AttitudeSource, Option<[f32; 2]>)> {
        let (_, _, yaw) = self.q.euler_angles();
        if !accel_ok {
            if self.last.source == AttitudeSource::None {
                return None;
            }
            // Keep the previous attitude; just resynchronise the clock.
            return Some((self.q, AttitudeSource::GyroOnly, None));
        }
        let roll = accel.y.atan2(accel.z);
        let pitch = (-accel.x).atan2((accel.y * accel.y + accel.z * accel.z).sqrt());
        let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
        match self.gated(claimed, &q, self.config.inclinometer_acquire_rad) {
            Some([r, p]) => Some((
                UnitQuaternion::from_euler_angles(r, p, yaw),
                AttitudeSource::AccelInit,
                Some([r, p]),
            )),
            None => Some((q, AttitudeSource::AccelInit, None)),
        }
    }

    /// One gyro step of `dt_s`, corrected towards the measured "up": the
    /// inclinometer's when it passes the gate around the gyro-only
    /// prediction, else the accelerometer's when |a| is near g.
    fn integrate(
        &mut self,
        gyro: Vector3<f32>,
        accel: Vector3<f32>,
        accel_ok: bool,
        dt_s: f32,
        claimed: Option<[f32; 2]>,
    ) -> Option<(UnitQuaternion<f32>, AttitudeSource, Option<[f32; 2]>)> {
        let omega = gyro - self.bias;
        let predicted_q = self.q * UnitQuaternion::from_scaled_axis(omega * dt_s);
        let inclinometer = self.gated(claimed, &predicted_q, self.config.inclinometer_gate_rad);
        let measured_up = match inclinometer {
            Some([roll, pitch]) => Some(
                UnitQuaternion::from_euler_angles(roll, pitch, 0.0)
                    .inverse_transform_vector(&Vector3::z()),
            ),
            None if accel_ok => Some(accel / accel.norm()),
            None => None,
        };
        let mut omega = omega;
        let mut bias = self.bias;
        let source = if let Some(measured) = measured_up {
            // Measured "up" direction vs. the estimate's up in the body frame.
            let predicted = self.q.inverse_transform_vector(&Vector3::z());
            let error = measured.cross(&predicted);
            let bound = self.config.max_bias_radps;
            bias -= error * (self.config.ki * dt_s);
            bias = bias.map(|b| b.clamp(-bound, bound));
            omega += error * self.config.kp;
            AttitudeSource::GyroAccel
        } else {
            AttitudeSource::GyroOnly
        };
        let q = self.q * UnitQuaternion::from_scaled_axis(omega * dt_s);
        if !q.coords.iter().all(|v| v.is_finite()) {
            return None;
        }
        self.bias = bias;
        Some((q, source, inclinometer))
    }

    fn publish_angles(
        &mut self,
        roll_rad: f32,
        pitch_rad: f32,
        source: AttitudeSource,
    ) -> AttitudeEstimate {
        let (_, _, gyro_yaw_rad) = self.q.euler_angles();
        self.last = AttitudeEstimate {
            roll_rad,
            pitch_rad,
            gyro_yaw_rad,
            valid: true,
            source,
        };
        self.last
    }

    fn publish(&mut self, source: AttitudeSource) -> AttitudeEstimate {
        let (roll, pitch, _) = self.q.euler_angles();
        self.publish_angles(roll, pitch, source)
    }

    fn invalid(&self) -> AttitudeEstimate {
        AttitudeEstimate {
            valid: false,
            ..self.last
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn imu(stamp_ns: u64, gyro: [f32; 3], accel: [f32; 3]) -> ImuSample {
        ImuSample {
            seq: 0,
            stamp_ns,
            gyro_radps: gyro,
            accel_mps2: accel,
            inclinometer_rad: [0.0; 2],
            inclinometer_valid: 0,
            _pad: [0; 7],
        }
    }

    /// Specific force at rest for a body with roll φ and pitch θ: R^T·(0,0,g).
    fn rest_accel(roll: f32, pitch: f32) -> [f32; 3] {
        let q = UnitQuaternion::from_euler_angles(roll, pitch, 0.3);
        let a = q.inverse_transform_vector(&Vector3::new(0.0, 0.0, GRAVITY_MPS2));
        [a.x, a.y, a.z]
    }

    /// 11 s of samples at a static tilt, every 10 ms: the filter tracks it.
    fn tracking(tilt: [f32; 3]) -> AttitudeFilter {
        let mut f = AttitudeFilter::new(AttitudeConfig::default());
        for k in 0..=1000u64 {
            f.update(&imu(1_000_000_000 + k * 10_000_000, [0.0; 3], tilt));
        }
        assert!(f.estimate().valid);
        f
    }

    fn with_inclinometer(mut s: ImuSample, roll: f32, pitch: f32) -> ImuSample {
        s.inclinometer_valid = 1;
        s.inclinometer_rad = [roll, pitch];
        s
    }

    #[test]
    fn the_gyro_yaw_integrates_a_turn_and_the_accelerometer_leaves_it_alone() {
        let mut f = AttitudeFilter::new(AttitudeConfig::default());
        let level = [0.0, 0.0, GRAVITY_MPS2];
        // 2 s at 0.5 rad/s about the vertical, every 5 ms.
        for k in 0..=400u64 {
            f.update(&imu(1_000_000_000 + k * 5_000_000, [0.0, 0.0, 0.5], level));
        }
        let e = f.estimate();
        assert!((e.gyro_yaw_rad - 1.0).abs() < 1e-3, "{e:?}");
        // Held still for 2 s: the correction of roll and pitch does not move it.
        for k in 401..=800u64 {
            f.update(&imu(1_000_000_000 + k * 5_000_000, [0.0; 3], level));
        }
        assert!((f.estimate().gyro_yaw_rad - 1.0).abs() < 1e-3);
    }

    #[test]
    fn a_gyro_reading_beyond_full_scale_is_refused_and_does_not_turn_the_yaw() {
        let level = [0.0, 0.0, GRAVITY_MPS2];
        let mut f = tracking(level);
        let yaw = f.estimate().gyro_yaw_rad;
        // One bit flip's worth: 600 rad/s for 10 ms would turn the yaw by 6 rad.
        assert!(
            !f.update(&imu(11_010_000_000, [0.0, 0.0, 600.0], level))
                .valid
        );
        assert!(
            !f.update(&imu(11_020_000_000, [-36.0, 0.0, 0.0], level))
                .valid
        );
        let at_scale = f.update(&imu(11_030_000_000, [0.0, 0.0, 0.0], level));
        assert!(at_scale.valid && (at_scale.gyro_yaw_rad - yaw).abs() < 1e-6);
        let turning = f.update(&imu(11_040_000_000, [0.0, 0.0, 35.0], level));
        assert!(turning.valid, "full scale itself is a reading");
    }

    #[test]
    fn a_stamp_far_ahead_of_the_frame_clock_is_refused_and_the_next_on_time_taken() {
        let level = [0.0, 0.0, GRAVITY_MPS2];
        let mut f = tracking(level);
        let now_ns = 11_010_000_000;
        for stamp_ns in [
            u64::MAX - 1,
            now_ns + 3_600_000_000_000,
            now_ns + 101_000_000,
        ] {
            assert!(!f.update_at(&imu(stamp_ns, [0.0; 3], level), now_ns).valid);
        }
        assert_eq!(f.stamp_rejections(), 3);
        // A whole max_dt_s ahead is still a sample; the ones after it follow on.
        assert!(
            f.update_at(&imu(now_ns + 100_000_000, [0.0; 3], level), now_ns)
                .valid
        );
        for k in 1..=10u64 {
            let stamp_ns = now_ns + 100_000_000 + k * 10_000_000;
            assert!(
                f.update_at(&imu(stamp_ns, [0.0; 3], level), stamp_ns).valid,
                "{k}"
            );
        }
    }

    #[test]
    fn a_stamp_going_back_is_refused_however_far_and_never_resets_the_filter() {
        let tilt = rest_accel(0.1, 0.05);
        let mut f = tracking(tilt);
        let before = f.estimate();
        assert!((before.roll_rad - 0.1).abs() < 2e-3, "{before:?}");
        let level = [0.0, 0.0, GRAVITY_MPS2];
        // 10 ms back, 10 s back, and back to the very start of time: each
        // refused, and a level sample does not become the attitude.
        for stamp_ns in [10_990_000_000, 1_000_000_000, 0] {
            let e = f.update(&imu(stamp_ns, [0.0; 3], level));
            assert!(!e.valid, "stamp {stamp_ns}");
            assert_eq!(
                (e.roll_rad, e.pitch_rad),
                (before.roll_rad, before.pitch_rad)
            );
        }
        // The same stamp again is not news either.
        assert!(!f.update(&imu(11_000_000_000, [0.0; 3], tilt)).valid);
        assert_eq!(f.stamp_rejections(), 4);
        // Time going on is taken up where it was.
        let next = f.update(&imu(11_010_000_000, [0.0; 3], tilt));
        assert!(next.valid && next.source == AttitudeSource::GyroAccel);
        assert!((next.roll_rad - before.roll_rad).abs() < 1e-3);
    }

    #[test]
    fn a_restarted_source_is_taken_up_only_when_announced() {
        let mut f = tracking(rest_accel(0.1, 0.05));
        let level = [0.0, 0.0, GRAVITY_MPS2];
        assert!(!f.update(&imu(1_000_000_000, [0.0; 3], level)).valid);
        f.restart();
        let first = f.update(&imu(1_000_000_000, [0.0; 3], level));
        assert!(first.valid);
        assert_eq!(first.source, AttitudeSource::AccelInit);
        assert!(first.roll_rad.abs() < 1e-6 && first.pitch_rad.abs() < 1e-6);
        assert!(f.update(&imu(1_010_000_000, [0.0; 3], level)).valid);
        assert_eq!(f.stamp_rejections(), 1, "the count survives the restart");
    }

    #[test]
    fn a_long_gap_forward_starts_again_from_the_accelerometer() {
        let mut f = tracking(rest_accel(0.1, 0.05));
        // 0.2 s later (max_dt_s = 0.1 s), rolling fast: not integrated across.
        let e = f.update(&imu(11_200_000_000, [5.0, 0.0, 0.0], rest_accel(-0.2, 0.0)));
        assert!(e.valid);
        assert_eq!(e.source, AttitudeSource::AccelInit);
        assert!((e.roll_rad + 0.2).abs() < 1e-4, "{e:?}");
    }

    #[test]
    fn an_inclinometer_beyond_the_tilt_bound_is_refused_and_counted() {
        let mut f = tracking(rest_accel(0.0, 0.0));
        for (roll, pitch) in [
            (1.2, 0.0),
            (0.0, -0.9),
            (f32::NAN, 0.0),
            (0.0, f32::INFINITY),
        ] {
            let s = with_inclinometer(
                imu(11_010_000_000, [0.0; 3], rest_accel(0.0, 0.0)),
                roll,
                pitch,
            );
            let mut f = f.clone();
            let e = f.update(&s);
            assert!(e.valid, "the filter's own estimate flies");
            assert_eq!(e.source, AttitudeSource::GyroAccel, "({roll}, {pitch})");
            assert!(e.roll_rad.abs() < 1e-3 && e.pitch_rad.abs() < 1e-3, "{e:?}");
            assert_eq!(f.inclinometer_rejections(), 1);
        }
        // Within the bound and the gate: taken.
        let s = with_inclinometer(
            imu(11_010_000_000, [0.0; 3], rest_accel(0.0, 0.0)),
            0.05,
            -0.04,
        );
        let e = f.update(&s);
        assert_eq!(e.source, AttitudeSource::Inclinometer);
        assert!((e.roll_rad - 0.05).abs() < 1e-5 && (e.pitch_rad + 0.04).abs() < 1e-5);
        assert_eq!(f.inclinometer_rejections(), 0);
    }

    #[test]
    fn an_inclinometer_far_from_the_gyro_estimate_is_refused() {
        let mut f = tracking(rest_accel(0.0, 0.0));
        // Level and still by gyro and accelerometer; the inclinometer claims
        // 0.3 rad of roll (inside the 0.7 rad bound, outside the 0.1 rad gate).
        let mut stamp = 11_000_000_000;
        for _ in 0..50 {
            stamp += 5_000_000;
            let s = with_inclinometer(imu(stamp, [0.0; 3], rest_accel(0.0, 0.0)), 0.3, 0.0);
            let e = f.update(&s);
            assert_eq!(e.source, AttitudeSource::GyroAccel);
            assert!(e.roll_rad.abs() < 1e-3, "{e:?}");
        }
        assert_eq!(f.inclinometer_rejections(), 50);
    }

    #[test]
    fn the_inclinometer_is_followed_through_a_roll_but_not_when_it_sticks() {
        let mut f = AttitudeFilter::new(AttitudeConfig::default());
        f.update(&imu(0, [0.0; 3], [0.0, 0.0, GRAVITY_MPS2]));
        // Rolling at 0.5 rad/s for 0.4 s with the accelerometer gated out
        // (2 g): the inclinometer reports the true roll and is taken.
        let mut e = f.estimate();
        for k in 1..=80u64 {
            let roll = 0.5 * k as f32 * 0.005;
            let s = with_inclinometer(
                imu(k * 5_000_000, [0.5, 0.0, 0.0], [0.0, 0.0, 19.6]),
                roll,
                0.0,
            );
            e = f.update(&s);
            assert_eq!(e.source, AttitudeSource::Inclinometer, "sample {k}");
        }
        assert!((e.roll_rad - 0.2).abs() < 1e-5, "{e:?}");
        // It sticks at 0.2 rad while the gyro goes on rolling: taken while
        // within the gate, refused once the gyro estimate is 0.1 rad away.
        let mut refused_at = None;
        for k in 81..=200u64 {
            let s = with_inclinometer(
                imu(k * 5_000_000, [0.5, 0.0, 0.0], [0.0, 0.0, 19.6]),
                0.2,
                0.0,
            );
            e = f.update(&s);
            if e.source != AttitudeSource::Inclinometer && refused_at.is_none() {
                refused_at = Some(k);
            }
        }
        let k = refused_at.expect("a stuck inclinometer is refused");
        assert!(k <= 81 + 60, "refused at sample {k}");
        assert!(e.roll_rad > 0.25, "the gyro carries on: {e:?}");
        assert!(f.inclinometer_rejections() > 70);
    }

    #[test]
    fn config_errors_name_the_key() {
        assert!(AttitudeConfig::default().validate().is_ok());
        let d = AttitudeConfig::default();
        for (bad, key) in [
            (AttitudeConfig { kp: f32::NAN, ..d }, "kp"),
            (AttitudeConfig { kp: 0.0, ..d }, "kp"),
            (AttitudeConfig { kp: 500.0, ..d }, "kp"),
            (AttitudeConfig { ki: -1.0, ..d }, "ki"),
            (
                AttitudeConfig {
                    accel_gate_mps2: 20.0,
                    ..d
                },
                "accel_gate_mps2",
            ),
            (
                AttitudeConfig {
                    max_dt_s: -1.0,
                    ..d
                },
                "max_dt_s",
            ),
            (
                AttitudeConfig {
                    max_dt_s: 10.0,
                    ..d
                },
                "max_dt_s",
            ),
            (
                AttitudeConfig {
                    max_bias_radps: f32::INFINITY,
                    ..d
                },
                "max_bias_radps",
            ),
            (
                AttitudeConfig {
                    inclinometer_max_rad: 1.6,
                    ..d
                },
                "inclinometer_max_rad",
            ),
            (
                AttitudeConfig {
                    inclinometer_acquire_rad: 0.9,
                    ..d
                },
                "inclinometer_acquire_rad",
            ),
            (
                AttitudeConfig {
                    inclinometer_gate_rad: 0.5,
                    ..d
                },
                "inclinometer_gate_rad",
            ),
            (
                AttitudeConfig {
                    inclinometer_gate_rad: f32::NAN,
                    ..d
                },
                "inclinometer_gate_rad",
            ),
        ] {
            let e = bad.validate().unwrap_err();
            assert_eq!(e.key, key, "{bad:?}");
            assert!(e.to_string().starts_with(&format!("attitude.{key}: ")));
        }
    }

    #[test]
    fn converges_to_static_tilt_from_a_wrong_start() {
        let mut f = AttitudeFilter::new(AttitudeConfig::default());
        f.update(&imu(0, [0.0; 3], [0.0, 0.0, GRAVITY_MPS2]));
        let (roll, pitch) = (0.2, -0.15);
        let mut est = f.estimate();
        for k in 1..=600 {
            est = f.update(&imu(k * 10_000_000, [0.0; 3], rest_accel(roll, pitch)));
        }
        assert!(est.valid);
        assert!((est.roll_rad - roll).abs() < 2e-3, "{est:?}");
        assert!((est.pitch_rad - pitch).abs() < 2e-3, "{est:?}");
    }

    #[test]
    fn gyro_carries_the_estimate_when_accel_is_gated_out() {
        let mut f = AttitudeFilter::new(AttitudeConfig::default());
        f.update(&imu(0, [0.0; 3], [0.0, 0.0, GRAVITY_MPS2]));
        // Rolling at 0.5 rad/s for 0.4 s while the accelerometer reads 2 g.
        let mut est = f.estimate();
        for k in 1..=40 {
            est = f.update(&imu(k * 10_000_000, [0.5, 0.0, 0.0], [0.0, 0.0, 19.6]));
        }
        assert_eq!(est.source, AttitudeSource::GyroOnly);
        assert!((est.roll_rad - 0.2).abs() < 1e-3, "{est:?}");
    }

    #[test]
    fn nan_and_backward_time_keep_the_last_good_estimate() {
        let mut f = AttitudeFilter::new(AttitudeConfig::default());
        let good = f.update(&imu(1_000, [0.0; 3], rest_accel(0.1, 0.05)));
        assert!(good.valid);
        let bad = f.update(&imu(2_000, [f32::NAN, 0.0, 0.0], [0.0, 0.0, 9.8]));
        assert!(!bad.valid);
        assert_eq!(
            (bad.roll_rad, bad.pitch_rad),
            (good.roll_rad, good.pitch_rad)
        );
        let back = f.update(&imu(500, [0.0; 3], [0.0, 0.0, 9.8]));
        assert!(!back.valid);
        let again = f.update(&imu(3_000, [0.0; 3], rest_accel(0.1, 0.05)));
        assert!(again.valid && again.roll_rad.is_finite());
    }

    #[test]
    fn inclinometer_wins_when_valid() {
        let mut f = AttitudeFilter::new(AttitudeConfig::default());
        let mut s = imu(10, [0.0; 3], [0.0, 0.0, GRAVITY_MPS2]);
        s.inclinometer_valid = 1;
        s.inclinometer_rad = [0.3, -0.2];
        let est = f.update(&s);
        assert_eq!(est.source, AttitudeSource::Inclinometer);
        assert!((est.roll_rad - 0.3).abs() < 1e-5 && (est.pitch_rad + 0.2).abs() < 1e-5);
    }
}
