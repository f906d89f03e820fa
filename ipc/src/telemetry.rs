//! `TelemetrySample`: what the executive estimated and decided in one frame,
//! and how long each task took.

use iceoryx2::prelude::*;

/// Capacity of the per-task timing table (the frame's task count is smaller):
/// the budget table's capacity, defined once in `tunnel-timing`.
pub use tunnel_timing::MAX_TASKS;

/// One frame of the executive, for logging, plots and certification.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("tunnel::TelemetrySample/v4")]
pub struct TelemetrySample {
    /// Frame number, +1 per frame.
    pub seq: u64,
    /// Frame start, CLOCK_MONOTONIC nanoseconds.
    pub stamp_ns: u64,
    /// Scheduled release of this frame, ns (equals `stamp_ns` in lock-step).
    pub release_ns: u64,
    /// `seq` of each LiDAR's sweep in the pair used, top then bottom.
    pub scan_seqs: [u64; 2],
    /// Time of the newest beam of that pair, ns: the instant the de-skewed
    /// points describe.
    pub scan_stamp_ns: u64,
    /// When the executive took the newer sweep of the pair from its subscriber, ns.
    pub scan_received_ns: u64,
    /// Frames whose work did not finish before the next release, so far.
    pub cycle_slips: u64,
    /// The executive run that wrote this frame (as [`crate::CommandSample::epoch`]).
    pub epoch: u64,
    /// Frames the flight recorder did not get so far because its queue was
    /// full (0 without a recorder): each such frame is missing from the recording.
    pub record_dropped_frames: u64,
    /// ψd used for control, rad (yaw of the body relative to the tunnel axis).
    pub psi_d_rad: f32,
    /// ψd from the CNN, rad (NaN when not run).
    pub psi_cnn_rad: f32,
    /// ψd from the geometric estimator, rad (NaN when not available).
    pub psi_geometric_rad: f32,
    /// Fit residual of the geometric estimator, m (smaller is better).
    pub geometric_residual_m: f32,
    /// The scan's axis heading minus the heading of travel the forward guard
    /// keeps, rad (NaN without a measurement or with the guard off).
    pub forward_deviation_rad: f32,
    /// The nearer of the two rings' reaches along the flight line, m (NaN
    /// when a ring has no point there).
    pub free_ahead_m: f32,
    /// Roll φ from the attitude filter, rad.
    pub roll_rad: f32,
    /// Pitch θ from the attitude filter, rad.
    pub pitch_rad: f32,
    /// Centre of circle C, lateral coordinate yc, m.
    pub centre_y_m: f32,
    /// Centre of circle C, vertical coordinate zc, m.
    pub centre_z_m: f32,
    /// Radius rc of circle C, m.
    pub radius_m: f32,
    /// Commanded forward velocity, m/s.
    pub vx_mps: f32,
    /// Commanded lateral velocity, m/s.
    pub vy_mps: f32,
    /// Commanded vertical velocity, m/s.
    pub vz_mps: f32,
    /// Commanded yaw rate, rad/s.
    pub yaw_rate_radps: f32,
    /// Newest beam of one sweep of the pair minus the other's, µs (≥ 0).
    pub pair_skew_us: f32,
    /// Whole-frame execution time, µs.
    pub frame_time_us: f32,
    /// Wall time (start to end) of each task of the frame's table, µs (first
    /// `task_count`); budgets bound CPU time, see the executive's summary.
    pub task_time_us: [f32; MAX_TASKS],
    /// Number of tasks in `task_time_us`.
    pub task_count: u32,
    /// Valid 3D points after fusion.
    pub valid_points: u32,
    /// Vertices of the section polygon before simplification.
    pub vertices_before: u32,
    /// Vertices after Ramer–Douglas–Peucker.
    pub vertices_after: u32,
    /// Health reasons (a `Reason` bit set).
    pub reason: u32,
    /// `Mode` code.
    pub mode: u8,
    /// `PsiSource` code of `psi_d_rad`.
    pub psi_source: u8,
    /// 1 when polylabel reached its precision before its cell cap.
    pub polylabel_converged: u8,
    /// 1 when the watchdog saw this frame overrun (a task over its CPU
    /// budget, or the frame over its wall budget): what a replay feeds back.
    pub overrun: u8,
    /// 1 when the forward guard refused the scan's ψd and the frame steered
    /// along the heading of travel.
    pub forward_held: u8,
    /// 1 when a wall across the passage lies within the braking distance.
    pub wall_ahead: u8,
    /// 1 when a second passage opens beside the UAV (a junction in view).
    pub junction: u8,
    /// `BranchCode` of the branch in force for the junctions ahead (a
    /// reserved zero byte before it: recordings without it read `straight`,
    /// which they flew).
    pub branch: u8,
}

impl TelemetrySample {
    /// The command this frame sent, as a [`crate::CommandSample`] with the
    /// frame's `seq` and stamps: what a lock-step plant flies, since it answers
    /// its scan even when a later Hover (a wait without a scan) has replaced
    /// the board's command.
    pub fn command(&self) -> crate::CommandSample {
        crate::CommandSample {
            seq: self.seq,
            stamp_ns: self.stamp_ns,
            scan_seqs: self.scan_seqs,
            scan_stamp_ns: self.scan_stamp_ns,
            epoch: self.epoch,
            vx_mps: self.vx_mps,
            vy_mps: self.vy_mps,
            vz_mps: self.vz_mps,
            yaw_rate_radps: self.yaw_rate_radps,
            reason: self.reason,
            mode: self.mode,
            _pad: [0; 3],
        }
    }
}
