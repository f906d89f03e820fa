//! Logging a watchdog transition (and the one notice that no sweep has
//! come) from inside the loop without allocating: the line is formatted into
//! a fixed stack buffer and written to stderr (unbuffered) in one call.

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

/// Writes, once, that `frame` frames have passed without a single LiDAR
/// sweep, naming the services the executive listens on: an executive alone
/// on a prefix or bus root no driver uses would otherwise hover in silence.
pub fn no_sweep_yet(frame: u64, prefix: &str) {
    let mut line: heapless::String<320> = heapless::String::new();
    let _ = writeln!(
        line,
        "tunnel-exec: frame {frame}: no LiDAR sweep yet on \"{prefix}/scan/top\" or \"{prefix}/scan/bottom\" \
         (is a driver or plant publishing there, on this bus root?); hovering"
    );
    let _ = std::io::stderr().write_all(line.as_bytes());
}
