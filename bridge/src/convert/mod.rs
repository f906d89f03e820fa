//! Conversions between the project's samples and MAVLink messages: the heading-frame FLU
//! velocity command to a body-NED setpoint and back ([`setpoint`]), the autopilot's
//! ATTITUDE and HIGHRES_IMU to an [`ImuSample`](tunnel_ipc::ImuSample) ([`imu`]), and the
//! autopilot's boot clock to the companion's `CLOCK_MONOTONIC` ([`clock`]), measured by
//! TIMESYNC round trips ([`timesync`]).

pub mod clock;
pub mod imu;
pub mod setpoint;
pub mod timesync;
