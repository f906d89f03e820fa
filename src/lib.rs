//! The `tunnel` command line and its closed-loop bench: the library half of
//! the root package, so end-to-end tests can call what the commands call.

pub mod bench;
pub mod certify;
pub mod cmd;
pub mod plot;
