//! A child process a test started, killed and reaped when the test ends
//! (also when it fails).

use std::process::{Child, Command, Stdio};

/// Kills the child when dropped.
pub struct Proc(pub Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `tunnel ARGS` started with its output discarded.
pub fn spawn_tunnel(args: &[&str]) -> Proc {
    Proc(
        Command::new(env!("CARGO_BIN_EXE_tunnel"))
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("tunnel starts"),
    )
}
