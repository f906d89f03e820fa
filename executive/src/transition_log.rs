//! Logging a watchdog transition from inside the loop without allocating:
//! the line is formatted into a fixed stack buffer and written to stderr
//! (unbuffered) in one call.

use crate::health::Decision;
use core::fmt::Write as _;
use std::io::Write as _;

/// Writes `frame N: mode -> <mode> (<reasons>)` to stderr.
pub fn log(frame: u64, decision: &Decision) {
    let mut line: heapless::String<192> = heapless::String::new();
    // A line longer than the buffer is cut, never allocated.
    let _ = writeln!(
        line,
        "tunnel-exec: frame {frame}: mode -> {} ({})",
        decision.mode.name(),
        decision.reason
    );
    let _ = std::io::stderr().write_all(line.as_bytes());
}
