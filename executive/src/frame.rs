//! One frame of the executive: the task table of [`crate::table`] run over
//! preallocated state, from the newest scan and IMU samples to one
//! `CommandSample` and one `TelemetrySample` written in place.
//!
//! A frame takes the scan (a new one restarts perception), runs the table
//! ([`Schedule::run`]), lets the watchdog decide on what the tasks observed,
//! and writes the command the decision allows.
//!
//! Nothing here allocates, panics or loops without a bound; the counting
//! allocator test (`executive/tests/alloc.rs`) runs thousands of frames of the
//! flying configuration, in both release modes, with none.
//! A failing task never stops the frame: it becomes a health observation,
//! and the watchdog turns it into a safe command.

pub use crate::angle::wrap_pi;
use crate::config::{Config, Estimator};
pub use crate::frame_error::FrameError;
pub use crate::frame_input::{FrameInput, ScanPair};
use crate::health::{Decision, FrameObservation, Watchdog};
use crate::schedule::Schedule;
use crate::table::TASK_COUNT;
pub use crate::task::fusion::lidar_scan_of;
use crate::task::{Build, FrameData, Step};
use tunnel_ipc::{CommandSample, ImuSample, MAX_TASKS, Mode, Reason, TelemetrySample, Zeroed};
use tunnel_models::YawNet;
use tunnel_tasks::junction::Branch;
use tunnel_timing::{BudgetTable, TaskRecord, now_ns};

/// The executive's per-frame state: every buffer, filter and task, built once.
pub struct Frame {
    estimator: Estimator,
    /// `[junction] branch`: in force until a command replaces it.
    configured_branch: Branch,
    degraded_speed_mps: f32,
    period_s: f32,
    frame_budget_ns: u64,
    schedule: Schedule,
    data: FrameData,
    watchdog: Watchdog,

    seq: u64,
    outputs: u64,
    published: Decision,
    scanned: bool,
    scan_seqs: [u64; 2],
    scan_stamp_ns: u64,
    pair_skew_ns: u64,
    scan_received_ns: u64,
    last_control_ns: Option<u64>,
}

impl Frame {
    /// Builds every task from `config`. The CNN's weights are loaded only when
    /// the configuration uses the CNN (as primary, or as cross-check of the
    /// geometric estimator).
    pub fn new(config: &Config) -> Result<Self, FrameError> {
        config.validate()?;
        let cnn = if config.estimator.uses_cnn() {
            Some(YawNet::load(&config.estimator.weights).map_err(Box::new)?)
        } else {
            None
        };
        Self::with_cnn(config, cnn)
    }

    /// Builds every task, with an already-loaded CNN (or none).
    pub fn with_cnn(config: &Config, cnn: Option<YawNet>) -> Result<Self, FrameError> {
        config.validate()?;
        let schedule = Schedule::new(&mut Build::new(config, cnn))?;
        Ok(Self {
            estimator: config.estimator.primary,
            configured_branch: config.junction.branch,
            degraded_speed_mps: config.health.degraded_speed_mps,
            period_s: config.frame.period_s(),
            frame_budget_ns: u64::from(config.budgets.frame_us) * 1000,
            schedule,
            data: FrameData::new(config),
            watchdog: Watchdog::new(config.health),
            seq: 0,
            outputs: 0,
            published: Decision {
                mode: Mode::Hover,
                reason: Reason::STARTUP,
                changed: false,
            },
            scanned: false,
            scan_seqs: [0; 2],
            scan_stamp_ns: 0,
            pair_skew_ns: 0,
            scan_received_ns: 0,
            last_control_ns: None,
        })
    }

    /// Prepares the calling thread for its first frame (the CNN's buffers are
    /// touched so the first frame runs on warm caches and mapped pages). Call
    /// it on the frame thread before the first frame; `new` warms its own
    /// thread.
    pub fn warm_up(&mut self) {
        self.schedule.warm_up();
    }

    /// The per-task budgets (CPU time), wall-time histograms, overrun and stall counters.
    pub fn budgets(&self) -> &BudgetTable {
        self.schedule.budgets()
    }

    /// Each task's execution (wall and CPU time, overrun) in the latest
    /// frame, in table order (`None`: the task did not run).
    pub fn task_records(&self) -> impl Iterator<Item = Option<TaskRecord>> + '_ {
        self.schedule.last_records()
    }

    /// The decision of the last command written (a frame's, or a [`Frame::hold`]'s);
    /// `changed` says whether its mode or reason differ from the one before.
    pub fn last_decision(&self) -> Decision {
        self.published
    }

    /// The longest run of consecutive frames with an overrun (the watchdog's
    /// count, compared with its `overrun_frames`).
    pub fn max_consecutive_overrun_frames(&self) -> u32 {
        self.watchdog.max_consecutive_overrun_frames()
    }

    /// Frames run so far.
    pub fn frames(&self) -> u64 {
        self.seq
    }

    /// Runs one frame: drains `imu`, runs the task table, and writes the
    /// command and telemetry in place (both are overwritten entirely).
    pub fn run(
        &mut self,
        input: &FrameInput<'_>,
        imu: &mut dyn Iterator<Item = ImuSample>,
        command: &mut CommandSample,
        telemetry: &mut TelemetrySample,
    ) -> Decision {
        let frame_start_ns = now_ns();
        let scan_fresh = self.take_scan(input);
        self.data.start_frame();
        self.data.branch = input.branch.unwrap_or(self.configured_branch);
        let mut step = Step {
            input,
            imu,
            dt_s: self.control_dt_s(input.now_ns),
            data: &mut self.data,
        };
        let task_overrun = self.schedule.run(&mut step, scan_fresh);
        self.last_control_ns = Some(input.now_ns);

        let frame_overrun = now_ns().saturating_sub(frame_start_ns) > self.frame_budget_ns;
        let overrun = input
            .replayed_overrun
            .unwrap_or(task_overrun || frame_overrun);
        let observation = self.observe(input, scan_fresh, overrun);
        let watched = self.watchdog.update(&observation);
        let decision = self.publish(watched);
        let sent = self.allowed(decision.mode);
        if sent != self.data.command {
            // The slew limits continue from what was really commanded.
            self.schedule.commanded_instead(sent);
        }

        self.data.sent_vx_mps = sent[0];
        self.seq += 1;
        let frame_time_us = now_ns().saturating_sub(frame_start_ns) as f32 * 1e-3;
        self.write_command(input.now_ns, decision, sent, command);
        self.write_telemetry(input, decision, sent, frame_time_us, telemetry);
        telemetry.overrun = u8::from(overrun);
        decision
    }

    /// Lock-step, when no scan came within the data timeout: writes a Hover
    /// command (reason STARTUP before the first scan, then
    /// STALE_SCAN) for a plant that may be dead, and runs no task, so the
    /// frame's state — filters, estimates, controller, watchdog — stays as it
    /// was and a plant that was only slow gets the same flight, frame for
    /// frame. `now_ns` is the frame clock of the last frame (simulated time
    /// has not moved).
    pub fn hold(&mut self, now_ns: u64, command: &mut CommandSample) -> Decision {
        let reason = if self.scanned {
            Reason::STALE_SCAN
        } else {
            Reason::STARTUP
        };
        let decision = self.publish(Decision {
            mode: Mode::Hover,
            reason,
            changed: false,
        });
        self.write_command(now_ns, decision, [0.0; 4], command);
        decision
    }

    /// Marks `d` as the decision of the next command, `changed` against the last one.
    fn publish(&mut self, d: Decision) -> Decision {
        let changed = (d.mode, d.reason) != (self.published.mode, self.published.reason);
        self.published = Decision { changed, ..d };
        self.outputs += 1;
        self.published
    }

    /// Writes one command in place (overwritten entirely), numbered by output.
    fn write_command(
        &self,
        now_ns: u64,
        decision: Decision,
        sent: [f32; 4],
        c: &mut CommandSample,
    ) {
        c.seq = self.outputs;
        c.stamp_ns = now_ns;
        c.scan_seqs = self.scan_seqs;
        c.scan_stamp_ns = self.scan_stamp_ns;
        [c.vx_mps, c.vy_mps, c.vz_mps, c.yaw_rate_radps] = sent;
        c.reason = decision.reason.0;
        c.mode = decision.mode as u8;
        c._pad = [0; 3];
    }

    /// Writes one frame's telemetry in place (overwritten entirely), numbered by frame.
    fn write_telemetry(
        &self,
        input: &FrameInput<'_>,
        decision: Decision,
        sent: [f32; 4],
        frame_time_us: f32,
        t: &mut TelemetrySample,
    ) {
        let e = self.data.estimate;
        *t = TelemetrySample::zeroed();
        t.seq = self.seq;
        t.stamp_ns = input.now_ns;
        t.release_ns = input.release_ns;
        t.scan_seqs = self.scan_seqs;
        t.scan_stamp_ns = self.scan_stamp_ns;
        t.pair_skew_us = self.pair_skew_ns as f32 * 1e-3;
        t.scan_received_ns = self.scan_received_ns;
        t.psi_d_rad = e.psi_d_rad;
        t.psi_cnn_rad = e.psi_cnn_rad;
        t.psi_geometric_rad = e.psi_geometric_rad;
        t.geometric_residual_m = e.geometric_residual_m;
        t.forward_deviation_rad = e.forward_deviation_rad;
        t.forward_held = u8::from(e.forward_held);
        t.free_ahead_m = e.free_ahead_m;
        t.wall_ahead = u8::from(e.wall_ahead);
        t.junction = u8::from(e.junction);
        t.branch = crate::branch::code_of(self.data.branch) as u8;
        t.roll_rad = e.attitude.roll_rad;
        t.pitch_rad = e.attitude.pitch_rad;
        if let Some(circle) = e.circle {
            [t.centre_y_m, t.centre_z_m] = circle.center_m;
            t.radius_m = circle.radius_m;
            t.polylabel_converged = u8::from(circle.converged);
        } else {
            t.centre_y_m = f32::NAN;
            t.centre_z_m = f32::NAN;
            t.radius_m = f32::NAN;
        }
        [t.vx_mps, t.vy_mps, t.vz_mps, t.yaw_rate_radps] = sent;
        t.frame_time_us = frame_time_us;
        t.task_time_us = self.task_times_us();
        t.task_count = TASK_COUNT as u32;
        t.valid_points = e.valid_points;
        t.vertices_before = e.vertices_before;
        t.vertices_after = e.vertices_after;
        t.reason = decision.reason.0;
        t.mode = decision.mode as u8;
        t.psi_source = e.psi_source as u8;
    }

    /// Wall time of each task in the latest frame, µs (0 if it did not run).
    fn task_times_us(&self) -> [f32; MAX_TASKS] {
        let mut times_us = [0f32; MAX_TASKS];
        for (t, rec) in times_us.iter_mut().zip(self.task_records()) {
            if let Some(rec) = rec {
                *t = rec.time.wall_ns as f32 * 1e-3;
            }
        }
        times_us
    }

    /// Notes the sweeps the command answers (when one is new) and whether a
    /// new pair is to be perceived: returns whether perception runs.
    fn take_scan(&mut self, input: &FrameInput<'_>) -> bool {
        if input.new_sweep {
            self.scan_seqs = input.scan_seqs;
            self.scan_stamp_ns = input.scan_stamp_ns;
            self.scan_received_ns = input.scan_received_ns;
        }
        if input.scan.is_none() {
            return false;
        }
        self.pair_skew_ns = input.pair_skew_ns;
        self.scanned = true;
        self.data.start_perception(input.scan_stamp_ns);
        true
    }

    /// Time since the last control step (the period before the first, at
    /// most 0.1 s), s.
    fn control_dt_s(&self, now_ns: u64) -> f32 {
        match self.last_control_ns {
            Some(t) if now_ns > t => ((now_ns - t) as f32 * 1e-9).min(0.1),
            _ => self.period_s,
        }
    }

    /// What the watchdog judges this frame by.
    fn observe(&self, input: &FrameInput<'_>, scan_fresh: bool, overrun: bool) -> FrameObservation {
        let d = &self.data;
        let e = &d.estimate;
        FrameObservation {
            scan_fresh,
            scan_stale_stamp: input.stale_scan,
            lidar_missing: input.lidar_missing,
            fc_link_lost: input.fc_link_lost,
            late_release: input.late_release,
            imu_fresh: d.imu_fresh,
            overrun,
            estimates_valid: e.valid && d.control_ok && e.attitude.roll_rad.is_finite(),
            valid_points: e.valid_points,
            disagreement_rad: e.disagreement_rad,
            radius_m: e.circle.map_or(f32::NAN, |c| c.radius_m),
            outside_envelope: e.outside_envelope,
            implausible_scan: e.implausible_scan,
            heading_held: e.forward_held,
            wall_ahead: e.wall_ahead,
            turning_into_branch: e.turning_into_branch,
            wall_beside_passage: e.wall_beside_passage,
        }
    }

    /// The command `mode` allows of the control law's: none in Hover, at
    /// most the degraded speed forward in Degraded.
    fn allowed(&self, mode: Mode) -> [f32; 4] {
        let cmd = self.data.command;
        match mode {
            Mode::Hover => [0.0; 4],
            Mode::Degraded => [cmd[0].min(self.degraded_speed_mps), cmd[1], cmd[2], cmd[3]],
            Mode::Nominal => cmd,
        }
    }
}

impl core::fmt::Debug for Frame {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Frame")
            .field("estimator", &self.estimator)
            .field("frames", &self.seq)
            .field("decision", &self.watchdog.last())
            .finish_non_exhaustive()
    }
}
