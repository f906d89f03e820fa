//! The cyclic executive: one fixed task table run every frame (fusion → raster
//! → inference → section → simplify → polylabel → control), the watchdog that
//! falls back to hover, and the configuration that fixes both.

pub mod config;
pub mod fallback;
pub mod frame;
pub mod health;
pub mod runner;
pub mod schedule;
pub mod signals;
pub mod table;
pub mod task;
mod transition_log;

pub use config::Config;
pub use frame::{Frame, FrameInput};
pub use runner::{Executive, FrameRecord, RunSummary};
