//! What the runner hands to one frame: the clocks and the newest scan, read in place.

use tunnel_ipc::ScanSample;

/// What the runner hands to one frame.
#[derive(Debug, Clone, Copy)]
pub struct FrameInput<'a> {
    /// Frame clock, ns: CLOCK_MONOTONIC when time-triggered; the scan's own
    /// clock when data-triggered (so simulated time drives the controller).
    pub now_ns: u64,
    /// Scheduled release of the frame, ns (equal to `now_ns` in lock-step).
    pub release_ns: u64,
    /// A scan newer than the last frame's, read in place from shared memory.
    pub scan: Option<&'a ScanSample>,
    /// `scan`'s stamp is implausible (frozen, back, too old or ahead:
    /// [`crate::freshness`]): the frame answers it (its seq goes into the
    /// command) with Hover and does not perceive it.
    pub stale_scan: bool,
    /// The frame was released later than `health.max_release_lateness_periods`
    /// (judged only time-triggered on SCHED_FIFO: [`crate::Executive::judge_release_lateness`]).
    pub late_release: bool,
    /// When the runner took that scan from its subscriber, CLOCK_MONOTONIC ns.
    pub scan_received_ns: u64,
    /// Ground-truth ψd for that scan, rad (bench only).
    pub truth_psi_rad: Option<f32>,
    /// The IMU samples of this frame come from another publisher than the
    /// last frame's (a restarted driver or plant, whose clock began again):
    /// the attitude filter starts over instead of refusing its stamps.
    pub imu_restarted: bool,
}
