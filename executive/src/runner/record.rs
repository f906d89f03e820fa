//! What a run keeps of itself: the counters and histograms every frame fills
//! (preallocated), one [`FrameRecord`] per frame for certification (in a buffer reserved
//! before the first frame), and the [`RunSummary`] made of them after the loop.

use super::Executive;
use iceoryx2::prelude::*;
use tunnel_timing::{
    HistogramBounds, HistogramCreateError, LatencyHistogram, MAX_TASKS, PercentilesUs, TaskSummary,
};

/// Timing and health counters of a run, for logs and reports.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RunSummary {
    /// Frames run.
    pub frames: u64,
    /// Frames commanded Hover.
    pub hover_frames: u64,
    /// Frames commanded Degraded.
    pub degraded_frames: u64,
    /// Releases skipped because a frame ran past them (time mode).
    pub cycle_slips: u64,
    /// Frames that started after their release had passed (time mode).
    pub deadline_misses: u64,
    /// Task executions whose CPU time exceeded their budget.
    pub overruns: u64,
    /// Task executions whose wall time exceeded their budget while their CPU
    /// time stayed within it (the platform kept the task from running).
    pub stalls: u64,
    /// Mode or reason changes.
    pub transitions: u64,
    /// Receives, waits or notifications that failed.
    pub ipc_errors: u64,
    /// Lock-step waits that ended without a scan: each published a Hover
    /// command and ran no frame ([`crate::Frame::hold`]).
    pub data_timeouts: u64,
    /// New scans refused for their stamp (frozen, back, too old or ahead of
    /// the frame clock: [`crate::freshness`]); each made the frame hover.
    #[serde(default)]
    pub stale_stamps: u64,
    /// Lock-step wake-ups of the scan event without a scan, waited through
    /// (not timeouts).
    #[serde(default)]
    pub spurious_wakeups: u64,
    /// Time-triggered frames released later than
    /// `health.max_release_lateness_periods` (judged on SCHED_FIFO only); each
    /// made the frame hover.
    #[serde(default)]
    pub late_releases: u64,
    /// Times a LiDAR's sweeps started coming from another publisher than
    /// before (a restarted driver or plant, or a writer that replaced a dead one).
    pub scan_writer_changes: u64,
    /// Frames without a pair although a LiDAR spoke (one missing, refused,
    /// too old or too far from the other: [`crate::pairing`]); each hovered.
    #[serde(default)]
    pub lidar_missing_frames: u64,
    /// Frames in which the flight-controller bridge reported the autopilot's heartbeat
    /// lost; each hovered.
    #[serde(default)]
    pub fc_link_lost_frames: u64,
    /// Branch commands refused: a code this version does not know (the
    /// branch in force stayed).
    #[serde(default)]
    pub branch_commands_refused: u64,
    /// Frames (and holds) the flight recorder did not get because its queue
    /// was full ([`crate::tap`]); 0 without a recorder.
    #[serde(default)]
    pub record_dropped_frames: u64,
    /// The longest run of consecutive frames with an overrun (any task over
    /// its CPU budget, or the frame over its wall budget): the watchdog
    /// hovers when it reaches `health.overrun_frames`.
    pub max_consecutive_overrun_frames: u32,
    /// Actual start − scheduled release, µs.
    pub release_jitter_us: PercentilesUs,
    /// Whole frame including publishing, µs.
    pub frame_time_us: PercentilesUs,
    /// Scan stamp → frame start, µs (time mode, same clock as the sensor).
    pub scan_age_us: PercentilesUs,
    /// Scan taken from the subscriber → command sent, µs.
    pub processing_latency_us: PercentilesUs,
    /// Per task: budget, wall-time percentiles, largest CPU time, overruns
    /// and stalls.
    pub tasks: Vec<TaskSummary>,
}

/// One frame's timing, kept by [`Executive::record_frames`] for certification
/// (all times CLOCK_MONOTONIC ns; durations ns).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct FrameRecord {
    /// Frame number (1 for the first frame).
    pub seq: u64,
    /// Scheduled release (time mode; the frame start in lock-step), ns.
    pub scheduled_ns: u64,
    /// Actual frame start, ns.
    pub actual_ns: u64,
    /// Releases skipped at this release because the previous frame ran past
    /// them (cycle slips).
    pub missed: u64,
    /// The release had already passed when the loop asked for it: the
    /// previous frame missed its deadline.
    pub called_late: bool,
    /// Whole frame (receive, tasks, publish), ns.
    pub frame_time_ns: u64,
    /// Stamp of the fresh scan this frame used, ns (`None`: no fresh scan).
    pub scan_stamp_ns: Option<u64>,
    /// Frame start − scan stamp, ns (time mode, fresh scan only).
    pub scan_age_ns: Option<u64>,
    /// Scan taken from the subscriber → command sent, ns (fresh scan only).
    pub processing_ns: Option<u64>,
    /// When the command was published (its stamp in time mode), ns.
    pub publish_ns: u64,
    /// Wall time (response time) of each task of the budget table, ns, in
    /// table order (`None`: the task did not run this frame).
    pub task_ns: [Option<u64>; MAX_TASKS],
    /// CPU time (execution time, what the budget bounds) of each task, ns,
    /// in table order (`None`: the task did not run this frame).
    pub task_cpu_ns: [Option<u64>; MAX_TASKS],
    /// A task's CPU time or the whole frame's wall time was over budget.
    pub overrun: bool,
    /// Mode commanded (`Mode` code).
    pub mode: u8,
    /// The frame handed its copies to the flight recorder's tap.
    #[serde(default)]
    pub tapped: bool,
}

/// Histograms and counters filled every frame (preallocated).
pub(super) struct Stats {
    pub(super) release_jitter: LatencyHistogram,
    pub(super) frame_time: LatencyHistogram,
    pub(super) scan_age: LatencyHistogram,
    pub(super) processing_latency: LatencyHistogram,
    pub(super) hover_frames: u64,
    pub(super) degraded_frames: u64,
    pub(super) cycle_slips: u64,
    pub(super) deadline_misses: u64,
    pub(super) transitions: u64,
    pub(super) ipc_errors: u64,
    pub(super) data_timeouts: u64,
    pub(super) stale_stamps: u64,
    pub(super) late_releases: u64,
    pub(super) spurious_wakeups: u64,
    pub(super) scan_writer_changes: u64,
    pub(super) lidar_missing_frames: u64,
    pub(super) fc_link_lost_frames: u64,
    pub(super) branch_commands_refused: u64,
}

impl Stats {
    /// Empty counters and histograms over `bounds` (allocates: before the first frame).
    pub(super) fn new(bounds: HistogramBounds) -> Result<Self, HistogramCreateError> {
        Ok(Self {
            release_jitter: LatencyHistogram::new(bounds)?,
            frame_time: LatencyHistogram::new(bounds)?,
            scan_age: LatencyHistogram::new(bounds)?,
            processing_latency: LatencyHistogram::new(bounds)?,
            hover_frames: 0,
            degraded_frames: 0,
            cycle_slips: 0,
            deadline_misses: 0,
            transitions: 0,
            ipc_errors: 0,
            data_timeouts: 0,
            stale_stamps: 0,
            late_releases: 0,
            spurious_wakeups: 0,
            scan_writer_changes: 0,
            lidar_missing_frames: 0,
            fc_link_lost_frames: 0,
            branch_commands_refused: 0,
        })
    }
}

impl<S: Service> Executive<S> {
    /// Keeps a [`FrameRecord`] of each of the next `capacity` frames (the
    /// buffer is allocated here, before the first frame; later frames are
    /// counted in [`Executive::dropped_records`] but not kept).
    pub fn record_frames(&mut self, capacity: usize) {
        self.records = Vec::with_capacity(capacity);
        self.recording = true;
    }

    /// The frames recorded so far (see [`Executive::record_frames`]).
    pub fn frame_records(&self) -> &[FrameRecord] {
        &self.records
    }

    /// Frames not recorded because the record buffer was full.
    pub fn dropped_records(&self) -> u64 {
        self.dropped_records
    }

    /// Fills the task times (wall and CPU) of `rec` with what the frame
    /// measured and keeps it. Frame path: no allocation (the buffer was
    /// reserved by `record_frames`), bounded by `MAX_TASKS`.
    pub(super) fn record_frame(&mut self, mut rec: FrameRecord) {
        let slots = rec.task_ns.iter_mut().zip(rec.task_cpu_ns.iter_mut());
        for ((wall, cpu), task) in slots.zip(self.frame.task_records()) {
            if let Some(task) = task {
                *wall = Some(task.time.wall_ns);
                *cpu = Some(task.time.cpu_ns);
                rec.overrun |= task.overrun;
            }
        }
        if self.records.len() < self.records.capacity() {
            self.records.push(rec);
        } else {
            self.dropped_records += 1;
        }
    }

    /// Counters and percentiles so far (allocates: call outside the loop).
    pub fn summary(&self) -> RunSummary {
        let s = &self.stats;
        let budgets = self.frame.budgets();
        RunSummary {
            frames: self.frame.frames(),
            hover_frames: s.hover_frames,
            degraded_frames: s.degraded_frames,
            cycle_slips: s.cycle_slips,
            deadline_misses: s.deadline_misses,
            overruns: budgets.total_overruns(),
            stalls: budgets.total_stalls(),
            transitions: s.transitions,
            ipc_errors: s.ipc_errors,
            data_timeouts: s.data_timeouts,
            stale_stamps: s.stale_stamps,
            spurious_wakeups: s.spurious_wakeups,
            late_releases: s.late_releases,
            scan_writer_changes: s.scan_writer_changes,
            lidar_missing_frames: s.lidar_missing_frames,
            fc_link_lost_frames: s.fc_link_lost_frames,
            branch_commands_refused: s.branch_commands_refused,
            record_dropped_frames: self.record_dropped_frames(),
            max_consecutive_overrun_frames: self.frame.max_consecutive_overrun_frames(),
            release_jitter_us: s.release_jitter.summary(),
            frame_time_us: s.frame_time.summary(),
            scan_age_us: s.scan_age.summary(),
            processing_latency_us: s.processing_latency.summary(),
            tasks: budgets
                .iter()
                .filter_map(|(id, _)| budgets.summary(id))
                .collect(),
        }
    }
}
