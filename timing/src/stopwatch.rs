//! A stopwatch on the monotonic clock, for measuring task and frame times in nanoseconds.
//!
//! ```
//! use tunnel_timing::Stopwatch;
//! let mut sw = Stopwatch::start();
//! let first_ns = sw.lap_ns();
//! let total_ns = sw.elapsed_ns();
//! assert!(sw.started_at_ns() > 0);
//! let _ = (first_ns, total_ns);
//! ```

use crate::clock::now_ns;

/// Measures elapsed time in nanoseconds of `CLOCK_MONOTONIC`. Copy, no allocation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stopwatch {
    start_ns: u64,
}

impl Stopwatch {
    /// Starts a stopwatch now.
    #[inline]
    pub fn start() -> Self {
        Self { start_ns: now_ns() }
    }

    /// Starts a stopwatch at a given monotonic time in ns (for example a frame's release).
    #[inline]
    pub fn started_at(start_ns: u64) -> Self {
        Self { start_ns }
    }

    /// The monotonic time in ns at which this stopwatch (or its current lap) started.
    #[inline]
    pub fn started_at_ns(&self) -> u64 {
        self.start_ns
    }

    /// Nanoseconds since the start (0 if the clock reads earlier than the start).
    #[inline]
    pub fn elapsed_ns(&self) -> u64 {
        now_ns().saturating_sub(self.start_ns)
    }

    /// Nanoseconds since the start, then restarts the stopwatch at the same instant, so
    /// consecutive laps add up to the total with no gap.
    #[inline]
    pub fn lap_ns(&mut self) -> u64 {
        let now = now_ns();
        let lap = now.saturating_sub(self.start_ns);
        self.start_ns = now;
        lap
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laps_add_up_to_total() {
        let origin = now_ns();
        let mut sw = Stopwatch::started_at(origin);
        let mut sum = 0;
        for _ in 0..3 {
            std::thread::sleep(std::time::Duration::from_micros(200));
            sum += sw.lap_ns();
        }
        // The laps tile [origin, last lap start] exactly.
        assert_eq!(origin + sum, sw.started_at_ns());
        assert!(sum >= 600_000);
    }

    #[test]
    fn start_in_future_saturates_to_zero() {
        let sw = Stopwatch::started_at(u64::MAX);
        assert_eq!(sw.elapsed_ns(), 0);
    }
}
