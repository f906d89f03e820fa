//! Allocation-free latency histograms (HdrHistogram) and their percentile summary.
//!
//! A [`LatencyHistogram`] is created once, before the first frame, with fixed bounds and
//! auto-resize off; [`LatencyHistogram::record`] then never allocates and never fails: values
//! outside the bounds are clamped to them (and counted in [`LatencyHistogram::saturated`]).
//! Values are nanoseconds; [`PercentilesUs`] reports them in microseconds.
//!
//! ```
//! use tunnel_timing::{HistogramBounds, LatencyHistogram};
//! let mut h = LatencyHistogram::new(HistogramBounds::default()).unwrap();
//! for v_ns in [1_000, 2_000, 3_000, 50_000] {
//!     h.record(v_ns);
//! }
//! let s = h.summary();
//! assert_eq!(s.count, 4);
//! assert!(s.p50 <= s.p99 && s.p99 <= s.max);
//! assert!((s.max - 50.0).abs() < 0.1); // µs, 3 significant digits
//! ```

use hdrhistogram::Histogram;

use crate::clock::{NS_PER_S, NS_PER_US};

/// The fixed range and precision of a [`LatencyHistogram`], in nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct HistogramBounds {
    /// Smallest value told apart from 0, ns (≥ 1).
    pub lowest_ns: u64,
    /// Largest value tracked, ns; larger values are clamped to it.
    pub highest_ns: u64,
    /// Significant decimal digits kept (0..=5).
    pub sigfig: u8,
}

impl Default for HistogramBounds {
    /// 1 ns .. 10 s at 3 significant digits (about 200 KiB of counts).
    fn default() -> Self {
        Self {
            lowest_ns: 1,
            highest_ns: 10 * NS_PER_S,
            sigfig: 3,
        }
    }
}

/// Why a [`LatencyHistogram`] cannot be created.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HistogramCreateError {
    /// The bounds are not accepted by HdrHistogram (lowest < 1, highest < 2·lowest, or
    /// sigfig > 5).
    #[error("invalid histogram bounds {bounds:?}: {reason}")]
    InvalidBounds {
        /// The rejected bounds.
        bounds: HistogramBounds,
        /// HdrHistogram's reason.
        reason: String,
    },
}

/// A pre-sized HdrHistogram of nanosecond values that records without allocating.
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    hist: Histogram<u64>,
    bounds: HistogramBounds,
    saturated: u64,
}

impl LatencyHistogram {
    /// Allocates the histogram for `bounds` (the only allocation it ever makes).
    pub fn new(bounds: HistogramBounds) -> Result<Self, HistogramCreateError> {
        let mut hist =
            Histogram::<u64>::new_with_bounds(bounds.lowest_ns, bounds.highest_ns, bounds.sigfig)
                .map_err(|e| HistogramCreateError::InvalidBounds {
                bounds,
                reason: format!("{e:?}"),
            })?;
        hist.auto(false);
        Ok(Self {
            hist,
            bounds,
            saturated: 0,
        })
    }

    /// Records one value in ns, clamped to the bounds. Frame path: no allocation, no panic.
    #[inline]
    pub fn record(&mut self, value_ns: u64) {
        let high = self.hist.high();
        let v = if value_ns > high {
            self.saturated = self.saturated.saturating_add(1);
            high
        } else {
            value_ns
        };
        // With auto-resize off and v within [0, high], `record` cannot fail; should it ever,
        // the sample is counted as saturated instead of panicking.
        if self.hist.record(v).is_err() {
            self.saturated = self.saturated.saturating_add(1);
        }
    }

    /// Values that were clamped to the upper bound (or could not be recorded).
    #[inline]
    pub fn saturated(&self) -> u64 {
        self.saturated
    }

    /// Number of recorded values.
    #[inline]
    pub fn count(&self) -> u64 {
        self.hist.len()
    }

    /// The bounds this histogram was created with.
    #[inline]
    pub fn bounds(&self) -> HistogramBounds {
        self.bounds
    }

    /// The value in ns at quantile `q` in [0, 1] (0 when empty).
    #[inline]
    pub fn value_at_quantile_ns(&self, q: f64) -> u64 {
        self.hist.value_at_quantile(q)
    }

    /// Largest recorded value in ns (0 when empty).
    #[inline]
    pub fn max_ns(&self) -> u64 {
        self.hist.max()
    }

    /// Clears all counts, keeping the storage (no allocation).
    pub fn reset(&mut self) {
        self.hist.reset();
        self.saturated = 0;
    }

    /// Adds all counts of `other` (same bounds) into this one without allocating. Counts of
    /// `other` above this histogram's range are not added and are reported as saturated.
    pub fn add(&mut self, other: &LatencyHistogram) {
        if self.hist.add(&other.hist).is_err() {
            self.saturated = self.saturated.saturating_add(other.count());
        }
        self.saturated = self.saturated.saturating_add(other.saturated);
    }

    /// The underlying HdrHistogram (for serialization and custom queries).
    #[inline]
    pub fn histogram(&self) -> &Histogram<u64> {
        &self.hist
    }

    /// Percentile summary in microseconds. Does not allocate, but walks the counts once per
    /// quantile (≈0.2 ms for the default bounds): call it for reports, not every frame.
    pub fn summary(&self) -> PercentilesUs {
        let us = |ns: u64| ns as f64 / NS_PER_US as f64;
        let empty = self.hist.is_empty();
        PercentilesUs {
            count: self.hist.len(),
            mean: if empty {
                0.0
            } else {
                self.hist.mean() / NS_PER_US as f64
            },
            min: if empty { 0.0 } else { us(self.hist.min()) },
            p50: us(self.hist.value_at_quantile(0.5)),
            p99: us(self.hist.value_at_quantile(0.99)),
            p999: us(self.hist.value_at_quantile(0.999)),
            p9999: us(self.hist.value_at_quantile(0.9999)),
            max: us(self.hist.max()),
            saturated: self.saturated,
        }
    }
}

/// Percentiles of a [`LatencyHistogram`], all in **microseconds** (the JSON key that holds
/// this struct carries the unit, e.g. `release_jitter_us`). Values are HdrHistogram's
/// equivalent values (within the histogram's significant digits).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PercentilesUs {
    /// Number of recorded values.
    pub count: u64,
    /// Arithmetic mean, µs.
    pub mean: f64,
    /// Smallest recorded value, µs.
    pub min: f64,
    /// Median, µs.
    pub p50: f64,
    /// 99th percentile, µs.
    pub p99: f64,
    /// 99.9th percentile, µs.
    pub p999: f64,
    /// 99.99th percentile, µs.
    pub p9999: f64,
    /// Largest recorded value, µs.
    pub max: f64,
    /// Values clamped to the histogram's upper bound.
    pub saturated: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_bounds_are_an_error() {
        let b = HistogramBounds {
            lowest_ns: 0,
            highest_ns: 10,
            sigfig: 3,
        };
        assert!(matches!(
            LatencyHistogram::new(b),
            Err(HistogramCreateError::InvalidBounds { .. })
        ));
    }

    #[test]
    fn out_of_range_values_saturate() {
        let b = HistogramBounds {
            lowest_ns: 1,
            highest_ns: 1_000_000,
            sigfig: 3,
        };
        let mut h = LatencyHistogram::new(b).unwrap();
        h.record(u64::MAX);
        h.record(5_000_000);
        h.record(0);
        assert_eq!(h.count(), 3);
        assert_eq!(h.saturated(), 2);
        assert!(h.max_ns() >= 1_000_000 && h.max_ns() < 1_002_000);
        assert_eq!(h.summary().saturated, 2);
    }

    #[test]
    fn percentiles_are_monotone_and_match_data() {
        let mut h = LatencyHistogram::new(HistogramBounds::default()).unwrap();
        // 1..=100_000 µs spread, plus a far outlier.
        let mut x: u64 = 12345;
        for _ in 0..100_000 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            h.record(1_000 + (x >> 40) % 1_000_000);
        }
        h.record(2 * NS_PER_S);
        let s = h.summary();
        assert_eq!(s.count, 100_001);
        assert!(s.min <= s.p50);
        assert!(s.p50 <= s.p99 && s.p99 <= s.p999 && s.p999 <= s.p9999 && s.p9999 <= s.max);
        // Uniform on [1, 1001) µs: median near 501 µs, p99 near 991 µs.
        assert!((s.p50 - 501.0).abs() < 15.0, "p50 {}", s.p50);
        assert!((s.p99 - 991.0).abs() < 15.0, "p99 {}", s.p99);
        assert!((s.max - 2_000_000.0).abs() < 2_000.0, "max {}", s.max);
        assert!(s.mean > 400.0 && s.mean < 600.0);
    }

    #[test]
    fn add_and_reset_keep_counts_consistent() {
        let mut a = LatencyHistogram::new(HistogramBounds::default()).unwrap();
        let mut b = LatencyHistogram::new(HistogramBounds::default()).unwrap();
        a.record(10);
        b.record(20);
        b.record(30);
        a.add(&b);
        assert_eq!(a.count(), 3);
        a.reset();
        assert_eq!(a.count(), 0);
        assert_eq!(a.summary(), PercentilesUs::default());
    }

    #[test]
    fn summary_serialises_with_expected_keys() {
        let mut h = LatencyHistogram::new(HistogramBounds::default()).unwrap();
        h.record(1_500);
        let v = serde_json::to_value(h.summary()).unwrap();
        for k in ["count", "mean", "min", "p50", "p99", "p999", "p9999", "max"] {
            assert!(v.get(k).is_some(), "missing {k}");
        }
        assert!((v["p50"].as_f64().unwrap() - 1.5).abs() < 0.01);
    }
}
