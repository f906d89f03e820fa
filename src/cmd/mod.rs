//! One module per `tunnel` subcommand.

pub mod branch;
pub mod bridge;
#[cfg(feature = "training")]
pub mod calibrate_yaw;
pub mod certify;
#[cfg(feature = "training")]
pub mod dataset;
#[cfg(feature = "training")]
pub mod eval_yaw;
pub mod exec;
pub mod faults;
pub mod fly;
pub mod r#gen;
pub mod lidar;
pub mod noise;
pub mod outputs;
pub mod preflight;
mod preflight_checks;
pub mod replay;
mod replay_config;
mod replay_summary;
pub mod sim;
#[cfg(feature = "training")]
pub mod train;
pub mod wire_record;
