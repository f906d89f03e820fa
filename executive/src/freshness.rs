//! Whether a scan is new and fresh, judged by its stamp as well as by its
//! sequence number (docs/DESIGN.md, "Health and fallback").
//!
//! A sample is *new* when its (seq, stamp) pair differs from the last one
//! seen: a driver that always sends seq 0 with advancing stamps is still
//! heard. A new sample is *fresh* when its stamp advances past the last
//! one's and is close to the frame clock:
//! - time-triggered (the sensor stamps on the executive's CLOCK_MONOTONIC):
//!   at most `max_age_ns` old and at most [`FUTURE_TOLERANCE_NS`] ahead;
//! - lock-step (the scan's stamp is the frame clock): at most `max_age_ns`
//!   after the previous stamp.
//!
//! A new sample that is not fresh (frozen data with the sequence still
//! counting, a stamp that jumps back or forward) is *stale*: it is not used,
//! and the watchdog hovers at once (STALE_SCAN).
//!
//! ```
//! use tunnel_executive::freshness::{ScanFreshness, Verdict};
//! let mut f = ScanFreshness::new(100_000_000); // 100 ms
//! let now = Some(1_000_000_000);
//! assert_eq!(f.judge(1, 990_000_000, now), Verdict::Fresh);
//! assert_eq!(f.judge(1, 990_000_000, now), Verdict::Repeat);
//! assert_eq!(f.judge(2, 990_000_000, now), Verdict::Stale, "frozen stamp, seq counting");
//! assert_eq!(f.judge(3, 500_000_000, now), Verdict::Stale, "stamp back");
//! ```

/// How far ahead of the frame clock a time-triggered scan's stamp may be, ns:
/// the sensor and the executive read one clock, so only the order of two
/// reads on different CPUs separates them.
pub const FUTURE_TOLERANCE_NS: u64 = 2_000_000;

/// What a received scan is to the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// New and fresh: perception runs on it.
    Fresh,
    /// The sample already judged (no new scan this frame).
    Repeat,
    /// New but its stamp is implausible: not used, the watchdog hovers.
    Stale,
}

/// The judge of scan freshness; remembers the last sample seen, and the
/// stamp the next one must pass.
#[derive(Debug, Clone, Copy)]
pub struct ScanFreshness {
    max_age_ns: u64,
    last: Option<(u64, u64)>,
    order_ns: Option<u64>,
}

impl ScanFreshness {
    /// A judge allowing scans up to `max_age_ns` old.
    pub const fn new(max_age_ns: u64) -> Self {
        Self {
            max_age_ns,
            last: None,
            order_ns: None,
        }
    }

    /// Judges the scan (`seq`, `stamp_ns`) against the frame clock `now_ns`
    /// (time-triggered), or against the previous stamp (`None`: lock-step).
    /// A time-triggered stamp ahead of the clock is not remembered as the one
    /// to pass: one stamp from the future would make every later scan stale.
    pub fn judge(&mut self, seq: u64, stamp_ns: u64, now_ns: Option<u64>) -> Verdict {
        if self.last == Some((seq, stamp_ns)) {
            return Verdict::Repeat;
        }
        self.last = Some((seq, stamp_ns));
        let previous_ns = self.order_ns;
        let ahead = now_ns.is_some_and(|now| stamp_ns > now.saturating_add(FUTURE_TOLERANCE_NS));
        if !ahead {
            self.order_ns = Some(stamp_ns);
        }
        if previous_ns.is_some_and(|p| stamp_ns <= p) {
            return Verdict::Stale;
        }
        let fresh = match now_ns {
            Some(now) => !ahead && now.saturating_sub(stamp_ns) <= self.max_age_ns,
            None => previous_ns.is_none_or(|p| stamp_ns - p <= self.max_age_ns),
        };
        if fresh {
            Verdict::Fresh
        } else {
            Verdict::Stale
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn time_triggered_scans_are_judged_by_age_against_the_frame_clock() {
        let mut f = ScanFreshness::new(100 * MS);
        assert_eq!(f.judge(1, 1000 * MS, Some(1010 * MS)), Verdict::Fresh);
        assert_eq!(
            f.judge(2, 1017 * MS, Some(1117 * MS)),
            Verdict::Fresh,
            "100 ms old"
        );
        assert_eq!(
            f.judge(3, 1034 * MS, Some(1135 * MS)),
            Verdict::Stale,
            "101 ms old"
        );
        assert_eq!(
            f.judge(4, 1140 * MS, Some(1138 * MS)),
            Verdict::Fresh,
            "2 ms ahead"
        );
        assert_eq!(
            f.judge(5, 1200 * MS, Some(1150 * MS)),
            Verdict::Stale,
            "50 ms ahead"
        );
    }

    #[test]
    fn a_time_triggered_stamp_from_the_future_is_stale_once_and_the_next_on_time_fresh() {
        let mut f = ScanFreshness::new(100 * MS);
        assert_eq!(f.judge(1, 1000 * MS, Some(1001 * MS)), Verdict::Fresh);
        assert_eq!(f.judge(2, u64::MAX - 1, Some(1018 * MS)), Verdict::Stale);
        assert_eq!(f.judge(3, 3_600_000 * MS, Some(1035 * MS)), Verdict::Stale);
        assert_eq!(f.judge(4, 1050 * MS, Some(1051 * MS)), Verdict::Fresh);
        assert_eq!(
            f.judge(5, 1040 * MS, Some(1068 * MS)),
            Verdict::Stale,
            "back"
        );
    }

    #[test]
    fn a_driver_that_always_sends_seq_zero_is_heard_by_its_stamps() {
        let mut f = ScanFreshness::new(100 * MS);
        for k in 1..100 {
            let stamp = k * 17 * MS;
            assert_eq!(
                f.judge(0, stamp, Some(stamp + MS)),
                Verdict::Fresh,
                "scan {k}"
            );
            assert_eq!(f.judge(0, stamp, Some(stamp + 2 * MS)), Verdict::Repeat);
        }
    }

    #[test]
    fn frozen_or_backward_stamps_are_stale_whatever_the_sequence_says() {
        let mut f = ScanFreshness::new(100 * MS);
        assert_eq!(f.judge(1, 50 * MS, None), Verdict::Fresh);
        for seq in 2..10 {
            assert_eq!(f.judge(seq, 50 * MS, None), Verdict::Stale, "seq {seq}");
        }
        assert_eq!(f.judge(10, 40 * MS, None), Verdict::Stale, "back");
        assert_eq!(
            f.judge(11, 57 * MS, None),
            Verdict::Fresh,
            "after its predecessor"
        );
    }

    #[test]
    fn lock_step_scans_are_judged_by_the_gap_to_the_previous_stamp() {
        let mut f = ScanFreshness::new(100 * MS);
        assert_eq!(
            f.judge(1, 5_000 * MS, None),
            Verdict::Fresh,
            "the first sets the clock"
        );
        assert_eq!(f.judge(2, 5_100 * MS, None), Verdict::Fresh);
        assert_eq!(f.judge(3, 7_100 * MS, None), Verdict::Stale, "jump forward");
        assert_eq!(f.judge(4, 7_117 * MS, None), Verdict::Fresh);
        assert_eq!(f.judge(u64::MAX, u64::MAX, None), Verdict::Stale);
    }
}
