//! The runner's frame clock and pairing, apart from the bus: the newest sweep
//! of each LiDAR is paired ([`crate::pairing`]), the frame clock advances
//! (lock-step: to the new pair's reference instant, else by one period;
//! time-triggered: the frame's start), and the [`FrameInput`] of the frame
//! is built. The runner and `tunnel replay` share it, so a replay hands the
//! frame exactly what the runner handed it.
//!
//! ```
//! use tunnel_executive::{Config, frame_clock::FrameClock};
//! use tunnel_ipc::{LidarSample, Zeroed};
//! let mut clock = FrameClock::new(&Config::default());
//! let mut s = LidarSample::zeroed();
//! (s.seq, s.scan.stamp_ns) = (1, 1_000_000_000);
//! let p = clock.advance([Some(&s), Some(&s)], true, 0);
//! assert!(p.fresh && clock.now_ns() == 1_000_000_000);
//! let input = clock.input([Some(&s), Some(&s)], &p, true, 0, 7);
//! assert!(input.scan.is_some() && input.scan_received_ns == 7);
//! ```

use crate::config::Config;
use crate::frame_input::FrameInput;
use crate::pairing::{PairJudge, Pairing, SweepView};
use tunnel_ipc::LidarSample;

/// Pairing and the frame clock of one run.
#[derive(Debug, Clone, Copy)]
pub struct FrameClock {
    pairing: PairJudge,
    now_ns: u64,
    period_ns: u64,
}

impl FrameClock {
    /// The clock of a run of `config`, at 0 before the first frame.
    pub fn new(config: &Config) -> Self {
        Self {
            pairing: PairJudge::new(
                config.lidar.max_pair_skew_ns(),
                config.health.max_scan_age_ns(),
            ),
            now_ns: 0,
            period_ns: config.frame.period_ns(),
        }
    }

    /// The frame clock, ns: the sweeps' clock in lock-step, CLOCK_MONOTONIC
    /// time-triggered.
    pub fn now_ns(&self) -> u64 {
        self.now_ns
    }

    /// Judges the newest sweeps (top, bottom; time-triggered against the
    /// frame's start `start_ns`, lock-step against each LiDAR's previous
    /// stamp) and advances the frame clock.
    pub fn advance(
        &mut self,
        sweeps: [Option<&LidarSample>; 2],
        lock_step: bool,
        start_ns: u64,
    ) -> Pairing {
        let views = sweeps.map(|s| {
            s.map(|s| SweepView {
                seq: s.seq,
                stamp_ns: s.scan.stamp_ns,
                end_ns: s.end_ns(),
            })
        });
        let p = self.pairing.judge(views, (!lock_step).then_some(start_ns));
        self.now_ns = if !lock_step {
            start_ns
        } else if p.new_sweep && !p.stale && p.reference_ns > self.now_ns {
            p.reference_ns
        } else {
            self.now_ns.saturating_add(self.period_ns)
        };
        p
    }

    /// The frame's input on those sweeps and their pairing `p` (released at
    /// `release_ns` when time-triggered; sweeps taken at `received_ns`).
    /// No late release, IMU restart or truth: the caller sets those.
    pub fn input<'a>(
        &self,
        sweeps: [Option<&'a LidarSample>; 2],
        p: &Pairing,
        lock_step: bool,
        release_ns: u64,
        received_ns: u64,
    ) -> FrameInput<'a> {
        let release_ns = if lock_step { self.now_ns } else { release_ns };
        FrameInput::paired(self.now_ns, release_ns, sweeps, p, received_ns)
    }
}
