//! The plant process's loop: casts the LiDARs, samples the IMU, publishes
//! scans, IMU and truth, applies the executive's commands and integrates the
//! quadrotor, recording everything a report needs.
//!
//! Lock-step (the default): after each scan the plant waits for the command
//! that answers it, so the flight runs as fast as both processes can go. If
//! the command does not come within a wall-clock timeout the plant flies on
//! without it: its own command watchdog then holds position, as a flight
//! controller would. Real time (`realtime = true`): scans are released on the
//! wall clock and the plant uses whatever command is newest.
//!
//! One turn of [`PlantLoop`] is one instant at which a LiDAR's sweep ends
//! ([`SweepClock`]: each LiDAR at its own rate and phase, 60 Hz together by default), in
//! four steps: [`publish_sweeps`](PlantLoop::publish_sweeps) (each due LiDAR on its own
//! service, then one notification of the `scan` event) →
//! [`await_answer`](PlantLoop::await_answer) →
//! [`integrate_to_next_scan`](PlantLoop::integrate_to_next_scan) →
//! [`record_row`](PlantLoop::record_row). A sweep that is not instantaneous is cast from the
//! poses the airframe passed through during it ([`PoseHistory`]).

mod answer;

use crate::autopilot::AutopilotLink;
use crate::ended_by::EndedBy;
use crate::fault_inject::{FaultPlan, Injector};
use crate::flight::{End, Flight};
use crate::net_progress::NetProgress;
use crate::plant_error::{IpcContext, PlantError};
use crate::plant_ports::PlantPorts;
use crate::pose_history::PoseHistory;
use crate::record::{FlightRecord, LatestEstimate, TruthRing};
use crate::row::Row;
use crate::sweep_clock::SweepClock;
use crate::wall_stop::WallStop;
pub use answer::{LOST_EXECUTIVE_WAIT_S, WITHHELD_SCAN_WAIT_S};
use answer::{Link, Seen};
use nalgebra::Point3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::net::SocketAddr;
use tunnel_ipc::{
    CommandSample, ImuSample, LidarSample, Mode, Mount, ScanSample, TruthSample, Zeroed,
};
use tunnel_lidar::emulator::{Emulator, EmulatorHandle};
use tunnel_sim::lidar::{Lidar, LidarModel, LidarModelError, LidarPair};
use tunnel_sim::scenario::Progress;
use tunnel_sim::vehicle::{CrashRecord, ImuConfig, Plant, PlantConfig};
use tunnel_timing::signals::termination_requested;
use tunnel_timing::{HistogramBounds, LatencyHistogram, now_ns, sleep_until_ns};

/// How the plant runs.
#[derive(Debug, Clone)]
pub struct PlantOptions {
    /// Service-name prefix shared with the executive.
    pub prefix: String,
    /// Release scans on the wall clock instead of lock-step.
    pub realtime: bool,
    /// Seed of sensor noise and gusts.
    pub seed: u64,
    /// Sensor noise on (LiDAR range noise and dropouts, IMU noise and bias).
    pub noise: bool,
    /// Stop after this much simulated time, s.
    pub max_time_s: f64,
    /// Lock-step: how long to wait for the first command (executive start-up), s.
    pub startup_timeout_s: f64,
    /// Lock-step: how long to wait for each later command, s.
    pub command_timeout_s: f64,
    /// A fault of the campaign to inject (`tunnel faults`), if any.
    pub fault: Option<FaultPlan>,
    /// Serve each LiDAR (top, bottom) as a SCIP 2.0 sensor on this address instead of
    /// publishing its sweeps (real time only): `tunnel lidar` drivers publish them.
    pub lidar_servers: Option<[SocketAddr; 2]>,
    /// Take the flight controller's setpoints over MAVLink on this endpoint (an autopilot
    /// emulator, e.g. `udpin:127.0.0.1:14540`) instead of the output board, and report the
    /// IMU there (real time only): `tunnel bridge` is the link.
    pub mavlink: Option<String>,
    /// The MAVLink autopilot's offboard-loss timeout (PX4 `COM_OF_LOSS_T`), s.
    pub offboard_loss_s: f64,
}

impl Default for PlantOptions {
    fn default() -> Self {
        Self {
            prefix: "tunnel".into(),
            realtime: false,
            seed: 1,
            noise: true,
            max_time_s: 600.0,
            startup_timeout_s: 30.0,
            command_timeout_s: 1.0,
            fault: None,
            lidar_servers: None,
            mavlink: None,
            offboard_loss_s: tunnel_bridge::emulator::PX4_OFFBOARD_LOSS_S,
        }
    }
}

/// Lock-step scans are stamped on a clock that starts here, ns, so no stamp is zero.
const LOCKSTEP_BASE_NS: u64 = 1_000_000_000;

/// The longest flight a plant flies, simulated s (a day): `tunnel sim` and `tunnel fly`
/// refuse a longer `--max-time`.
pub const MAX_FLIGHT_TIME_S: f64 = 86_400.0;

/// Simulated s of rows reserved before the flight starts; a longer flight grows the record.
const ROWS_RESERVED_S: f64 = 600.0;

/// Real time: the wall-clock origin of plant time, and the sweeps skipped because the plant
/// fell behind it.
struct WallClock {
    base_ns: u64,
    skipped: u64,
}

/// The plant process's loop: one value holds everything that lives across scans.
pub struct PlantLoop<'a> {
    flight: &'a Flight,
    opt: &'a PlantOptions,
    ports: PlantPorts,
    rng: ChaCha8Rng,
    lidars: LidarPair,
    plant: Plant,
    clock: SweepClock,
    /// Real time only.
    wall: Option<WallClock>,
    /// Stamps are plant time plus this, ns (no stamp is zero).
    base_ns: u64,
    /// The pair the LiDARs are cast into (each turn recasts the due ones); faults mutate it.
    cast: Box<ScanSample>,
    poses: PoseHistory,
    /// The flight controller over MAVLink, when the commands come that way.
    autopilot: Option<AutopilotLink>,
    /// The SCIP sensors the sweeps are served on, when they go out over the wire.
    sensors: Option<[EmulatorHandle; 2]>,
    /// Sweeps published (or withheld) so far per LiDAR: their seq.
    lidar_seqs: [u64; 2],
    /// The true ψd at the recent sweep instants.
    truths: TruthRing,
    /// The previous turn's stamp, ns: a row's rc may be one turn old.
    previous_stamp_ns: u64,
    progress: Progress,
    target_m: f64,
    seen: Seen,
    link: Link,
    latest: LatestEstimate,
    mode: Option<Mode>,
    seq: u64,
    /// Progress without an axis.
    net: NetProgress,
    latency: LatencyHistogram,
    rec: FlightRecord,
    injector: Option<Injector>,
    /// The fault withheld this turn's scan: the answer is whatever the executive sends.
    withheld: bool,
    /// The newest command the plant took.
    applied: Option<CommandSample>,
    /// The fault is in force this turn (from the scan's time).
    fault_in_force: bool,
    /// Since when the vehicle has rested before a wall.
    wall_stop: WallStop,
}

/// Runs the plant against an executive on the same prefix until the flight
/// ends, crashes, `max_time_s` passes, or SIGTERM.
pub fn run_plant(flight: &Flight, opt: &PlantOptions) -> Result<FlightRecord, PlantError> {
    PlantLoop::new(flight, opt)?.run()
}

impl<'a> PlantLoop<'a> {
    /// Opens the ports, builds the plant at the start pose and the LiDARs (noise off
    /// when asked).
    pub fn new(flight: &'a Flight, opt: &'a PlantOptions) -> Result<Self, PlantError> {
        let ports = PlantPorts::open(
            &opt.prefix,
            opt.lidar_servers.is_none(),
            opt.mavlink.is_none(),
        )?;
        let mut rng = ChaCha8Rng::seed_from_u64(opt.seed);
        let plant = Plant::new(plant_config(opt.noise), flight.start, &mut rng)?;
        let (top, bottom) = flight.lidars;
        let lidars = lidar_pair(top, bottom, opt.noise)?;
        let axis = flight.world.axis();
        let start_pos = flight.start.translation.vector;
        let start_q = axis.map(|a| a.nearest(&Point3::from(start_pos)));
        let target_m = match flight.end {
            End::Distance(d) | End::Flown(d) => d,
            End::Laps(l) => f64::from(l) * axis.map_or(f64::INFINITY, |a| a.length_m()),
        };
        let clock = SweepClock::new([top, bottom]);
        let reserved_s = opt.max_time_s.min(ROWS_RESERVED_S);
        let rows = Vec::with_capacity((reserved_s * clock.turns_per_s()) as usize + 1);
        let wall = opt.realtime.then(|| WallClock {
            base_ns: now_ns(),
            skipped: 0,
        });
        let base_ns = wall.as_ref().map_or(LOCKSTEP_BASE_NS, |w| w.base_ns);
        let mut poses = PoseHistory::new();
        poses.push(0, plant.state().pose);
        let mut this = Self {
            flight,
            opt,
            ports,
            rng,
            lidars,
            plant,
            clock,
            wall,
            base_ns,
            cast: Box::new(ScanSample::zeroed()),
            poses,
            sensors: start_sensors(opt, [&top, &bottom])?,
            autopilot: open_autopilot(opt)?,
            lidar_seqs: [0; 2],
            previous_stamp_ns: 0,
            truths: TruthRing::default(),
            progress: Progress::new(start_q.map_or(0.0, |q| q.s_m)),
            target_m,
            seen: Seen::default(),
            link: Link::default(),
            latest: LatestEstimate::default(),
            mode: None,
            seq: 0,
            net: NetProgress::new(&flight.start),
            latency: LatencyHistogram::new(HistogramBounds::default())?,
            rec: FlightRecord::new(rows)?,
            injector: opt.fault.clone().map(Injector::new),
            withheld: false,
            applied: None,
            fault_in_force: false,
            wall_stop: WallStop::default(),
        };
        if let Some(c) = this.plant.check(flight.world.trimesh()) {
            return Err(PlantError::StartInWall {
                clearance_m: c.contact.distance_m,
                radius_m: c.contact.distance_m + c.contact.penetration_m,
            });
        }
        Ok(this)
    }

    /// Flies until the flight ends and returns its record.
    pub fn run(mut self) -> Result<FlightRecord, PlantError> {
        let wall_start = now_ns();
        let max_t_ns = (self.opt.max_time_s * 1e9) as u64;
        self.rec.ended_by = loop {
            if termination_requested() {
                break EndedBy::Signal;
            }
            if self.plant.time_ns() >= max_t_ns {
                break EndedBy::TimeLimit;
            }
            if let Some(end) = self.scan()? {
                break end;
            }
        };
        self.rec.plant_held_s = self.plant.state().held_ns as f64 * 1e-9;
        self.rec.autopilot = self.autopilot.as_ref().map(AutopilotLink::report);
        let wall_s = now_ns().saturating_sub(wall_start) as f64 * 1e-9;
        self.rec.speedup = self.plant.time_ns() as f64 * 1e-9 / wall_s.max(1e-9);
        self.rec.latency = self.latency;
        Ok(self.rec)
    }

    /// One turn: publish the sweeps that end now, wait for the answer, integrate, record.
    /// `Some` when the flight ends with it.
    fn scan(&mut self) -> Result<Option<EndedBy>, PlantError> {
        // Real time: the turn is released on the wall clock at its sweep end and stamped
        // with it; lock-step stamps plant time.
        let event_ns = self.clock.next_ns();
        let stamp_ns = match &self.wall {
            Some(w) => {
                sleep_until_ns(w.base_ns + event_ns);
                w.base_ns + event_ns
            }
            None => self.base_ns + self.plant.time_ns(),
        };
        let t_s = self.plant.time_ns() as f64 * 1e-9;
        if let Some(inj) = self.injector.as_mut() {
            inj.on_time(t_s)?;
            self.fault_in_force = inj.active(t_s);
        }
        let due = self.clock.due();
        let sent_ns = self.publish_sweeps(due, stamp_ns)?;
        let answered = self.await_answer()?;
        if let Some(end) = self.judge_answer(answered, sent_ns) {
            return Ok(Some(end));
        }
        self.read_telemetry();
        self.clock.advance();
        if let Some(w) = self.wall.as_mut() {
            // Sweeps whose end the wall clock has passed are skipped.
            w.skipped += self.clock.skip_before(now_ns().saturating_sub(w.base_ns));
        }
        let crash = self.integrate_to_next_scan(self.clock.next_ns())?;
        let progressed_m = self.record_row();
        Ok(self.end_after(crash, progressed_m))
    }

    /// Casts the LiDARs whose sweeps end now (`due`, top then bottom), each into its own
    /// loaned sample on its own service, publishes the truth, then announces the turn on the
    /// scan event; returns when the sweeps were sent (wall clock, ns). `end_ns` stamps the
    /// sweeps' last beams.
    pub fn publish_sweeps(&mut self, due: [bool; 2], end_ns: u64) -> Result<u64, PlantError> {
        let t_s = self.plant.time_ns() as f64 * 1e-9;
        // A withheld sweep still takes its slot on the clock (the sensor's seq goes on).
        self.seq += 1;
        for (k, d) in due.iter().enumerate() {
            self.lidar_seqs[k] += u64::from(*d);
        }
        self.withheld = self
            .injector
            .as_ref()
            .is_some_and(|i| i.withholds_scan(t_s));
        if self.withheld {
            return Ok(now_ns());
        }
        self.cast_due(due, end_ns);
        if let Some(inj) = self.injector.as_mut() {
            inj.on_scan(t_s, &mut self.cast);
        }
        let truth = self.truth(end_ns);
        self.truths.push(end_ns, truth.psi_d_rad);
        self.ports
            .truth_pub
            .send_copy(truth)
            .ipc("sending the truth")?;
        let sent_ns = now_ns();
        for mount in Mount::BOTH.into_iter().filter(|m| due[m.index()]) {
            match &self.sensors {
                Some(sensors) => self.serve_sweep(&sensors[mount.index()], mount, end_ns),
                None => self.send_sweep(mount)?,
            }
        }
        self.ports.scan_notifier.notify().ipc("announcing a scan")?;
        Ok(sent_ns)
    }

    /// Casts each due LiDAR into the pair buffer from the poses of its sweep.
    fn cast_due(&mut self, due: [bool; 2], end_ns: u64) {
        let now = self.plant.time_ns();
        self.poses.push(now, self.plant.state().pose);
        let (world, rng, poses) = (&self.flight.world, &mut self.rng, &self.poses);
        let lidars: [(&Lidar, &mut tunnel_ipc::LidarScan); 2] = [
            (&self.lidars.top, &mut self.cast.top),
            (&self.lidars.bottom, &mut self.cast.bottom),
        ];
        for ((lidar, scan), d) in lidars.into_iter().zip(due) {
            if !d {
                continue;
            }
            let sweep_ns = lidar.model().sweep_ns();
            let first_plant_ns = now.saturating_sub(sweep_ns);
            let pose_at = |dt_ns: u64| poses.at(first_plant_ns + dt_ns);
            let first_ns = end_ns.saturating_sub(sweep_ns);
            lidar.cast_swept(world, &pose_at, first_ns, rng, scan);
        }
        self.cast.seq = self.seq;
        self.previous_stamp_ns = self.cast.stamp_ns;
        self.cast.stamp_ns = end_ns;
    }

    /// Hands `mount`'s sweep from the pair buffer to its SCIP sensor as its last beam is
    /// taken, stamped then on the sensor's own millisecond counter (from an arbitrary
    /// power-on offset per sensor, wrapping at 24 bits as a UST-10LX's does).
    fn serve_sweep(&self, sensor: &EmulatorHandle, mount: Mount, end_ns: u64) {
        let power_on_ms = [7_000, 90_000][mount.index()];
        let since_start_ms = end_ns.saturating_sub(self.base_ns) / 1_000_000;
        let counter_ms = (since_start_ms + power_on_ms) & 0xFF_FFFF;
        sensor.push(
            self.cast.lidars()[mount.index()].ranges(),
            counter_ms as u32,
        );
    }

    /// Sends `mount`'s sweep from the pair buffer in a loaned sample.
    fn send_sweep(&mut self, mount: Mount) -> Result<(), PlantError> {
        let k = mount.index();
        let Some(pubs) = &self.ports.scan_pubs else {
            return Ok(());
        };
        let mut loan = pubs[k].loan_uninit().ipc("loaning a sweep")?;
        let sweep = LidarSample::zeroed_in_place(loan.payload_mut());
        sweep.seq = self.lidar_seqs[k];
        sweep.sweep_ns = self.lidars.get(mount).model().sweep_ns();
        sweep.scan = *self.cast.lidars()[k];
        // SAFETY: zeroed and then filled.
        let loan = unsafe { loan.assume_init() };
        loan.send().ipc("sending a sweep")?;
        Ok(())
    }

    /// The ground truth of the current pose for scan `seq`.
    fn truth(&self, stamp_ns: u64) -> TruthSample {
        let axis = self.flight.world.axis();
        let pose = self.plant.state().pose;
        let q = axis.map(|a| a.nearest(&Point3::from(pose.translation.vector)));
        let mut truth = TruthSample::zeroed();
        truth.scan_seq = self.seq;
        truth.stamp_ns = stamp_ns;
        truth.position_m = pose.translation.vector.map(|v| v as f32).into();
        let [r, p, y] = self.plant.state().roll_pitch_yaw_rad();
        truth.attitude_rad = [r as f32, p as f32, y as f32];
        truth.psi_d_rad = axis.map_or(f64::NAN, |a| a.psi_d(&pose)) as f32;
        truth.lateral_m = q.map_or(f32::NAN, |q| q.lateral_m as f32);
        truth.arc_length_m = q.map_or(f32::NAN, |q| q.s_m as f32);
        truth
    }

    /// Integrates the plant to plant time `next_ns`, publishing the IMU samples due on the
    /// way; the crash, if the airframe touched a wall.
    pub fn integrate_to_next_scan(
        &mut self,
        next_ns: u64,
    ) -> Result<Option<CrashRecord>, PlantError> {
        let mesh = Some(self.flight.world.trimesh());
        while self.plant.next_imu_due_ns() <= next_ns {
            let due = self.plant.next_imu_due_ns();
            if let Some(crash) = self.plant.advance_to(due, mesh) {
                return Ok(Some(crash));
            }
            self.poses.push(due, self.plant.state().pose);
            let mut s = ImuSample::zeroed();
            self.plant.imu_sample(&mut self.rng, &mut s);
            s.stamp_ns += self.base_ns;
            let t_s = due as f64 * 1e-9;
            if !self.injector.as_ref().is_none_or(|i| i.on_imu(t_s, &mut s)) {
                continue;
            }
            if let Some(ap) = self.autopilot.as_mut() {
                let attitude = self.plant.state().roll_pitch_yaw_rad();
                let c = ap.step(s.stamp_ns, t_s, attitude, &s);
                self.follow(&c);
            }
            if let Some(imu) = &self.ports.imu_pub {
                imu.send_copy(s).ipc("sending an IMU sample")?;
            }
        }
        Ok(self.plant.advance_to(next_ns, mesh))
    }

    /// Records the row of the state reached; returns the distance progressed, m.
    pub fn record_row(&mut self) -> f64 {
        let axis = self.flight.world.axis();
        let st = self.plant.state();
        let pos = st.pose.translation.vector;
        let t_s = self.plant.time_ns() as f64 * 1e-9;
        let q = axis.map(|a| a.nearest(&Point3::from(pos)));
        let progressed_m = match (axis, q) {
            (Some(a), Some(q)) => self.progress.update(q.s_m, a),
            _ => self.net.update(&pos),
        };
        self.rec.rows.push(Row {
            t_s,
            position_m: [pos.x, pos.y, pos.z],
            speed_mps: st.velocity_world_mps.norm(),
            psi_d_rad: axis.map_or(f64::NAN, |a| a.psi_d(&st.pose)),
            lateral_m: q.map_or(f64::NAN, |q| q.lateral_m),
            vertical_m: q.map_or(f64::NAN, |q| q.vertical_m),
            clearance_m: self.flight.world.clearance(&Point3::from(pos)),
            progress_m: progressed_m,
            s_m: q.map_or(f64::NAN, |q| q.s_m),
            mode: self.mode,
            plant_hold: st.hold.is_some(),
            rc_m: self.latest.rc_m_for(self.previous_stamp_ns),
            psi_est_rad: self.latest.psi_d_rad,
            psi_est_error_rad: self.latest.psi_error_rad,
            psi_cnn_error_rad: self.latest.psi_cnn_error_rad,
            reason: self.applied.map_or(0, |c| c.reason),
            command: self.applied.map_or([0.0; 4], |c| {
                [c.vx_mps, c.vy_mps, c.vz_mps, c.yaw_rate_radps]
            }),
            epoch: self.applied.map_or(0, |c| c.epoch),
            hold_reason: st.hold.map_or(0, |h| h.reason().0),
            fault_active: self.fault_in_force,
        });
        progressed_m
    }

    /// After the row: `Some` when the flight ends (a crash, a turn back, the end condition
    /// met, or at rest before a wall); counts laps on the way.
    fn end_after(&mut self, crash: Option<CrashRecord>, progressed_m: f64) -> Option<EndedBy> {
        if let Some(c) = crash {
            let p = c.position_m;
            self.rec.crash = Some(([p.x, p.y, p.z], c.time_ns as f64 * 1e-9));
            return Some(EndedBy::Crash);
        }
        if let (End::Laps(_), Some(a)) = (self.flight.end, self.flight.world.axis()) {
            self.rec.laps = (progressed_m / a.length_m()).floor().max(0.0) as u32;
        }
        if self.net.reversed() {
            return Some(EndedBy::TurnedBack);
        }
        if progressed_m >= self.target_m {
            self.rec.completed = true;
            return Some(EndedBy::EndCondition);
        }
        let reason = self.applied.map_or(0, |c| c.reason);
        let speed_mps = self.plant.state().velocity_world_mps.norm();
        self.wall_stop
            .update(self.plant.time_ns(), self.mode, reason, speed_mps)
            .then_some(EndedBy::StoppedBeforeWall)
    }
}

/// The SCIP sensors of `opt.lidar_servers`, one per LiDAR model (top, bottom).
fn start_sensors(
    opt: &PlantOptions,
    models: [&LidarModel; 2],
) -> Result<Option<[EmulatorHandle; 2]>, PlantError> {
    let Some(addrs) = opt.lidar_servers else {
        return Ok(None);
    };
    if !opt.realtime {
        return Err(PlantError::LidarServerLockStep);
    }
    let start = |k: usize| {
        Emulator::start(addrs[k], &models[k].geometry, models[k].rate_hz)
            .map_err(|e| PlantError::LidarServer(addrs[k], e.to_string()))
    };
    Ok(Some([start(0)?, start(1)?]))
}

/// The MAVLink autopilot of `opt.mavlink`.
fn open_autopilot(opt: &PlantOptions) -> Result<Option<AutopilotLink>, PlantError> {
    let Some(url) = &opt.mavlink else {
        return Ok(None);
    };
    if !opt.realtime {
        return Err(PlantError::MavlinkLockStep);
    }
    if !(opt.offboard_loss_s.is_finite() && opt.offboard_loss_s > 0.0) {
        return Err(PlantError::OffboardLoss(opt.offboard_loss_s));
    }
    AutopilotLink::open(url, opt.offboard_loss_s)
        .map(Some)
        .map_err(|e| PlantError::Mavlink(e.to_string()))
}

/// The plant's configuration: the paper's inclinometers with noise, an ideal IMU without.
fn plant_config(noise: bool) -> PlantConfig {
    let imu = if noise {
        ImuConfig {
            // The paper reads roll and pitch from inclinometers; the filter
            // still integrates the noisy gyro and accelerometer between them.
            inclinometer: true,
            ..ImuConfig::default()
        }
    } else {
        ImuConfig::ideal()
    };
    PlantConfig {
        imu,
        ..PlantConfig::default()
    }
}

/// The LiDAR pair, with range noise and dropouts off when sensor noise is.
fn lidar_pair(
    mut top: LidarModel,
    mut bottom: LidarModel,
    noise: bool,
) -> Result<LidarPair, LidarModelError> {
    if !noise {
        for c in [&mut top, &mut bottom] {
            c.range_noise_sigma_m = 0.0;
            c.dropout_probability = 0.0;
        }
    }
    LidarPair::new(top, bottom)
}
