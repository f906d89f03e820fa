//! The relations a `tunnel noise` report (`NoiseFigures`) must satisfy, whatever the
//! machine's noise: each one follows from how the probe measures, so a violation is a bug.
//!
//! The probe's busy loop reads `CLOCK_MONOTONIC` (w) and then the thread's CPU clock (c),
//! over and over. Step k's interruption is `w_k − w_{k−1}` when that exceeds the 20 µs
//! threshold; its charged time is `c_k − c_{k−1}` when that exceeds it too. Both go into
//! histograms with 3 significant digits, so a reported value lies within 1/1024 above the
//! measured one.

use super::json::{array_at, f64_at, u64_at};
use serde_json::Value;
use tunnel_timing::noise::THRESHOLDS_US;

/// The probe's interruption threshold, µs (`tunnel noise` and `tunnel certify`).
const THRESHOLD_US: f64 = 20.0;

/// The histograms' relative resolution: 3 significant digits keep 2048 sub-buckets, so a
/// value is reported at most 1/1024 above what was recorded.
const RESOLUTION: f64 = 1.0 / 1024.0;

/// Checks every relation of one report's figures (`busy_s`, `rates`, the two maxima).
pub fn assert_noise_figures(f: &Value) {
    let busy_s = f64_at(f, "busy_s");
    assert!(busy_s > 0.0, "busy {busy_s} s");
    let rates = array_at(f, "rates");
    let above: Vec<u64> = rates.iter().map(|q| u64_at(q, "above_us")).collect();
    assert_eq!(above, THRESHOLDS_US, "{f}");
    let max_interruption_us = f64_at(f, "max_interruption_us");
    let max_charged_us = f64_at(f, "max_charged_us");
    for (key, max_us) in [
        ("interruptions_per_busy_s", max_interruption_us),
        ("charged_per_busy_s", max_charged_us),
    ] {
        assert_rates_of_one_histogram(rates, key, busy_s, max_us);
        // Only steps over the threshold are recorded.
        assert!(
            max_us == 0.0 || max_us > THRESHOLD_US,
            "{key}: max {max_us} µs"
        );
    }
    // A charged time is recorded only for a step that is also an interruption.
    assert!(
        max_charged_us == 0.0 || max_interruption_us > 0.0,
        "charged {max_charged_us} µs without any interruption"
    );
    assert!(
        max_charged_us <= charged_bound_us(max_interruption_us),
        "charged {max_charged_us} µs at once, longest interruption {max_interruption_us} µs"
    );
}

/// The most CPU time one step can be charged, given the longest interruption, µs.
///
/// Not the interruption itself: step k's CPU interval runs from `c_{k−1}` to `c_k`, the wall
/// interval shifted by the CPU-clock read (a system call) that follows each wall read. So
/// `c_k − c_{k−1} ≤ (w_k − w_{k−1}) + g_k`, with g_k the time from `w_k` to `c_k` (CPU time
/// never advances faster than real time). g_k is part of the next wall step, `w_{k+1} − w_k`,
/// which is either an interruption (at most the longest) or at most the threshold (less
/// than step k, which was one). Hence charged ≤ 2 × longest interruption, up to the two
/// clocks' rates (NTP slews `CLOCK_MONOTONIC` by at most 500 ppm) and the histograms'
/// resolution. Comparing the two maxima directly fails whenever a read's length varies
/// (observed under load); the doubling is reached only when a second charged interruption
/// lands inside the CPU-clock read. The last read of a frame is followed by no wall step
/// (the loop sleeps): that case needs a charged interruption longer than every one measured
/// to hit that single read right after another interruption, and is not covered.
fn charged_bound_us(max_interruption_us: f64) -> f64 {
    2.0 * max_interruption_us * (1.0 + 5e-4) * (1.0 + RESOLUTION)
}

/// The rates one histogram gives at each threshold: whole counts per busy second, never
/// growing with the threshold, and non-zero exactly when that histogram's maximum is above
/// the threshold (up to the maximum's resolution).
fn assert_rates_of_one_histogram(rates: &[Value], key: &str, busy_s: f64, max_us: f64) {
    let mut last = f64::INFINITY;
    for q in rates {
        let (above_us, rate) = (u64_at(q, "above_us") as f64, f64_at(q, key));
        let count = rate * busy_s;
        assert!(
            (count - count.round()).abs() < 1e-6 * count.max(1.0),
            "{key} above {above_us} µs: {rate} × {busy_s} s is not a count"
        );
        assert!(rate <= last, "{key} grows with the threshold: {q}");
        last = rate;
        if rate > 0.0 {
            assert!(
                max_us > above_us,
                "{key} above {above_us} µs, max {max_us} µs"
            );
        }
        if max_us > above_us * (1.0 + RESOLUTION) {
            assert!(
                rate > 0.0,
                "{key}: none above {above_us} µs, max {max_us} µs"
            );
        }
    }
}
