//! The autopilot's ATTITUDE and HIGHRES_IMU as one [`ImuSample`] in the body frame FLU.
//!
//! HIGHRES_IMU gives the gyro (rad/s) and the specific force (m/s², −9.81 on z at rest)
//! in FRD; FRD → FLU keeps x and negates y and z. ATTITUDE gives roll φ and pitch θ of the
//! autopilot's estimate in NED/FRD; in FLU roll keeps its sign and pitch changes it (nose
//! up is +θ in FRD, −θ in FLU). That roll and pitch is the sample's inclinometer reading
//! (see DESIGN.md, "One frame": the executive gates it against its own filter), valid
//! only when the newest ATTITUDE is at most `max_attitude_age_ms` from the IMU reading
//! on the autopilot's clock. One sample is made per HIGHRES_IMU, stamped on the
//! companion's clock by [`BootClock`].

use crate::convert::clock::BootClock;
use mavlink::dialects::common::{ATTITUDE_DATA, HIGHRES_IMU_DATA};
use tunnel_ipc::{ImuSample, Zeroed};

/// Roll and pitch (FLU) of the newest ATTITUDE, at autopilot time `time_boot_ms`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tilt {
    time_boot_ms: u32,
    roll_rad: f32,
    pitch_rad: f32,
}

/// Turns ATTITUDE and HIGHRES_IMU messages into IMU samples.
#[derive(Debug, Clone)]
pub struct ImuAssembler {
    clock: BootClock,
    tilt: Option<Tilt>,
    max_attitude_age_ms: u32,
    seq: u64,
    refused: u64,
}

impl ImuAssembler {
    /// An assembler that pairs an IMU reading with an ATTITUDE at most
    /// `max_attitude_age_ms` apart, and stamps at most `max_lag_ns` before receipt.
    pub fn new(max_attitude_age_ms: u32, max_lag_ns: u64) -> Self {
        Self {
            clock: BootClock::new(max_lag_ns),
            tilt: None,
            max_attitude_age_ms,
            seq: 0,
            refused: 0,
        }
    }

    /// Keeps the roll and pitch of an ATTITUDE (a non-finite one is dropped).
    pub fn on_attitude(&mut self, d: &ATTITUDE_DATA) {
        self.tilt = (d.roll.is_finite() && d.pitch.is_finite()).then_some(Tilt {
            time_boot_ms: d.time_boot_ms,
            roll_rad: d.roll,
            pitch_rad: -d.pitch,
        });
    }

    /// The sample of a HIGHRES_IMU received at companion time `recv_ns`; `None` (and
    /// counted) when its gyro or accelerometer is not finite.
    pub fn on_highres_imu(&mut self, d: &HIGHRES_IMU_DATA, recv_ns: u64) -> Option<ImuSample> {
        let gyro = [d.xgyro, -d.ygyro, -d.zgyro];
        let accel = [d.xacc, -d.yacc, -d.zacc];
        if !gyro.iter().chain(&accel).all(|x| x.is_finite()) {
            self.refused += 1;
            return None;
        }
        let mut s = ImuSample::zeroed();
        self.seq += 1;
        s.seq = self.seq;
        s.stamp_ns = self
            .clock
            .stamp_ns(d.time_usec.saturating_mul(1_000), recv_ns);
        s.gyro_radps = gyro;
        s.accel_mps2 = accel;
        let imu_ms = d.time_usec / 1_000;
        if let Some(t) = self.tilt
            && imu_ms.abs_diff(u64::from(t.time_boot_ms)) <= u64::from(self.max_attitude_age_ms)
        {
            s.inclinometer_rad = [t.roll_rad, t.pitch_rad];
            s.inclinometer_valid = 1;
        }
        Some(s)
    }

    /// HIGHRES_IMU messages refused for non-finite numbers.
    pub fn refused(&self) -> u64 {
        self.refused
    }

    /// Stamps with the TIMESYNC offset (companion minus autopilot, ns) from now on.
    pub fn set_sync_offset(&mut self, offset_ns: i128) {
        self.clock.set_sync_offset(offset_ns);
    }

    /// Restarts of the autopilot's clock seen.
    pub fn clock_restarts(&self) -> u64 {
        self.clock.restarts()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn imu(time_usec: u64) -> HIGHRES_IMU_DATA {
        HIGHRES_IMU_DATA {
            time_usec,
            xacc: 0.5,
            yacc: 0.25,
            zacc: -9.81,
            xgyro: 0.1,
            ygyro: 0.2,
            zgyro: 0.3,
            ..HIGHRES_IMU_DATA::DEFAULT
        }
    }

    #[test]
    fn frd_becomes_flu_and_gravity_points_up() {
        let mut a = ImuAssembler::new(50, 20_000_000);
        let s = a.on_highres_imu(&imu(1_000_000), 5_000_000_000).unwrap();
        assert_eq!(s.gyro_radps, [0.1, -0.2, -0.3]);
        assert_eq!(s.accel_mps2, [0.5, -0.25, 9.81]);
        assert_eq!(s.inclinometer_valid, 0, "no ATTITUDE yet");
        assert_eq!((s.seq, s.stamp_ns), (1, 5_000_000_000));
    }

    #[test]
    fn attitude_is_the_inclinometer_with_flu_pitch_when_recent() {
        let mut a = ImuAssembler::new(50, 20_000_000);
        a.on_attitude(&ATTITUDE_DATA {
            time_boot_ms: 1_000,
            roll: 0.2,
            pitch: 0.1, // nose up in FRD
            ..ATTITUDE_DATA::DEFAULT
        });
        let s = a.on_highres_imu(&imu(1_010_000), 1).unwrap();
        assert_eq!(s.inclinometer_valid, 1);
        assert_eq!(s.inclinometer_rad, [0.2, -0.1]);
        let late = a.on_highres_imu(&imu(1_060_000), 2).unwrap();
        assert_eq!(
            late.inclinometer_valid, 0,
            "an ATTITUDE 60 ms old is not paired"
        );
        a.on_attitude(&ATTITUDE_DATA {
            time_boot_ms: 1_060,
            roll: f32::NAN,
            ..ATTITUDE_DATA::DEFAULT
        });
        assert_eq!(
            a.on_highres_imu(&imu(1_060_000), 3)
                .unwrap()
                .inclinometer_valid,
            0
        );
    }

    #[test]
    fn non_finite_readings_are_refused() {
        let mut a = ImuAssembler::new(50, 20_000_000);
        let mut d = imu(0);
        d.ygyro = f32::NAN;
        assert!(a.on_highres_imu(&d, 1).is_none());
        assert_eq!(a.refused(), 1);
        let s = a.on_highres_imu(&imu(10), 2).unwrap();
        assert_eq!(s.seq, 1, "refused readings take no sequence number");
    }
}
