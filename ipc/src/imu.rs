//! `ImuSample`: raw inertial measurements, as a flight controller or IMU driver gives them.

use iceoryx2::prelude::*;

/// One IMU reading in the body frame (FLU).
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("tunnel::ImuSample/v1")]
pub struct ImuSample {
    /// Sequence number, +1 per sample.
    pub seq: u64,
    /// Time of the reading, CLOCK_MONOTONIC nanoseconds.
    pub stamp_ns: u64,
    /// Angular rate about x, y, z, rad/s.
    pub gyro_radps: [f32; 3],
    /// Specific force (what an accelerometer measures: acceleration minus
    /// gravity, so +9.81 on z at rest), m/s².
    pub accel_mps2: [f32; 3],
    /// Inclinometer roll φ and pitch θ, rad; meaningful only when
    /// `inclinometer_valid` is 1.
    pub inclinometer_rad: [f32; 2],
    /// 1 when `inclinometer_rad` holds a measurement, 0 otherwise.
    pub inclinometer_valid: u8,
    /// Reserved, zero.
    pub _pad: [u8; 7],
}
