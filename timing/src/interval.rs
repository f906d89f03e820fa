//! Per-interval histograms recorded during a run, for writing an `.hlog` afterwards.
//!
//! [`IntervalSeries`] allocates all its interval slots at creation; [`IntervalSeries::record`]
//! picks the slot of the sample's time and records into it and into the whole-run total,
//! without allocating. After the run, [`IntervalSeries::write_hlog`] writes one log line per
//! interval.
//!
//! ```
//! use tunnel_timing::{HistogramBounds, IntervalSeries, NS_PER_S};
//! let start_ns = 1_000 * NS_PER_S;
//! let mut s = IntervalSeries::new(HistogramBounds::default(), start_ns, NS_PER_S, 3).unwrap();
//! s.record(start_ns + 10, 5_000);            // interval 0
//! s.record(start_ns + NS_PER_S + 1, 7_000);  // interval 1
//! assert_eq!(s.total().count(), 2);
//! assert_eq!(s.interval(1).map(|h| h.count()), Some(1));
//! ```

use std::io::Write;
use std::time::{Duration, SystemTime};

use crate::histogram::{HistogramBounds, HistogramCreateError, LatencyHistogram};
use crate::hlog::{HlogWriteError, HlogWriter};

/// Why an [`IntervalSeries`] cannot be created.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum IntervalSeriesCreateError {
    /// The interval length is zero.
    #[error("interval length must be > 0 ns")]
    ZeroInterval,
    /// No interval slots were asked for.
    #[error("at least one interval slot is needed")]
    NoSlots,
    /// The histogram bounds are invalid.
    #[error(transparent)]
    Histogram(#[from] HistogramCreateError),
}

/// A fixed number of consecutive interval histograms plus a whole-run total.
#[derive(Debug, Clone)]
pub struct IntervalSeries {
    start_ns: u64,
    interval_ns: u64,
    slots: Vec<LatencyHistogram>,
    total: LatencyHistogram,
    /// Highest slot index touched so far (slots after it are not written to the log).
    last_used: Option<usize>,
}

impl IntervalSeries {
    /// Allocates `slots` interval histograms of `interval_ns` each, starting at `start_ns`
    /// (CLOCK_MONOTONIC). Samples after the last slot go into the last slot. Memory is about
    /// (slots + 1) × the histogram size (≈200 KiB for the default bounds).
    pub fn new(
        bounds: HistogramBounds,
        start_ns: u64,
        interval_ns: u64,
        slots: usize,
    ) -> Result<Self, IntervalSeriesCreateError> {
        if interval_ns == 0 {
            return Err(IntervalSeriesCreateError::ZeroInterval);
        }
        if slots == 0 {
            return Err(IntervalSeriesCreateError::NoSlots);
        }
        let total = LatencyHistogram::new(bounds)?;
        let slots = vec![total.clone(); slots];
        Ok(Self {
            start_ns,
            interval_ns,
            slots,
            total,
            last_used: None,
        })
    }

    /// Records `value_ns` observed at monotonic time `at_ns`. Frame path: no allocation.
    #[inline]
    pub fn record(&mut self, at_ns: u64, value_ns: u64) {
        let k = (at_ns.saturating_sub(self.start_ns) / self.interval_ns) as usize;
        let k = k.min(self.slots.len().saturating_sub(1));
        if let Some(h) = self.slots.get_mut(k) {
            h.record(value_ns);
        }
        self.last_used = Some(self.last_used.map_or(k, |u| u.max(k)));
        self.total.record(value_ns);
    }

    /// The whole-run histogram.
    #[inline]
    pub fn total(&self) -> &LatencyHistogram {
        &self.total
    }

    /// Interval `k`'s histogram, if it exists.
    #[inline]
    pub fn interval(&self, k: usize) -> Option<&LatencyHistogram> {
        self.slots.get(k)
    }

    /// Interval length in ns.
    #[inline]
    pub fn interval_ns(&self) -> u64 {
        self.interval_ns
    }

    /// Writes the intervals up to the last one recorded into as an `.hlog` on `out` (one line
    /// each, tagged with `tag`); `wall_start` is the wall-clock time of `start_ns`.
    /// Not for the frame path (allocates).
    pub fn write_hlog<W: Write>(
        &self,
        out: W,
        comment: &str,
        wall_start: SystemTime,
        tag: Option<&str>,
    ) -> Result<W, HlogWriteError> {
        let mut w = HlogWriter::new(out, comment, wall_start)?;
        let used = self.last_used.map_or(0, |u| u + 1);
        let len = Duration::from_nanos(self.interval_ns);
        for (k, h) in self.slots.iter().take(used).enumerate() {
            let start = Duration::from_nanos(self.interval_ns.saturating_mul(k as u64));
            w.write_interval(h, start, len, tag)?;
        }
        Ok(w.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn late_and_early_samples_are_clamped_to_the_slots() {
        let mut s = IntervalSeries::new(HistogramBounds::default(), 100, 10, 2).unwrap();
        s.record(0, 1); // before start -> slot 0
        s.record(1_000_000, 2); // far after -> last slot
        assert_eq!(s.interval(0).unwrap().count(), 1);
        assert_eq!(s.interval(1).unwrap().count(), 1);
        assert!(s.interval(2).is_none());
    }

    #[test]
    fn bad_parameters_are_errors() {
        let b = HistogramBounds::default();
        assert_eq!(
            IntervalSeries::new(b, 0, 0, 1).unwrap_err(),
            IntervalSeriesCreateError::ZeroInterval
        );
        assert_eq!(
            IntervalSeries::new(b, 0, 1, 0).unwrap_err(),
            IntervalSeriesCreateError::NoSlots
        );
    }
}
