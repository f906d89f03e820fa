//! The cyclic executive: one fixed task table ([`table::TABLE`]: attitude →
//! fusion → raster → CNN → geometric → section → simplify → polylabel →
//! control), each task a [`task::FrameTask`] built once into a
//! [`schedule::Schedule`] and run every frame; the watchdog that falls back to
//! hover; and the configuration that fixes both.

#![warn(missing_docs)]

pub mod angle;
pub mod branch;
pub mod config;
pub mod envelope;
pub mod fallback;
pub mod frame;
pub mod frame_clock;
pub mod frame_error;
pub mod frame_input;
pub mod freshness;
pub mod health;
pub mod pairing;
pub mod runner;
pub mod schedule;
pub use tunnel_timing::signals;
pub mod table;
pub mod tap;
pub mod task;
mod transition_log;
pub mod validate;

pub use config::Config;
pub use frame::{Frame, FrameInput};
pub use runner::{Executive, FrameRecord, RunSummary};
