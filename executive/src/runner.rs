//! The executive's loop over iceoryx2: takes the newest sweep of each LiDAR
//! and the IMU samples zero-copy, pairs the sweeps ([`crate::pairing`]), runs
//! one [`Frame`], loans the command and telemetry entries of
//! the output board, writes them in place and publishes them (then wakes the
//! consumers on the command event).
//!
//! Two release modes share everything but the trigger: time-triggered at the
//! configured rate on absolute deadlines ([`tunnel_timing::PeriodicRelease`]),
//! or data-triggered lock-step, where a frame starts when the plant announces
//! the sweeps of one instant on the `scan` event (and after
//! `data_timeout_periods` without one, so a dead sensor still ends in Hover).
//!
//! The newest sweep of each LiDAR is held in place (an iceoryx2 sample)
//! until a newer one arrives, so a frame whose top sweep is new pairs it with
//! the bottom sweep it already has.
//!
//! In time-triggered mode the command is stamped (`CommandSample::stamp_ns`)
//! just before it is published, so a consumer's `now − stamp_ns` is the IPC
//! latency (in lock-step the stamp stays the frame's simulated time). For
//! certification runs, [`Executive::record_frames`] keeps one [`FrameRecord`]
//! per frame in a buffer allocated before the first frame.
//!
//! Each run has a random epoch ([`tunnel_ipc::epoch`]), written into every
//! command and telemetry sample and announced by the board's initial Hover;
//! every orderly end of a run ([`Executive::run`] returning, or the
//! executive being dropped) publishes a last Hover with reason STOPPED, so a
//! consumer holds position at once and may take up a new run.

use crate::config::{Config, Estimator, ReleaseMode};
use crate::frame::{Frame, FrameError, FrameInput};
use crate::frame_clock::FrameClock;
use crate::health::Decision;
use crate::pairing::Pairing;
use crate::signals::termination_requested;
use crate::tap::{StepKind, StepTap, Tap, TapReader, TapRecord};
use core::time::Duration;
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use tunnel_ipc::{
    BRANCH_TOPIC, BranchSample, Bus, BusError, COMMAND, FC_LINK_TOPIC, FcLinkSample, IMU_TOPIC,
    ImuSample, LidarSample, Mode, Mount, OutputWriter, Reason, SCAN, TRUTH_TOPIC, TruthSample,
    Zeroed,
};
use tunnel_tasks::junction::Branch;
use tunnel_timing::{
    HistogramBounds, LatencyHistogram, MAX_TASKS, PercentilesUs, PeriodicRelease, TaskSummary,
    now_ns,
};

/// Why the executive stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A service or port could not be opened.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// The frame could not be built.
    #[error(transparent)]
    Frame(#[from] FrameError),
    /// The frame clock could not be set up.
    #[error("frame clock: {0}")]
    Release(#[from] tunnel_timing::ReleaseCreateError),
    /// A histogram could not be created.
    #[error("histogram: {0}")]
    Histogram(#[from] tunnel_timing::HistogramCreateError),
}

/// The ports of one executive.
pub struct Ports<S: Service> {
    scans: [Subscriber<S, LidarSample, ()>; 2],
    imu: Subscriber<S, ImuSample, ()>,
    fc_link: Subscriber<S, FcLinkSample, ()>,
    branch: Subscriber<S, BranchSample, ()>,
    truth: Option<Subscriber<S, TruthSample, ()>>,
    outputs: OutputWriter<S>,
    scan_listener: Listener<S>,
    command_notifier: Notifier<S>,
}

impl<S: Service> Ports<S> {
    /// Opens every port the executive needs on `bus`; the truth subscriber
    /// only when the truth estimator is configured. The output board is
    /// created for the run `epoch`.
    pub fn open(bus: &Bus<S>, with_truth: bool, epoch: u64) -> Result<Self, BusError> {
        Ok(Self {
            scans: [
                bus.subscriber(&Mount::Top.topic())?,
                bus.subscriber(&Mount::Bottom.topic())?,
            ],
            imu: bus.subscriber(&IMU_TOPIC)?,
            fc_link: bus.subscriber(&FC_LINK_TOPIC)?,
            branch: bus.subscriber(&BRANCH_TOPIC)?,
            truth: if with_truth {
                Some(bus.subscriber(&TRUTH_TOPIC)?)
            } else {
                None
            },
            outputs: bus.claim_output_board(epoch, BOARD_CLAIM_WAIT)?,
            scan_listener: bus.listener(SCAN)?,
            command_notifier: bus.notifier(COMMAND)?,
        })
    }
}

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
    /// command and ran no frame ([`Frame::hold`]).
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

/// The frame clock of a time-triggered run ([`Executive::time_trigger`]).
#[derive(Debug)]
pub struct TimeTrigger {
    release: PeriodicRelease,
    aligned: bool,
}

/// What the loop knows of a frame's release before running it.
#[derive(Debug, Clone, Copy)]
struct ReleaseInfo {
    scheduled_ns: u64,
    actual_ns: u64,
    missed: u64,
    called_late: bool,
}

/// Histograms and counters filled every frame (preallocated).
struct Stats {
    release_jitter: LatencyHistogram,
    frame_time: LatencyHistogram,
    scan_age: LatencyHistogram,
    processing_latency: LatencyHistogram,
    hover_frames: u64,
    degraded_frames: u64,
    cycle_slips: u64,
    deadline_misses: u64,
    transitions: u64,
    ipc_errors: u64,
    data_timeouts: u64,
    stale_stamps: u64,
    late_releases: u64,
    spurious_wakeups: u64,
    scan_writer_changes: u64,
    lidar_missing_frames: u64,
    fc_link_lost_frames: u64,
    branch_commands_refused: u64,
}

/// The cyclic executive: configuration, frame, ports and statistics.
pub struct Executive<S: Service> {
    config: Config,
    frame: Box<Frame>,
    ports: Ports<S>,
    stats: Stats,
    clock: FrameClock,
    /// The newest sweep of each LiDAR, held in place until a newer one comes.
    sweeps: [Option<Sample<S, LidarSample, ()>>; 2],
    /// Release lateness that makes a frame hover, ns (`None`: not judged).
    late_bound_ns: Option<u64>,
    records: Vec<FrameRecord>,
    recording: bool,
    dropped_records: u64,
    epoch: u64,
    scan_writers: [Option<UniquePublisherId>; 2],
    imu_writer: Option<UniquePublisherId>,
    /// The newest flight-controller link report said the link is lost.
    fc_link_lost_now: bool,
    /// The newest valid branch command (`None`: none yet).
    branch_now: Option<Branch>,
    imu_batch: Box<[ImuSample; IMU_BATCH]>,
    tap: Option<Tap>,
    tap_block: Option<u64>,
    stopped: bool,
}

/// Most wake-ups of the scan event one lock-step wait goes through (a bound
/// on the loop; a notifier gone mad ends the wait as a timeout).
const MAX_WAKEUPS: u32 = 64;

/// How long a starting run waits for the readers of an ended run to let go of the
/// output board before the board counts as another's (start-up only).
const BOARD_CLAIM_WAIT: Duration = Duration::from_secs(2);

/// Most IMU samples one frame takes: the subscriber's whole queue.
const IMU_BATCH: usize = IMU_TOPIC.buffer + 1;

impl<S: Service> Executive<S> {
    /// Builds the frame and opens the ports; allocates every buffer.
    pub fn new(config: Config, bus: &Bus<S>) -> Result<Self, RunError> {
        let frame = Box::new(Frame::new(&config)?);
        Self::with_frame(config, frame, bus)
    }

    /// As [`Executive::new`], with a frame built by the caller.
    pub fn with_frame(config: Config, frame: Box<Frame>, bus: &Bus<S>) -> Result<Self, RunError> {
        let epoch = tunnel_ipc::random_epoch();
        let ports = Ports::open(bus, config.estimator.primary == Estimator::Truth, epoch)?;
        let bounds = HistogramBounds::default();
        let stats = Stats {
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
        };
        Ok(Self {
            clock: FrameClock::new(&config),
            config,
            frame,
            ports,
            stats,
            sweeps: [None, None],
            late_bound_ns: None,
            records: Vec::new(),
            recording: false,
            dropped_records: 0,
            epoch,
            scan_writers: [None, None],
            imu_writer: None,
            fc_link_lost_now: false,
            branch_now: None,
            imu_batch: Box::new([ImuSample::zeroed(); IMU_BATCH]),
            tap: None,
            tap_block: None,
            stopped: false,
        })
    }

    /// Hands a copy of every step's inputs and outputs to the flight
    /// recorder through a queue of `capacity` records ([`crate::tap`];
    /// allocated here, before the first frame). The recorder drains the
    /// returned reader on its own thread.
    pub fn tap(&mut self, capacity: usize) -> TapReader {
        let (tap, reader) = Tap::with_capacity(capacity);
        self.tap = Some(tap);
        reader
    }

    /// Records only every other block of `frames` frames (the first block
    /// recorded), so certification compares frames with and without the tap
    /// in one run ([`FrameRecord::tapped`]).
    pub fn alternate_tap(&mut self, frames: u64) {
        self.tap_block = Some(frames.max(1));
    }

    /// Steps the recorder did not get because its queue was full.
    pub fn record_dropped_frames(&self) -> u64 {
        self.tap.as_ref().map_or(0, Tap::dropped_frames)
    }

    /// Starts a step of the tap (whether it is recorded).
    fn tap_begin(&mut self) {
        if let Some(t) = &mut self.tap {
            if let Some(block) = self.tap_block {
                t.set_paused((self.frame.frames() / block) % 2 == 1);
            }
            t.begin();
        }
    }

    /// Pushes one record to the tap, if there is one.
    fn tap_push(&mut self, record: TapRecord) {
        if let Some(t) = &mut self.tap {
            t.push(record);
        }
    }

    /// Records a hold or the stop and the command it wrote.
    fn tap_hold(&mut self, kind: StepKind, command: &tunnel_ipc::CommandSample) {
        if self.tap.is_none() {
            return;
        }
        self.tap_begin();
        let step = StepTap {
            received_ns: now_ns(),
            lock_step: self.config.frame.release == ReleaseMode::Data,
            ..StepTap::hold(kind, self.clock.now_ns())
        };
        self.tap_push(TapRecord::Step(step));
        self.tap_push(TapRecord::Command(*command));
    }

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

    /// This run's epoch, in every command and telemetry sample it writes.
    pub fn epoch(&self) -> u64 {
        self.epoch
    }

    /// Publishes the last command of the run: Hover, reason STOPPED (once;
    /// [`Executive::run`] and dropping the executive call it).
    pub fn stop(&mut self) {
        if self.stopped {
            return;
        }
        self.stopped = true;
        let Some(mut loan) = self.ports.outputs.loan() else {
            self.stats.ipc_errors += 1;
            return;
        };
        let (command, _) = loan.payloads();
        self.frame.hold(self.clock.now_ns(), command);
        command.reason = Reason::STOPPED.0;
        command.epoch = self.epoch;
        let sent = *command;
        self.ports.outputs.publish_command(loan);
        self.tap_hold(StepKind::Stop, &sent);
        if self.ports.command_notifier.notify().is_err() {
            self.stats.ipc_errors += 1;
        }
    }

    /// Lock-step wake-ups of the scan event without a scan, before the data
    /// timeout, so far: waited through, not timeouts.
    pub fn spurious_wakeups(&self) -> u64 {
        self.stats.spurious_wakeups
    }

    /// The frame (its budgets and last decision).
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// Runs until SIGINT/SIGTERM or `max_frames` frames, in the configured
    /// release mode, then publishes the run's last Hover ([`Executive::stop`]).
    pub fn run(&mut self, max_frames: Option<u64>) -> Result<RunSummary, RunError> {
        let summary = self.run_frames(max_frames);
        self.stop();
        summary
    }

    fn run_frames(&mut self, max_frames: Option<u64>) -> Result<RunSummary, RunError> {
        self.frame.warm_up();
        match self.config.frame.release {
            ReleaseMode::Time => self.run_time_triggered(max_frames),
            ReleaseMode::Data => {
                while !termination_requested() && max_frames.is_none_or(|m| self.frame.frames() < m)
                {
                    self.step_data_triggered();
                }
                Ok(self.summary())
            }
        }
    }

    fn run_time_triggered(&mut self, max_frames: Option<u64>) -> Result<RunSummary, RunError> {
        let mut trigger = self.time_trigger()?;
        while !termination_requested() && max_frames.is_none_or(|m| self.frame.frames() < m) {
            self.step_time_triggered(&mut trigger);
        }
        Ok(self.summary())
    }

    /// The frame clock of a time-triggered run, its first release one period
    /// from now (setup: call before the loop).
    pub fn time_trigger(&self) -> Result<TimeTrigger, RunError> {
        Ok(TimeTrigger {
            release: PeriodicRelease::starting_now(self.config.frame.period_ns())?,
            aligned: false,
        })
    }

    /// Judge each time-triggered frame's release lateness against
    /// `health.max_release_lateness_periods` (Hover, OVERRUN, when late). Turn it on
    /// when the frame thread runs SCHED_FIFO: only then does a late release
    /// mean the executive was held off its CPU, not ordinary scheduling.
    pub fn judge_release_lateness(&mut self, on: bool) {
        let h = &self.config.health;
        self.late_bound_ns = on.then(|| h.max_release_lateness_ns(self.config.frame.period_ns()));
    }

    /// Time-triggered: waits for the next release of `trigger`, then runs one
    /// frame on whatever the subscribers hold (with `align_to_scan`, the
    /// first fresh scan shifts the clock to its phase). The loop of
    /// [`Executive::run`] in time mode is exactly this, repeated. Returns the
    /// decision of the frame.
    pub fn step_time_triggered(&mut self, trigger: &mut TimeTrigger) -> Decision {
        let r = trigger.release.wait_next();
        self.stats.release_jitter.record(r.jitter_ns());
        self.stats.cycle_slips += r.missed;
        if r.called_late {
            self.stats.deadline_misses += 1;
        }
        let info = ReleaseInfo {
            scheduled_ns: r.scheduled_ns,
            actual_ns: r.actual_ns,
            missed: r.missed,
            called_late: r.called_late,
        };
        let stamp = self.step(info, false);
        if self.config.frame.align_to_scan
            && !trigger.aligned
            && let Some(stamp) = stamp
        {
            let offset_ns = u64::from(self.config.frame.scan_phase_offset_us) * 1000;
            trigger.release.align_to(stamp.saturating_add(offset_ns));
            trigger.aligned = true;
        }
        self.frame.last_decision()
    }

    /// Lock-step: waits for a scan (at most `data_timeout_periods`), then runs
    /// one frame; without one, publishes a Hover command and runs no frame
    /// ([`Frame::hold`]): the plant may be dead, or only slow, and a slow plant
    /// then resumes the same flight. A wake-up of the scan event without a
    /// sample is not a timeout: the wait goes on for the time left.
    /// Returns the decision of what was published.
    pub fn step_data_triggered(&mut self) -> Decision {
        if !self.wait_for_scan() {
            self.hold();
            return self.frame.last_decision();
        }
        let start = now_ns();
        let info = ReleaseInfo {
            scheduled_ns: start,
            actual_ns: start,
            missed: 0,
            called_late: false,
        };
        self.step(info, true);
        self.frame.last_decision()
    }

    /// Lock-step: whether a scan arrived within the data timeout from now.
    /// Wake-ups without a sample before the deadline are counted and waited
    /// through (at most [`MAX_WAKEUPS`] of them).
    fn wait_for_scan(&mut self) -> bool {
        let deadline_ns = now_ns().saturating_add(self.config.frame.data_timeout_ns());
        let mut arrived = self.sweep_waiting();
        for _ in 0..MAX_WAKEUPS {
            let left_ns = deadline_ns.saturating_sub(now_ns());
            if arrived || left_ns == 0 {
                break;
            }
            let left = Duration::from_nanos(left_ns);
            if tunnel_ipc::wait::wait_at_most(&self.ports.scan_listener, |_| {}, left).is_err() {
                self.stats.ipc_errors += 1;
            }
            arrived = self.sweep_waiting();
            if !arrived && now_ns() < deadline_ns {
                self.stats.spurious_wakeups += 1;
            }
        }
        // Consume any further wake-ups so the next wait really waits.
        let _ = self.ports.scan_listener.try_wait(|_| {});
        arrived
    }

    /// Whether either LiDAR's subscriber holds a sweep not yet taken.
    fn sweep_waiting(&self) -> bool {
        self.ports
            .scans
            .iter()
            .any(|s| s.has_samples().unwrap_or(false))
    }

    /// Lock-step without a scan: publishes the Hover of [`Frame::hold`].
    fn hold(&mut self) {
        let Some(mut loan) = self.ports.outputs.loan() else {
            self.stats.ipc_errors += 1;
            return;
        };
        let (command, _) = loan.payloads();
        let decision = self.frame.hold(self.clock.now_ns(), command);
        command.epoch = self.epoch;
        let sent = *command;
        // Not a frame: the telemetry entry keeps the last frame's.
        self.ports.outputs.publish_command(loan);
        self.tap_hold(StepKind::Hold, &sent);
        if self.ports.command_notifier.notify().is_err() {
            self.stats.ipc_errors += 1;
        }
        self.stats.data_timeouts += 1;
        if decision.changed {
            self.stats.transitions += 1;
            crate::transition_log::log(self.frame.frames(), &decision);
        }
    }

    /// One frame; returns the reference instant of the pair it perceived, if
    /// a new one.
    fn step(&mut self, release: ReleaseInfo, lock_step: bool) -> Option<u64> {
        let (release_ns, start_ns) = (release.scheduled_ns, release.actual_ns);
        self.tap_begin();
        for mount in Mount::BOTH {
            self.take_newest_sweep(mount);
        }
        let received_ns = now_ns();
        // Judged against the frame clock in time mode; lock-step judges each
        // stamp against that LiDAR's previous one (the stamps are the clock).
        // Frame clock: the sweeps' clock in lock-step (simulated time), else
        // CLOCK_MONOTONIC.
        let views = self.sweeps.each_ref().map(|s| s.as_deref());
        let p = self.clock.advance(views, lock_step, start_ns);
        self.count_pairing(&p);
        let truth_psi = self.truth_at(p);
        let fresh_stamp = p.fresh.then_some(p.reference_ns);
        let scan_age = if lock_step {
            None
        } else {
            fresh_stamp.map(|stamp| start_ns.saturating_sub(stamp))
        };
        if let Some(age) = scan_age {
            self.stats.scan_age.record(age);
        }
        let (imu_count, imu_restarted) = self.drain_imu();
        let fc_link_lost = self.fc_link_lost();
        let branch = self.branch_command();
        let late_release = !lock_step
            && self
                .late_bound_ns
                .is_some_and(|bound| start_ns.saturating_sub(release_ns) > bound);
        if late_release {
            self.stats.late_releases += 1;
        }
        let sweeps = self.sweeps.each_ref().map(|s| s.as_deref());
        let input = FrameInput {
            late_release,
            truth_psi_rad: truth_psi,
            imu_restarted,
            fc_link_lost,
            branch,
            ..self
                .clock
                .input(sweeps, &p, lock_step, release_ns, received_ns)
        };
        let batch = self.imu_batch.get(..imu_count).unwrap_or(&[]);
        let mut imu = batch.iter().copied();

        let Some(mut loan) = self.ports.outputs.loan() else {
            // Unreachable (the loan is always returned below); counted, not fatal.
            self.stats.ipc_errors += 1;
            return None;
        };
        let (command, telemetry) = loan.payloads();
        let decision = self.frame.run(&input, &mut imu, command, telemetry);
        command.epoch = self.epoch;
        telemetry.epoch = self.epoch;
        telemetry.record_dropped_frames = self.record_dropped_frames();
        // Time mode: stamp the command as it is published (IPC latency at the
        // consumer is then `now − stamp_ns`); lock-step keeps simulated time.
        let publish_ns = now_ns();
        if !lock_step {
            command.stamp_ns = publish_ns;
        }
        if let Some(tap) = &mut self.tap {
            tap.push(TapRecord::Step(StepTap {
                kind: StepKind::Frame,
                lock_step,
                release_ns,
                start_ns,
                received_ns,
                now_ns: input.now_ns,
                late_release,
                imu_restarted,
                fc_link_lost,
                branch,
                truth_psi_rad: truth_psi,
                overrun: telemetry.overrun != 0,
                dropped_before: 0,
            }));
            tap.push(TapRecord::Command(*command));
            tap.push(TapRecord::Telemetry(*telemetry));
        }
        self.ports.outputs.publish(loan);
        if self.ports.command_notifier.notify().is_err() {
            self.stats.ipc_errors += 1;
        }
        let processing = p.fresh.then(|| now_ns().saturating_sub(received_ns));
        if let Some(p) = processing {
            self.stats.processing_latency.record(p);
        }
        let frame_time_ns = now_ns().saturating_sub(start_ns);
        self.stats.frame_time.record(frame_time_ns);
        if self.recording {
            self.record_frame(FrameRecord {
                seq: self.frame.frames(),
                scheduled_ns: release_ns,
                actual_ns: start_ns,
                missed: release.missed,
                called_late: release.called_late,
                frame_time_ns,
                scan_stamp_ns: fresh_stamp,
                scan_age_ns: scan_age,
                processing_ns: processing,
                publish_ns,
                task_ns: [None; MAX_TASKS],
                task_cpu_ns: [None; MAX_TASKS],
                overrun: frame_time_ns > u64::from(self.config.budgets.frame_us) * 1000,
                mode: decision.mode as u8,
                tapped: self.tap.as_ref().is_some_and(Tap::is_open),
            });
        }
        match decision.mode {
            Mode::Hover => self.stats.hover_frames += 1,
            Mode::Degraded => self.stats.degraded_frames += 1,
            Mode::Nominal => {}
        }
        if decision.changed {
            self.stats.transitions += 1;
            crate::transition_log::log(self.frame.frames(), &decision);
        }
        fresh_stamp
    }

    /// Takes the IMU queue into the batch (bounded by its capacity): the
    /// number of samples kept, and whether their publisher differs from the
    /// last one's (a restarted source: the samples of the old one before it
    /// are dropped, and the attitude filter starts over).
    fn drain_imu(&mut self) -> (usize, bool) {
        let mut n = 0;
        let mut restarted = false;
        for _ in 0..IMU_BATCH {
            let sample = match self.ports.imu.receive() {
                Ok(Some(s)) => s,
                Ok(None) => break,
                Err(_) => {
                    self.stats.ipc_errors += 1;
                    break;
                }
            };
            let id = sample.header().publisher_id();
            if self.imu_writer != Some(id) {
                if self.imu_writer.is_some() {
                    restarted = true;
                    n = 0;
                    tracing::warn!(
                        "IMU samples now come from another publisher (a restarted driver or plant)"
                    );
                }
                self.imu_writer = Some(id);
            }
            if let Some(slot) = self.imu_batch.get_mut(n) {
                *slot = *sample;
                n += 1;
            }
        }
        if let Some(tap) = &mut self.tap {
            for s in self.imu_batch.iter().take(n) {
                tap.push(TapRecord::Imu(*s));
            }
        }
        (n, restarted)
    }

    /// Whether the newest flight-controller link report (kept from earlier frames when
    /// none came) says the link is lost; such frames are counted.
    fn fc_link_lost(&mut self) -> bool {
        let now = &mut self.fc_link_lost_now;
        let errors = &mut self.stats.ipc_errors;
        drain(&self.ports.fc_link, FC_LINK_TOPIC.buffer, errors, |s| {
            *now = s.lost();
        });
        self.stats.fc_link_lost_frames += u64::from(self.fc_link_lost_now);
        self.fc_link_lost_now
    }

    /// The newest valid branch command (kept from earlier frames when none
    /// came); a code this version does not know is counted and ignored.
    fn branch_command(&mut self) -> Option<Branch> {
        let (now, s) = (&mut self.branch_now, &mut self.stats);
        drain(
            &self.ports.branch,
            BRANCH_TOPIC.buffer,
            &mut s.ipc_errors,
            |b| match b.code() {
                Some(code) => *now = Some(crate::branch::of_code(code)),
                None => s.branch_commands_refused += 1,
            },
        );
        self.branch_now
    }

    /// Takes the newest sweep of `mount`'s subscriber in place (older queued
    /// ones are dropped; the one held is kept when nothing new came).
    fn take_newest_sweep(&mut self, mount: Mount) {
        let k = mount.index();
        for _ in 0..=mount.topic().buffer {
            match self.ports.scans[k].receive() {
                Ok(Some(s)) => {
                    self.note_scan_writer(mount, s.header().publisher_id());
                    if let Some(tap) = &mut self.tap {
                        tap.push(TapRecord::Sweep(mount, *s));
                    }
                    self.sweeps[k] = Some(s);
                }
                Ok(None) => break,
                Err(_) => {
                    self.stats.ipc_errors += 1;
                    break;
                }
            }
        }
    }

    /// Counts what pairing refused or missed this frame.
    fn count_pairing(&mut self, p: &Pairing) {
        if p.stale {
            self.stats.stale_stamps += 1;
        }
        if p.missing {
            self.stats.lidar_missing_frames += 1;
        }
    }

    /// The ground truth of a new pair's reference instant, if the truth
    /// estimator is in use and the plant published it (bench only).
    fn truth_at(&mut self, p: Pairing) -> Option<f32> {
        let truth = self.ports.truth.as_ref()?;
        let mut psi = None;
        for _ in 0..=TRUTH_TOPIC.buffer {
            match truth.receive() {
                Ok(Some(t)) if p.fresh && t.stamp_ns == p.reference_ns => psi = Some(t.psi_d_rad),
                Ok(Some(_)) => {}
                _ => break,
            }
        }
        psi
    }

    /// Counts and logs a change of a LiDAR's publisher (not on its first sweep).
    fn note_scan_writer(&mut self, mount: Mount, id: UniquePublisherId) {
        let writer = &mut self.scan_writers[mount.index()];
        if *writer == Some(id) {
            return;
        }
        if writer.is_some() {
            self.stats.scan_writer_changes += 1;
            tracing::warn!(
                lidar = mount.name(),
                changes = self.stats.scan_writer_changes,
                "sweeps now come from another publisher (a restarted driver or plant)"
            );
        }
        *writer = Some(id);
    }

    /// Fills the task times (wall and CPU) of `rec` with what the frame
    /// measured and keeps it. Frame path: no allocation (the buffer was
    /// reserved by `record_frames`), bounded by `MAX_TASKS`.
    fn record_frame(&mut self, mut rec: FrameRecord) {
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

/// Hands every sample queued on `sub` to `take`, oldest first: at most
/// `buffer + 1` (the whole queue, so the loop is bounded); a receive error is
/// counted in `ipc_errors` and ends the drain.
fn drain<S: Service, T: core::fmt::Debug + ZeroCopySend>(
    sub: &Subscriber<S, T, ()>,
    buffer: usize,
    ipc_errors: &mut u64,
    mut take: impl FnMut(&T),
) {
    for _ in 0..=buffer {
        match sub.receive() {
            Ok(Some(s)) => take(&s),
            Ok(None) => break,
            Err(_) => {
                *ipc_errors += 1;
                break;
            }
        }
    }
}

impl<S: Service> Drop for Executive<S> {
    /// Every orderly exit, an error or unwinding included, ends in Hover.
    fn drop(&mut self) {
        self.stop();
    }
}
