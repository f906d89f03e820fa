//! What the runner hands to one frame: the clocks, the newest sweep of each
//! LiDAR read in place, and what pairing made of them ([`crate::pairing`]).

use crate::pairing::Pairing;
use tunnel_ipc::LidarSample;
use tunnel_tasks::junction::Branch;

/// The two sweeps one frame perceives, read in place from shared memory.
#[derive(Debug, Clone, Copy)]
pub struct ScanPair<'a> {
    /// The top LiDAR's newest sweep, then the bottom one's.
    pub lidars: [&'a LidarSample; 2],
    /// The pair's newest beam, ns: the instant the de-skewed points describe.
    pub reference_ns: u64,
}

/// What the runner hands to one frame.
#[derive(Debug, Clone, Copy)]
pub struct FrameInput<'a> {
    /// Frame clock, ns: CLOCK_MONOTONIC when time-triggered; the sweeps' own
    /// clock when data-triggered (so simulated time drives the controller).
    pub now_ns: u64,
    /// Scheduled release of the frame, ns (equal to `now_ns` in lock-step).
    pub release_ns: u64,
    /// A new pair to perceive (`None`: perception does not run this frame).
    pub scan: Option<ScanPair<'a>>,
    /// Some LiDAR's sweep is new this frame, fresh or refused: the command
    /// answers `scan_seqs` (a lock-step plant waits for that answer).
    pub new_sweep: bool,
    /// `seq` of each LiDAR's newest sweep, top then bottom (0: none yet).
    pub scan_seqs: [u64; 2],
    /// Newest beam of those sweeps, ns.
    pub scan_stamp_ns: u64,
    /// Newest beam of one sweep of the pair minus the other's, ns.
    pub pair_skew_ns: u64,
    /// A new sweep's stamp is implausible (frozen, back, too old or ahead:
    /// [`crate::freshness`]): the frame hovers and does not perceive it.
    pub stale_scan: bool,
    /// No pair can be formed although a LiDAR speaks ([`crate::pairing`]).
    pub lidar_missing: bool,
    /// The flight-controller bridge's newest report says the autopilot's heartbeat is
    /// lost ([`tunnel_ipc::FcLinkSample`]).
    pub fc_link_lost: bool,
    /// The newest branch a mission planner commanded on the `branch` service
    /// (`None`: none yet, `[junction] branch` holds).
    pub branch: Option<Branch>,
    /// The frame was released later than `health.max_release_lateness_periods`
    /// (judged only time-triggered on SCHED_FIFO: [`crate::Executive::judge_release_lateness`]).
    pub late_release: bool,
    /// When the runner took the newest sweep from its subscriber, CLOCK_MONOTONIC ns.
    pub scan_received_ns: u64,
    /// Ground-truth ψd at the pair's reference instant, rad (bench only).
    pub truth_psi_rad: Option<f32>,
    /// The IMU samples of this frame come from another publisher than the
    /// last frame's (a restarted driver or plant, whose clock began again):
    /// the attitude filter starts over instead of refusing its stamps.
    pub imu_restarted: bool,
    /// Replay only: the overrun the watchdog saw in this frame when it was
    /// recorded, in place of this run's own timing (`None`: measured). Task
    /// and frame times are the one input of a decision that is wall time.
    pub replayed_overrun: Option<bool>,
}

impl<'a> FrameInput<'a> {
    /// The input of a frame at `now_ns` (released at `release_ns`) on the
    /// newest sweep of each LiDAR (top, bottom) and what pairing made of
    /// them; `received_ns` is when the runner took them. No late release, no
    /// IMU restart, no lost flight-controller link, no branch command and no truth: set those fields
    /// afterwards.
    pub fn paired(
        now_ns: u64,
        release_ns: u64,
        sweeps: [Option<&'a LidarSample>; 2],
        p: &Pairing,
        received_ns: u64,
    ) -> Self {
        let scan = match (sweeps, p.fresh) {
            ([Some(top), Some(bottom)], true) => Some(ScanPair {
                lidars: [top, bottom],
                reference_ns: p.reference_ns,
            }),
            _ => None,
        };
        Self {
            now_ns,
            release_ns,
            scan,
            new_sweep: p.new_sweep,
            scan_seqs: sweeps.map(|s| s.map_or(0, |s| s.seq)),
            scan_stamp_ns: p.reference_ns,
            pair_skew_ns: p.skew_ns,
            stale_scan: p.stale,
            lidar_missing: p.missing,
            fc_link_lost: false,
            branch: None,
            late_release: false,
            scan_received_ns: received_ns,
            truth_psi_rad: None,
            imu_restarted: false,
            replayed_overrun: None,
        }
    }
}
