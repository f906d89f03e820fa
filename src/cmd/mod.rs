//! One module per `tunnel` subcommand.

pub mod exec;
pub mod fly;
pub mod r#gen;
pub mod sim;
