//! One module per `tunnel` subcommand.

pub mod certify;
pub mod dataset;
pub mod eval_yaw;
pub mod exec;
pub mod fly;
pub mod r#gen;
pub mod noise;
pub mod outputs;
pub mod sim;
pub mod train;
