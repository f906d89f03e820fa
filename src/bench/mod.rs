//! The yaw CNN's sample generator, until it moves to the training crate; the bench itself is
//! the `tunnel-bench` crate.

pub use tunnel_bench::{flight, local_frame};
pub mod yaw_samples;
