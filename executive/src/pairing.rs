//! Pairing: the newest sweep of each LiDAR, judged one by one for freshness
//! ([`crate::freshness`]), becomes the pair one frame perceives when both are
//! usable and their newest beams lie within `lidar.max_pair_skew_ms` of each
//! other (docs/DESIGN.md, "Pairing the LiDARs").
//!
//! A pair is *new* when either sweep is new and fresh; perception runs once
//! per new pair. A new sweep refused for its stamp makes the frame hover at
//! once (STALE_SCAN) and is not used. When no pair can be formed although a
//! LiDAR speaks — one has never published, its last sweep was refused, is
//! older than `health.max_scan_age_ms` (time-triggered) or too far from the
//! other's — the frame reports LIDAR_MISSING.
//!
//! ```
//! use tunnel_executive::pairing::{PairJudge, SweepView};
//! let mut judge = PairJudge::new(30_000_000, 100_000_000);
//! let top = SweepView { seq: 1, stamp_ns: 1_000_000_000, end_ns: 1_018_750_000 };
//! let bottom = SweepView { seq: 1, stamp_ns: 1_010_000_000, end_ns: 1_028_750_000 };
//! let p = judge.judge([Some(top), Some(bottom)], Some(1_030_000_000));
//! assert!(p.fresh && !p.missing && p.skew_ns == 10_000_000);
//! // Nothing new: no new pair, nothing missing.
//! let p = judge.judge([Some(top), Some(bottom)], Some(1_040_000_000));
//! assert!(!p.fresh && !p.missing);
//! // The bottom LiDAR stops: once its last sweep is too old, it is missing.
//! let top2 = SweepView { seq: 2, stamp_ns: 1_100_000_000, end_ns: 1_118_750_000 };
//! let p = judge.judge([Some(top2), Some(bottom)], Some(1_120_000_000));
//! assert!(!p.fresh && p.missing);
//! ```

use crate::freshness::{ScanFreshness, Verdict};

/// What the judge needs of one LiDAR's newest sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepView {
    /// The sweep's sequence number.
    pub seq: u64,
    /// Time of its first beam, ns.
    pub stamp_ns: u64,
    /// Time of its last beam, ns.
    pub end_ns: u64,
}

/// One frame's pairing verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Pairing {
    /// The newest sweeps form a pair with at least one new, fresh sweep:
    /// perception runs on it.
    pub fresh: bool,
    /// Some sweep is new this frame (fresh or refused): the command answers it.
    pub new_sweep: bool,
    /// A new sweep was refused for its stamp.
    pub stale: bool,
    /// No pair can be formed although some LiDAR has published.
    pub missing: bool,
    /// Newest beam of the two sweeps (the pair's reference instant), ns; of
    /// the one sweep there is when only one LiDAR has published.
    pub reference_ns: u64,
    /// Newest beam of one sweep minus the other's, ns (0 without a pair).
    pub skew_ns: u64,
}

impl Pairing {
    /// A new, fresh pair of simultaneous sweeps whose newest beam is at
    /// `reference_ns` (frames driven directly, as tests and examples do).
    pub fn fresh_at(reference_ns: u64) -> Self {
        Self {
            fresh: true,
            new_sweep: true,
            reference_ns,
            ..Self::default()
        }
    }
}

/// The pairing judge: per-LiDAR freshness and whether each LiDAR's last
/// sweep may be used.
#[derive(Debug, Clone, Copy)]
pub struct PairJudge {
    max_skew_ns: u64,
    max_age_ns: u64,
    freshness: [ScanFreshness; 2],
    usable: [bool; 2],
}

impl PairJudge {
    /// A judge pairing sweeps at most `max_skew_ns` apart and taking sweeps
    /// at most `max_age_ns` old.
    pub const fn new(max_skew_ns: u64, max_age_ns: u64) -> Self {
        Self {
            max_skew_ns,
            max_age_ns,
            freshness: [ScanFreshness::new(max_age_ns); 2],
            usable: [false; 2],
        }
    }

    /// Judges the newest sweep of each LiDAR (top, bottom; `None`: never
    /// published) against the frame clock `now_ns` (time-triggered) or
    /// against each LiDAR's previous stamp (`None`: lock-step).
    pub fn judge(&mut self, sweeps: [Option<SweepView>; 2], now_ns: Option<u64>) -> Pairing {
        let mut out = Pairing::default();
        let mut new = [false; 2];
        let sweeps = sweeps.map(|s| s.map(|s| self.bounded(s)));
        for (k, sweep) in sweeps.iter().enumerate() {
            let Some(s) = sweep else { continue };
            match self.freshness[k].judge(s.seq, s.stamp_ns, now_ns) {
                Verdict::Fresh => (new[k], self.usable[k]) = (true, true),
                Verdict::Stale => (out.stale, self.usable[k]) = (true, false),
                Verdict::Repeat => {}
            }
            out.new_sweep |= new[k] || out.stale;
            out.reference_ns = out.reference_ns.max(s.end_ns);
        }
        let [Some(top), Some(bottom)] = sweeps else {
            out.missing = sweeps.iter().any(Option::is_some);
            return out;
        };
        out.skew_ns = top.end_ns.abs_diff(bottom.end_ns);
        let young =
            |s: &SweepView| now_ns.is_none_or(|n| n.saturating_sub(s.stamp_ns) <= self.max_age_ns);
        let formable = self.usable == [true, true]
            && out.skew_ns <= self.max_skew_ns
            && young(&top)
            && young(&bottom);
        out.missing = !formable;
        out.fresh = formable && (new[0] || new[1]);
        if !formable {
            out.skew_ns = 0;
        }
        out
    }

    /// The sweep with its end at most `max_age_ns` after its stamp: a sweep
    /// that long is refused later (IMPLAUSIBLE_SCAN), and its end, a peer's
    /// number, must not carry the lock-step frame clock with it.
    fn bounded(&self, s: SweepView) -> SweepView {
        let end_ns = s.end_ns.min(s.stamp_ns.saturating_add(self.max_age_ns));
        SweepView { end_ns, ..s }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn sweep(seq: u64, stamp_ms: u64, sweep_ms: u64) -> Option<SweepView> {
        Some(SweepView {
            seq,
            stamp_ns: stamp_ms * MS,
            end_ns: (stamp_ms + sweep_ms) * MS,
        })
    }

    #[test]
    fn two_40_hz_lidars_on_their_own_phases_pair_at_every_new_sweep() {
        let mut j = PairJudge::new(30 * MS, 100 * MS);
        // Top at 0, 25, 50 … ms; bottom 12 ms later; a 60 Hz frame clock.
        let mut perceived = 0;
        for frame in 2..120u64 {
            let now = 1000 + frame * 50 / 3;
            let top_n = (now - 1000 - 19) / 25;
            let bottom_n = (now - 1000 - 31) / 25;
            let p = j.judge(
                [
                    sweep(top_n, 1000 + top_n * 25, 19),
                    sweep(bottom_n, 1012 + bottom_n * 25, 19),
                ],
                Some(now * MS),
            );
            assert!(!p.missing && !p.stale, "frame {frame}: {p:?}");
            assert!(p.skew_ns <= 25 * MS);
            perceived += u32::from(p.fresh);
        }
        assert!(
            perceived >= 110,
            "a new pair nearly every frame: {perceived}"
        );
    }

    #[test]
    fn a_pair_further_apart_than_the_skew_bound_is_missing() {
        let mut j = PairJudge::new(30 * MS, 100 * MS);
        let p = j.judge([sweep(1, 1000, 0), sweep(1, 1031, 0)], None);
        assert!(p.missing && !p.fresh && p.new_sweep);
        let p = j.judge([sweep(2, 1030, 0), sweep(1, 1031, 0)], None);
        assert!(!p.missing && p.fresh && p.skew_ns == MS);
    }

    #[test]
    fn a_sweep_claiming_to_last_for_ever_moves_the_reference_no_further_than_the_max_age() {
        let mut j = PairJudge::new(30 * MS, 100 * MS);
        let endless = Some(SweepView {
            seq: 1,
            stamp_ns: 1000 * MS,
            end_ns: u64::MAX,
        });
        let p = j.judge([endless, sweep(1, 1000, 19)], None);
        assert_eq!(p.reference_ns, 1100 * MS);
        assert!(p.skew_ns <= 100 * MS);
    }

    #[test]
    fn one_lidar_alone_is_answered_and_missing() {
        let mut j = PairJudge::new(30 * MS, 100 * MS);
        let p = j.judge([sweep(1, 1000, 19), None], None);
        assert!(p.missing && p.new_sweep && !p.fresh);
        assert_eq!(p.reference_ns, 1019 * MS);
        let p = j.judge([None, None], None);
        assert_eq!(p, Pairing::default());
    }

    #[test]
    fn a_refused_sweep_breaks_the_pair_until_a_fresh_one_comes() {
        let mut j = PairJudge::new(30 * MS, 100 * MS);
        assert!(j.judge([sweep(1, 1000, 0), sweep(1, 1000, 0)], None).fresh);
        // The bottom's stamp jumps back: refused, hover, no pair.
        let p = j.judge([sweep(2, 1017, 0), sweep(2, 990, 0)], None);
        assert!(p.stale && p.missing && !p.fresh);
        // A top sweep alone does not make the refused bottom usable again.
        let p = j.judge([sweep(3, 1034, 0), sweep(2, 990, 0)], None);
        assert!(p.missing && !p.fresh);
        let p = j.judge([sweep(3, 1034, 0), sweep(3, 1030, 0)], None);
        assert!(p.fresh && !p.missing);
    }

    #[test]
    fn time_triggered_sweeps_older_than_the_scan_age_are_missing() {
        let mut j = PairJudge::new(30 * MS, 100 * MS);
        let s = [sweep(1, 1000, 0), sweep(1, 1000, 0)];
        assert!(j.judge(s, Some(1050 * MS)).fresh);
        let p = j.judge(s, Some(1101 * MS));
        assert!(p.missing && !p.fresh && !p.new_sweep);
    }
}
