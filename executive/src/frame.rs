//! One frame of the executive: the task table of [`crate::table`] run over
//! preallocated state, from the newest scan and IMU samples to one
//! `CommandSample` and one `TelemetrySample` written in place.
//!
//! Nothing here allocates, panics or loops without a bound; the counting
//! allocator test (`executive/tests/alloc.rs`) runs 10 000 frames with none.
//! A failing task never stops the frame: it becomes a health observation,
//! and the watchdog turns it into a safe command.

use crate::config::{Config, Estimator};
use crate::fallback::Fallback;
use crate::health::{Decision, FrameObservation, Watchdog};
use crate::table::{TABLE, Task};
use tunnel_ipc::{
    CommandSample, ImuSample, LidarGeometry, LidarScan, MAX_TASKS, Mode, PsiSource, Reason,
    ScanSample, TelemetrySample, Zeroed,
};
use tunnel_models::{GeometricYaw, YawNet};
use tunnel_tasks::PointCloud;
use tunnel_tasks::attitude::{AttitudeEstimate, AttitudeFilter};
use tunnel_tasks::control::Controller;
use tunnel_tasks::fusion::Fusion;
use tunnel_tasks::polylabel::{InscribedCircle, Polylabel};
use tunnel_tasks::raster::{IMAGE_LEN, Image, raster};
use tunnel_tasks::rdp::Rdp;
use tunnel_tasks::section::{SectionExtractor, SectionPolygon};
use tunnel_timing::{BudgetTable, HistogramBounds, TaskId, now_ns};

/// Why a [`Frame`] could not be built.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// The CNN's weights could not be loaded.
    #[error("loading the yaw CNN")]
    Weights(#[from] Box<tunnel_models::weights::WeightsError>),
    /// The budget table could not be built.
    #[error("building the budget table")]
    Budget(#[from] tunnel_timing::BudgetAddError),
    /// The controller rejected its configuration.
    #[error("configuring the controller")]
    Control(#[from] tunnel_tasks::control::ControlConfigError),
}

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
    /// When the runner took that scan from its subscriber, CLOCK_MONOTONIC ns.
    pub scan_received_ns: u64,
    /// Ground-truth ψd for that scan, rad (bench only).
    pub truth_psi_rad: Option<f32>,
}

/// The executive's per-frame state: every buffer, filter and task, built once.
pub struct Frame {
    estimator: Estimator,
    cross_check: bool,
    strict_lidar: bool,
    expected: [LidarGeometry; 2],
    epsilon_m: f32,
    precision_m: f32,
    degraded_speed_mps: f32,
    disagree_rad: f32,
    fallback: Fallback,
    period_s: f32,
    frame_budget_ns: u64,

    attitude: AttitudeFilter,
    fusion: Fusion,
    cloud: PointCloud,
    image: Box<Image>,
    cnn: Option<YawNet>,
    geometric: GeometricYaw,
    section: SectionExtractor,
    polygon: SectionPolygon,
    rdp: Rdp,
    simplified: SectionPolygon,
    polylabel: Polylabel,
    controller: Controller,
    watchdog: Watchdog,
    budgets: BudgetTable,
    task_ids: [TaskId; TABLE.len()],

    seq: u64,
    outputs: u64,
    published: Decision,
    scanned: bool,
    scan_seq: u64,
    scan_stamp_ns: u64,
    scan_received_ns: u64,
    last_control_ns: Option<u64>,
    estimate: Estimate,
}

/// The newest perception results, kept for frames without a new scan.
#[derive(Debug, Clone, Copy)]
struct Estimate {
    attitude: AttitudeEstimate,
    psi_d_rad: f32,
    psi_source: PsiSource,
    psi_cnn_rad: f32,
    psi_geometric_rad: f32,
    geometric_residual_m: f32,
    circle: Option<InscribedCircle>,
    valid_points: u32,
    vertices_before: u32,
    vertices_after: u32,
    valid: bool,
}

/// An empty scan (no ranges) declaring `geometry`.
pub fn lidar_scan_of(geometry: LidarGeometry) -> LidarScan {
    let mut s = LidarScan::zeroed();
    s.geometry = geometry;
    s
}

/// Whether a scan declares the expected beams, angles and mount (within
/// 1e-4 rad or m, in the frame path's `f32`); range limits may differ.
fn geometry_matches(expected: &LidarGeometry, s: &LidarScan) -> bool {
    let close = |a: f64, b: f64| ((a as f32) - (b as f32)).abs() <= 1e-4;
    let g = &s.geometry;
    g.beam_count == expected.beam_count
        && close(g.angle_min_rad, expected.angle_min_rad)
        && close(g.angle_increment_rad, expected.angle_increment_rad)
        && close(g.tilt_rad, expected.tilt_rad)
        && (0..3).all(|k| close(g.mount_offset_m[k], expected.mount_offset_m[k]))
}

/// Wraps an angle to (−π, π], rad.
pub fn wrap_pi(a: f32) -> f32 {
    use core::f32::consts::{PI, TAU};
    if !a.is_finite() {
        return a;
    }
    let w = a - TAU * (a / TAU).round();
    if w <= -PI { w + TAU } else { w }
}

impl Frame {
    /// Builds every task from `config`. The CNN's weights are loaded only when
    /// the configuration uses the CNN (as primary, or as cross-check of the
    /// geometric estimator).
    pub fn new(config: &Config) -> Result<Self, FrameError> {
        config.validate()?;
        let uses_cnn = config.estimator.primary == Estimator::Cnn
            || (config.estimator.primary == Estimator::Geometric && config.estimator.cross_check);
        let cnn = if uses_cnn {
            Some(YawNet::load(&config.estimator.weights).map_err(Box::new)?)
        } else {
            None
        };
        Self::with_cnn(config, cnn)
    }

    /// Builds every task, with an already-loaded CNN (or none).
    pub fn with_cnn(config: &Config, cnn: Option<YawNet>) -> Result<Self, FrameError> {
        config.validate()?;
        let mut scan = ScanSample::zeroed();
        scan.top = lidar_scan_of(config.lidar.top.geometry());
        scan.bottom = lidar_scan_of(config.lidar.bottom.geometry());
        let mut budgets = BudgetTable::new(HistogramBounds::default());
        let mut task_ids = [None; TABLE.len()];
        for t in TABLE {
            task_ids[t.index()] = Some(budgets.add(t.name(), t.budget_us(&config.budgets))?);
        }
        let task_ids = task_ids.map(|id| id.expect("every task was added above"));
        let mut controller = Controller::new(config.control)?;
        if config.control.vmin_mps == config.control.vmax_mps {
            // Constant-speed trial: vx = V whatever R (watchdog still slows it).
            let _ = controller.set_speed_override(Some(config.control.vmax_mps));
        }
        Ok(Self {
            estimator: config.estimator.primary,
            cross_check: config.estimator.cross_check,
            strict_lidar: config.lidar.strict,
            expected: [config.lidar.top.geometry(), config.lidar.bottom.geometry()],
            epsilon_m: config.geometry.epsilon_m,
            precision_m: config.geometry.precision_m,
            degraded_speed_mps: config.health.degraded_speed_mps,
            disagree_rad: config.health.disagree_rad,
            fallback: Fallback::new(config.health.recovery_frames),
            period_s: (1.0 / config.frame.rate_hz) as f32,
            frame_budget_ns: u64::from(config.budgets.frame_us) * 1000,
            attitude: AttitudeFilter::new(config.attitude),
            fusion: Fusion::new(&scan),
            cloud: PointCloud::new(),
            image: Box::new([0.0; IMAGE_LEN]),
            cnn,
            geometric: GeometricYaw::new(tunnel_models::geometric::GeometricConfig::default()),
            section: SectionExtractor::new(config.section),
            polygon: SectionPolygon::new(),
            rdp: Rdp::new(),
            simplified: SectionPolygon::new(),
            polylabel: Polylabel::with_probe_cap(config.geometry.max_cells),
            controller,
            watchdog: Watchdog::new(config.health),
            budgets,
            task_ids,
            seq: 0,
            outputs: 0,
            published: Decision {
                mode: Mode::Hover,
                reason: Reason::STARTUP,
                changed: false,
            },
            scanned: false,
            scan_seq: 0,
            scan_stamp_ns: 0,
            scan_received_ns: 0,
            last_control_ns: None,
            estimate: Estimate {
                attitude: AttitudeFilter::new(config.attitude).estimate(),
                psi_d_rad: f32::NAN,
                psi_source: PsiSource::None,
                psi_cnn_rad: f32::NAN,
                psi_geometric_rad: f32::NAN,
                geometric_residual_m: f32::NAN,
                circle: None,
                valid_points: 0,
                vertices_before: 0,
                vertices_after: 0,
                valid: false,
            },
        })
    }

    /// Prepares the calling thread for its first frame (the CNN's buffers are
    /// touched so the first frame runs on warm caches and mapped pages). Call
    /// it on the frame thread before the first frame; `new` warms its own
    /// thread.
    pub fn warm_up(&mut self) {
        if let Some(net) = self.cnn.as_mut() {
            net.warm_up();
        }
    }

    /// The per-task budgets (CPU time), wall-time histograms, overrun and stall counters.
    pub fn budgets(&self) -> &BudgetTable {
        &self.budgets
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
        let frame_start = now_ns();
        let mut times_us = [0f32; MAX_TASKS];
        let mut overrun = false;
        let mut imu_fresh = false;
        let mut scan_fresh = false;
        let mut control_ok = false;
        let mut cmd = [0f32; 4];
        let dt_s = match self.last_control_ns {
            Some(t) if input.now_ns > t => ((input.now_ns - t) as f32 * 1e-9).min(0.1),
            _ => self.period_s,
        };

        for task in TABLE {
            let perception = !matches!(task, Task::Attitude | Task::Control);
            if perception && !scan_fresh {
                continue;
            }
            // Both clocks: the budget bounds CPU time, the telemetry shows wall time.
            let timer = self.budgets.start(self.task_ids[task.index()]);
            match task {
                Task::Attitude => {
                    // Bounded by the IMU queue's capacity (the subscriber
                    // buffer), and by this guard against a misbehaving source.
                    for sample in imu.take(1024) {
                        let est = self.attitude.update(&sample);
                        if est.valid {
                            imu_fresh = true;
                        }
                    }
                    self.estimate.attitude = self.attitude.estimate();
                    if let Some(scan) = input.scan
                        && (scan.seq != self.scan_seq || self.seq == 0)
                    {
                        scan_fresh = true;
                        self.scanned = true;
                        self.scan_seq = scan.seq;
                        self.scan_stamp_ns = scan.stamp_ns;
                        self.scan_received_ns = input.scan_received_ns;
                        self.start_perception();
                    }
                }
                Task::Fusion => {
                    if let Some(scan) = input.scan {
                        self.fuse(scan);
                    }
                }
                Task::Raster => {
                    if self.cnn.is_some() && self.cnn_wanted() {
                        let a = self.estimate.attitude;
                        raster(
                            self.cloud.points(),
                            a.roll_rad,
                            a.pitch_rad,
                            &mut self.image,
                        );
                    }
                }
                Task::Cnn => {
                    if self.cnn_wanted()
                        && let Some(net) = self.cnn.as_mut()
                    {
                        self.estimate.psi_cnn_rad = wrap_pi(net.infer(&self.image));
                    }
                }
                Task::Geometric => {
                    if self.geometric_wanted() {
                        match self
                            .geometric
                            .estimate(self.cloud.top(), self.cloud.bottom())
                        {
                            Ok(e) => {
                                self.estimate.psi_geometric_rad = wrap_pi(e.psi_d_rad);
                                self.estimate.geometric_residual_m = e.residual_m;
                            }
                            Err(_) => {
                                self.estimate.psi_geometric_rad = f32::NAN;
                                self.estimate.geometric_residual_m = f32::NAN;
                            }
                        }
                    }
                    self.select_psi(input.truth_psi_rad);
                }
                Task::Section => {
                    let e = &mut self.estimate;
                    match self
                        .section
                        .step(self.cloud.points(), e.psi_d_rad, &mut self.polygon)
                    {
                        Ok(_) => e.vertices_before = self.polygon.len() as u32,
                        Err(_) => e.valid = false,
                    }
                }
                Task::Simplify => {
                    let e = &mut self.estimate;
                    if e.valid {
                        match self
                            .rdp
                            .step(&self.polygon, self.epsilon_m, &mut self.simplified)
                        {
                            Ok(_) => e.vertices_after = self.simplified.len() as u32,
                            Err(_) => e.valid = false,
                        }
                    }
                }
                Task::Polylabel => {
                    let e = &mut self.estimate;
                    if e.valid {
                        match self.polylabel.step(&self.simplified, self.precision_m) {
                            Ok(c) => e.circle = Some(c),
                            Err(_) => e.valid = false,
                        }
                    }
                }
                Task::Control => {
                    if let (true, Some(c)) = (self.estimate.valid, self.estimate.circle.as_ref())
                        && let Ok(v) = self.controller.step(self.estimate.psi_d_rad, c, dt_s)
                    {
                        cmd = [v.vx_mps, v.vy_mps, v.vz_mps, v.yaw_rate_radps];
                        control_ok = cmd.iter().all(|x| x.is_finite());
                    }
                }
            }
            if let Ok(rec) = self.budgets.stop(timer) {
                times_us[task.index()] = rec.time.wall_ns as f32 * 1e-3;
                // CPU time over budget; a stall (wall only) is the platform's, not the task's.
                overrun |= rec.overrun;
            }
        }
        self.last_control_ns = Some(input.now_ns);

        let e = self.estimate;
        let observation = FrameObservation {
            scan_fresh,
            imu_fresh,
            overrun: overrun || now_ns().saturating_sub(frame_start) > self.frame_budget_ns,
            estimates_valid: e.valid && control_ok && e.attitude.roll_rad.is_finite(),
            valid_points: e.valid_points,
            disagreement_rad: wrap_pi(e.psi_cnn_rad - e.psi_geometric_rad).abs(),
            radius_m: e.circle.map_or(f32::NAN, |c| c.radius_m),
        };
        let watched = self.watchdog.update(&observation);
        let decision = self.publish(watched);
        let sent = match decision.mode {
            Mode::Hover => [0.0; 4],
            Mode::Degraded => [cmd[0].min(self.degraded_speed_mps), cmd[1], cmd[2], cmd[3]],
            Mode::Nominal => cmd,
        };
        if sent != cmd {
            // The slew limits continue from what was really commanded.
            self.controller.reset(sent);
        }

        self.seq += 1;
        let frame_time_us = now_ns().saturating_sub(frame_start) as f32 * 1e-3;
        self.write_command(input.now_ns, decision, sent, command);
        self.write_telemetry(input, decision, sent, times_us, frame_time_us, telemetry);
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
        c.scan_seq = self.scan_seq;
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
        times_us: [f32; MAX_TASKS],
        frame_time_us: f32,
        t: &mut TelemetrySample,
    ) {
        let e = self.estimate;
        *t = TelemetrySample::zeroed();
        t.seq = self.seq;
        t.stamp_ns = input.now_ns;
        t.release_ns = input.release_ns;
        t.scan_seq = self.scan_seq;
        t.scan_stamp_ns = self.scan_stamp_ns;
        t.scan_received_ns = self.scan_received_ns;
        t.psi_d_rad = e.psi_d_rad;
        t.psi_cnn_rad = e.psi_cnn_rad;
        t.psi_geometric_rad = e.psi_geometric_rad;
        t.geometric_residual_m = e.geometric_residual_m;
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
        t.task_time_us = times_us;
        t.task_count = TABLE.len() as u32;
        t.valid_points = e.valid_points;
        t.vertices_before = e.vertices_before;
        t.vertices_after = e.vertices_after;
        t.reason = decision.reason.0;
        t.mode = decision.mode as u8;
        t.psi_source = e.psi_source as u8;
    }

    fn start_perception(&mut self) {
        let e = &mut self.estimate;
        e.valid = true;
        e.psi_cnn_rad = f32::NAN;
        e.psi_geometric_rad = f32::NAN;
        e.geometric_residual_m = f32::NAN;
        e.circle = None;
        e.valid_points = 0;
        e.vertices_before = 0;
        e.vertices_after = 0;
    }

    fn fuse(&mut self, scan: &ScanSample) {
        let e = &mut self.estimate;
        if self.strict_lidar
            && !(geometry_matches(&self.expected[0], &scan.top)
                && geometry_matches(&self.expected[1], &scan.bottom))
        {
            e.valid = false;
            self.cloud.clear();
            return;
        }
        let a = e.attitude;
        match self
            .fusion
            .step(scan, a.roll_rad, a.pitch_rad, &mut self.cloud)
        {
            Ok(r) => e.valid_points = r.points as u32,
            Err(_) => {
                e.valid = false;
                e.valid_points = 0;
            }
        }
    }

    fn cnn_wanted(&self) -> bool {
        match self.estimator {
            Estimator::Cnn => true,
            Estimator::Geometric => self.cross_check,
            Estimator::Truth => false,
        }
    }

    fn geometric_wanted(&self) -> bool {
        match self.estimator {
            Estimator::Geometric => true,
            Estimator::Cnn => self.cross_check,
            Estimator::Truth => false,
        }
    }

    /// Chooses the ψd this frame steers on. The CNN, cross-checked, gives way
    /// to the geometric estimate while the two disagree by more than the
    /// watchdog's `disagree_rad` and for `recovery_frames` perception frames
    /// after (the watchdog flies Degraded meanwhile): a CNN can be confidently
    /// wrong (weights that do not fit, a tunnel unlike its training set),
    /// where the geometric fit of this very scan is checked by its residual.
    fn select_psi(&mut self, truth: Option<f32>) {
        let e = &mut self.estimate;
        let disagree = wrap_pi(e.psi_cnn_rad - e.psi_geometric_rad).abs() > self.disagree_rad;
        let fall_back =
            self.fallback.update(disagree) && self.cross_check && e.psi_geometric_rad.is_finite();
        let (psi, source) = match self.estimator {
            Estimator::Cnn if fall_back => (e.psi_geometric_rad, PsiSource::Geometric),
            Estimator::Cnn => (e.psi_cnn_rad, PsiSource::Cnn),
            Estimator::Geometric => (e.psi_geometric_rad, PsiSource::Geometric),
            Estimator::Truth => (truth.unwrap_or(f32::NAN), PsiSource::Truth),
        };
        e.psi_d_rad = psi;
        e.psi_source = if psi.is_finite() {
            source
        } else {
            PsiSource::None
        };
        if !psi.is_finite() {
            e.valid = false;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_pi_maps_into_the_half_open_interval() {
        use core::f32::consts::PI;
        for (a, w) in [
            (0.0, 0.0),
            (PI, PI),
            (-PI, PI),
            (3.0 * PI, PI),
            (0.5 - 2.0 * PI, 0.5),
        ] {
            assert!((wrap_pi(a) - w).abs() < 1e-5, "{a} -> {}", wrap_pi(a));
        }
        assert!(wrap_pi(f32::NAN).is_nan());
    }
}
