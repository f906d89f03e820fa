//! `tunnel-bridge`: the flight-controller bridge over MAVLink, and an autopilot emulator
//! for the simulator plant.
//!
//! The bridge ([`link::Bridge`]) takes the executive's newest command from the output
//! board, turns it into a PX4/ArduPilot velocity setpoint ([`convert::setpoint`]) under
//! its own watchdog ([`watchdog`]), and publishes the autopilot's attitude and IMU as
//! [`ImuSample`](tunnel_ipc::ImuSample)s ([`convert::imu`]). The emulator
//! ([`emulator::AutopilotEmulator`]) plays the autopilot's side for a plant: it takes the
//! setpoints, streams the plant's attitude and IMU, and keeps PX4's offboard-loss
//! failsafe.

#![warn(missing_docs)]

pub mod bench;
pub mod config;
pub mod convert;
pub mod emulator;
pub mod file;
pub mod heartbeat;
pub mod link;
pub mod watchdog;

pub use config::{BridgeConfig, ConfigError};
pub use link::messages::Autopilot;
pub use link::stats::BridgeStats;
pub use link::{Bridge, BridgeError, BridgeOptions};
