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

mod ports;
mod record;

use ports::IMU_BATCH;
pub use ports::Ports;
use record::Stats;
pub use record::{FrameRecord, RunSummary};

use crate::config::{Config, Estimator, ReleaseMode};
use crate::frame::{Frame, FrameError, FrameInput};
use crate::frame_clock::FrameClock;
use crate::health::Decision;
use crate::pairing::Pairing;
use crate::signals::termination_requested;
use crate::tap::{StepKind, StepTap, Tap, TapReader, TapRecord};
use core::time::Duration;
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use tunnel_ipc::{Bus, BusError, ImuSample, LidarSample, Mode, Mount, Reason, Zeroed};
use tunnel_tasks::junction::Branch;
use tunnel_timing::{HistogramBounds, MAX_TASKS, PeriodicRelease, now_ns};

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

/// What a frame took in before it ran ([`Executive::step`]).
#[derive(Debug, Clone, Copy)]
struct Taken {
    pairing: Pairing,
    /// When the sweeps were taken from the subscribers, ns.
    received_ns: u64,
    truth_psi_rad: Option<f32>,
    /// Reference instant of a new pair.
    fresh_stamp: Option<u64>,
    /// Frame start − scan stamp (time mode, fresh scan only), ns.
    scan_age_ns: Option<u64>,
    /// IMU samples in the batch.
    imu_count: usize,
    imu_restarted: bool,
    fc_link_lost: bool,
    branch: Option<Branch>,
    late_release: bool,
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
    /// Lock-step: how long a frame waits for the recorder to make room for
    /// its step (`None`: it never waits, and a step without room is dropped).
    tap_wait: Option<Duration>,
    stopped: bool,
}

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
        let stats = Stats::new(HistogramBounds::default())?;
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
            tap_wait: None,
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

    /// Lock-step: before each frame, wait up to `wait` for the recorder to
    /// make room for the step, so a bench flight that outruns its recorder
    /// loses no step (a step still without room is dropped and counted).
    /// Time-triggered frames never wait: their release is the clock's.
    pub fn wait_for_recorder_in_lock_step(&mut self, wait: Duration) {
        self.tap_wait = Some(wait);
    }

    /// Lock-step: waits up to `tap_wait` for the tap to have room for a
    /// whole step ([`Tap::wait_for_room`]).
    fn wait_for_tap_room(&self) {
        if let (Some(tap), Some(wait)) = (&self.tap, self.tap_wait) {
            tap.wait_for_room(wait);
        }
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
        self.wait_for_tap_room();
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

    /// Lock-step without a scan: publishes the Hover of [`Frame::hold`], and
    /// takes a branch command that came: a planner's choice made before the
    /// plant flies is copied out while its publisher still offers it (left in
    /// the queue, it was not received once `tunnel branch` had ended; the tool
    /// stays a few waits long).
    fn hold(&mut self) {
        let _ = self.branch_command();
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
        self.tap_begin();
        let taken = self.take_inputs(&release, lock_step);
        let (decision, publish_ns) = self.run_and_publish(&taken, &release, lock_step)?;
        self.account(&taken, &release, decision, publish_ns);
        taken.fresh_stamp
    }

    /// Takes in what the frame perceives: the newest sweeps (paired), the
    /// truth, the IMU queue, the link report and the branch command.
    fn take_inputs(&mut self, release: &ReleaseInfo, lock_step: bool) -> Taken {
        let start_ns = release.actual_ns;
        for mount in Mount::BOTH {
            self.take_newest_sweep(mount);
        }
        let received_ns = now_ns();
        // Judged against the frame clock in time mode; lock-step judges each
        // stamp against that LiDAR's previous one (the stamps are the clock).
        // Frame clock: the sweeps' clock in lock-step (simulated time), else
        // CLOCK_MONOTONIC.
        let views = self.sweeps.each_ref().map(|s| s.as_deref());
        let pairing = self.clock.advance(views, lock_step, start_ns);
        self.count_pairing(&pairing);
        let truth_psi_rad = self.truth_at(pairing);
        let fresh_stamp = pairing.fresh.then_some(pairing.reference_ns);
        let scan_age_ns = if lock_step {
            None
        } else {
            fresh_stamp.map(|stamp| start_ns.saturating_sub(stamp))
        };
        if let Some(age) = scan_age_ns {
            self.stats.scan_age.record(age);
        }
        let (imu_count, imu_restarted) = self.drain_imu();
        let late_release = !lock_step
            && self
                .late_bound_ns
                .is_some_and(|bound| start_ns.saturating_sub(release.scheduled_ns) > bound);
        if late_release {
            self.stats.late_releases += 1;
        }
        Taken {
            pairing,
            received_ns,
            truth_psi_rad,
            fresh_stamp,
            scan_age_ns,
            imu_count,
            imu_restarted,
            fc_link_lost: self.fc_link_lost(),
            branch: self.branch_command(),
            late_release,
        }
    }

    /// Runs the frame on `taken`, writing its command and telemetry in place
    /// in the board's loan, hands copies to the tap, publishes and wakes the
    /// consumers: the decision and when the command was published (`None`:
    /// no loan, counted).
    fn run_and_publish(
        &mut self,
        taken: &Taken,
        release: &ReleaseInfo,
        lock_step: bool,
    ) -> Option<(Decision, u64)> {
        let sweeps = self.sweeps.each_ref().map(|s| s.as_deref());
        let input = FrameInput {
            late_release: taken.late_release,
            truth_psi_rad: taken.truth_psi_rad,
            imu_restarted: taken.imu_restarted,
            fc_link_lost: taken.fc_link_lost,
            branch: taken.branch,
            ..self.clock.input(
                sweeps,
                &taken.pairing,
                lock_step,
                release.scheduled_ns,
                taken.received_ns,
            )
        };
        let batch = self.imu_batch.get(..taken.imu_count).unwrap_or(&[]);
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
                release_ns: release.scheduled_ns,
                start_ns: release.actual_ns,
                received_ns: taken.received_ns,
                now_ns: input.now_ns,
                late_release: taken.late_release,
                imu_restarted: taken.imu_restarted,
                fc_link_lost: taken.fc_link_lost,
                branch: taken.branch,
                truth_psi_rad: taken.truth_psi_rad,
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
        Some((decision, publish_ns))
    }

    /// Counts the frame's latencies, mode and transition, and keeps its
    /// [`FrameRecord`] when recording.
    fn account(
        &mut self,
        taken: &Taken,
        release: &ReleaseInfo,
        decision: Decision,
        publish_ns: u64,
    ) {
        let processing = taken
            .pairing
            .fresh
            .then(|| now_ns().saturating_sub(taken.received_ns));
        if let Some(p) = processing {
            self.stats.processing_latency.record(p);
        }
        let frame_time_ns = now_ns().saturating_sub(release.actual_ns);
        self.stats.frame_time.record(frame_time_ns);
        if self.recording {
            self.record_frame(FrameRecord {
                seq: self.frame.frames(),
                scheduled_ns: release.scheduled_ns,
                actual_ns: release.actual_ns,
                missed: release.missed,
                called_late: release.called_late,
                frame_time_ns,
                scan_stamp_ns: taken.fresh_stamp,
                scan_age_ns: taken.scan_age_ns,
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
        let notice_frames = (self.config.frame.rate_hz * NO_SWEEP_NOTICE_S) as u64;
        if self.frame.frames() == notice_frames && self.sweeps.iter().all(Option::is_none) {
            crate::transition_log::no_sweep_yet(notice_frames, &self.config.ipc.prefix);
        }
    }
}

/// After this long without any sweep the executive says so, once, s.
const NO_SWEEP_NOTICE_S: f64 = 2.0;

impl<S: Service> Drop for Executive<S> {
    /// Every orderly exit, an error or unwinding included, ends in Hover.
    fn drop(&mut self) {
        self.stop();
    }
}
