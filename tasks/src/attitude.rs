//! Roll and pitch from the IMU: a Mahony-style complementary filter on gyro +
//! accelerometer, or the inclinometer when the IMU provides one (paper, "Roll
//! and Pitch").
//!
//! In flight the accelerometer measures specific force (gravity *and* the
//! vehicle's own acceleration), so its correction is applied only while
//! |a| is within [`AttitudeConfig::accel_gate_mps2`] of g, with the
//! proportional gain `kp`; between those moments the gyro carries the
//! estimate. Yaw is integrated but never corrected (nothing observes it here);
//! only roll and pitch are reported.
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

use nalgebra::{UnitQuaternion, Vector3};
use tunnel_ipc::ImuSample;

/// Standard gravity, m/s².
pub const GRAVITY_MPS2: f32 = 9.806_65;

/// A sample stamped this much before the previous one means its source
/// restarted (its clock began again), not a late sample, ns (1 s).
pub const SOURCE_RESTART_NS: u64 = 1_000_000_000;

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
}

impl Default for AttitudeConfig {
    fn default() -> Self {
        Self {
            kp: 2.0,
            ki: 0.01,
            accel_gate_mps2: 1.5,
            max_dt_s: 0.1,
            max_bias_radps: 0.1,
        }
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
    last_stamp_ns: Option<u64>,
    last: AttitudeEstimate,
}

impl AttitudeFilter {
    /// A filter with no estimate yet (the first usable sample initialises it).
    pub fn new(config: AttitudeConfig) -> Self {
        Self {
            config,
            q: UnitQuaternion::identity(),
            bias: Vector3::zeros(),
            last_stamp_ns: None,
            last: AttitudeEstimate {
                roll_rad: 0.0,
                pitch_rad: 0.0,
                valid: false,
                source: AttitudeSource::None,
            },
        }
    }

    /// The last estimate (without consuming a sample).
    pub fn estimate(&self) -> AttitudeEstimate {
        self.last
    }

    /// Consumes one IMU sample and returns roll and pitch. Never panics: a
    /// sample with non-finite values, or a stamp not after the previous one,
    /// leaves the state untouched and returns the last estimate with
    /// `valid = false`. A stamp more than [`SOURCE_RESTART_NS`] before the
    /// previous one is a restarted source (a plant or IMU driver started
    /// again, its clock with it): the filter starts over from that sample.
    pub fn update(&mut self, imu: &ImuSample) -> AttitudeEstimate {
        let gyro = Vector3::from(imu.gyro_radps);
        let accel = Vector3::from(imu.accel_mps2);
        if self
            .last_stamp_ns
            .is_some_and(|t| imu.stamp_ns.saturating_add(SOURCE_RESTART_NS) < t)
        {
            *self = Self::new(self.config);
        }
        let fresh = self.last_stamp_ns.is_none_or(|t| imu.stamp_ns > t);
        if !fresh {
            return self.invalid();
        }
        let dt_s = self
            .last_stamp_ns
            .map(|t| (imu.stamp_ns - t) as f64 * 1e-9)
            .unwrap_or(0.0) as f32;

        if imu.inclinometer_valid == 1 {
            let [roll, pitch] = imu.inclinometer_rad;
            if roll.is_finite() && pitch.is_finite() {
                let (_, _, yaw) = self.q.euler_angles();
                self.q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
                self.last_stamp_ns = Some(imu.stamp_ns);
                return self.publish(AttitudeSource::Inclinometer);
            }
        }
        if !gyro.iter().chain(accel.iter()).all(|v| v.is_finite()) {
            return self.invalid();
        }
        let a_norm = accel.norm();
        let accel_ok = (a_norm - GRAVITY_MPS2).abs() <= self.config.accel_gate_mps2;
        let dt_ok = dt_s > 0.0 && dt_s <= self.config.max_dt_s;

        if !dt_ok || self.last.source == AttitudeSource::None {
            // First sample, or a gap too long to integrate across.
            if !accel_ok {
                if self.last.source == AttitudeSource::None {
                    return self.invalid();
                }
                // Keep the previous attitude; just resynchronise the clock.
                self.last_stamp_ns = Some(imu.stamp_ns);
                return self.publish(AttitudeSource::GyroOnly);
            }
            let roll = accel.y.atan2(accel.z);
            let pitch = (-accel.x).atan2((accel.y * accel.y + accel.z * accel.z).sqrt());
            let (_, _, yaw) = self.q.euler_angles();
            self.q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
            self.last_stamp_ns = Some(imu.stamp_ns);
            return self.publish(AttitudeSource::AccelInit);
        }

        let mut omega = gyro - self.bias;
        let source = if accel_ok {
            // Measured "up" direction vs. the estimate's up in the body frame.
            let measured = accel / a_norm;
            let predicted = self.q.inverse_transform_vector(&Vector3::z());
            let error = measured.cross(&predicted);
            let bound = self.config.max_bias_radps;
            self.bias -= error * (self.config.ki * dt_s);
            self.bias = self.bias.map(|b| b.clamp(-bound, bound));
            omega += error * self.config.kp;
            AttitudeSource::GyroAccel
        } else {
            AttitudeSource::GyroOnly
        };
        let dq = UnitQuaternion::from_scaled_axis(omega * dt_s);
        let q = self.q * dq;
        if !q.coords.iter().all(|v| v.is_finite()) {
            return self.invalid();
        }
        self.q = q;
        self.last_stamp_ns = Some(imu.stamp_ns);
        self.publish(source)
    }

    fn publish(&mut self, source: AttitudeSource) -> AttitudeEstimate {
        let (roll, pitch, _) = self.q.euler_angles();
        self.last = AttitudeEstimate {
            roll_rad: roll,
            pitch_rad: pitch,
            valid: true,
            source,
        };
        self.last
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

    #[test]
    fn a_late_sample_is_rejected_and_a_restarted_source_is_taken_up_again() {
        let mut f = AttitudeFilter::new(AttitudeConfig::default());
        let tilt = rest_accel(0.1, 0.05);
        for k in 0..=1000u64 {
            assert!(
                f.update(&imu(1_000_000_000 + k * 10_000_000, [0.0; 3], tilt))
                    .valid
                    || k == 0
            );
        }
        // 11 s of stamps so far. A sample from 10 ms ago is late: rejected.
        assert!(!f.update(&imu(10_990_000_000, [0.0; 3], tilt)).valid);
        // Exactly the restart gap back is still a late sample.
        assert!(
            !f.update(&imu(11_000_000_000 - SOURCE_RESTART_NS, [0.0; 3], tilt))
                .valid
        );
        // The source started again with its clock: taken up, and it goes on.
        let level = [0.0, 0.0, GRAVITY_MPS2];
        let first = f.update(&imu(1_000_000_000, [0.0; 3], level));
        assert!(first.valid);
        assert_eq!(first.source, AttitudeSource::AccelInit);
        assert!(first.roll_rad.abs() < 1e-6 && first.pitch_rad.abs() < 1e-6);
        assert!(f.update(&imu(1_010_000_000, [0.0; 3], level)).valid);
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
