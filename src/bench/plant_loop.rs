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
//! The plant lets go of the output board when its executive's run ends (a
//! command with reason STOPPED, or no writer left after the executive was
//! lost), so a restarted executive can create the board again; the plant's
//! watchdog then takes up the new run ([`tunnel_ipc::RunFollower`]).

use super::flight::{End, Flight};
use anyhow::{Result, anyhow};
use core::time::Duration;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use nalgebra::Point3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tunnel_executive::signals::termination_requested;
use tunnel_ipc::{
    Bus, COMMAND, IMU_TOPIC, ImuSample, Mode, OutputReader, Reason, SCAN, SCAN_TOPIC, TRUTH_TOPIC,
    TruthSample, Zeroed,
};
use tunnel_sim::lidar::LidarPair;
use tunnel_sim::scenario::Progress;
use tunnel_sim::vehicle::{ImuConfig, Plant, PlantConfig};
use tunnel_timing::{HistogramBounds, LatencyHistogram, PeriodicRelease, now_ns};

/// How the plant runs.
#[derive(Debug, Clone)]
pub struct PlantOptions {
    /// Service-name prefix shared with the executive.
    pub prefix: String,
    /// Release scans on the wall clock instead of lock-step.
    pub realtime: bool,
    /// Scan rate, Hz.
    pub scan_rate_hz: f64,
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
}

impl Default for PlantOptions {
    fn default() -> Self {
        Self {
            prefix: "tunnel".into(),
            realtime: false,
            scan_rate_hz: 60.0,
            seed: 1,
            noise: true,
            max_time_s: 600.0,
            startup_timeout_s: 30.0,
            command_timeout_s: 1.0,
        }
    }
}

/// One recorded frame of the flight (one scan).
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct Row {
    /// Simulated time, s.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub t_s: f64,
    /// Position, world frame, m.
    pub position_m: [f64; 3],
    /// Speed, m/s.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub speed_mps: f64,
    /// True ψd, rad (NaN without an axis).
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub psi_d_rad: f64,
    /// Lateral offset from the axis, m (NaN without an axis).
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub lateral_m: f64,
    /// Vertical offset from the axis, m (NaN without an axis).
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub vertical_m: f64,
    /// Distance from the airframe's centre to the nearest wall, m.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub clearance_m: f64,
    /// Distance flown along the axis (or flown, without one), m.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub progress_m: f64,
    /// Arc length of the nearest axis point, m.
    #[serde(deserialize_with = "super::nan::f64_or_nan")]
    pub s_m: f64,
    /// Mode of the command in force (255: none yet).
    pub mode: u8,
    /// The plant's own watchdog is holding position.
    pub plant_hold: bool,
    /// Radius rc of circle C from the executive's telemetry, m (NaN if none).
    #[serde(deserialize_with = "super::nan::f32_or_nan")]
    pub rc_m: f32,
    /// ψd the executive used, rad.
    #[serde(deserialize_with = "super::nan::f32_or_nan")]
    pub psi_est_rad: f32,
}

/// What a flight produced.
#[derive(Debug, Clone)]
pub struct FlightRecord {
    /// One row per scan.
    pub rows: Vec<Row>,
    /// The end condition was met.
    pub completed: bool,
    /// Crash position and time, if the airframe touched a wall.
    pub crash: Option<([f64; 3], f64)>,
    /// Laps completed (closed circuits).
    pub laps: u32,
    /// Lock-step: wall time of scan published → its command received by the
    /// plant. Real time: scan stamp → command sent (the command's stamp), so
    /// it includes the scan's wait for the executive's next frame.
    pub latency: LatencyHistogram,
    /// Scans the executive did not answer in time.
    pub unanswered: u64,
    /// Simulated seconds per wall second.
    pub speedup: f64,
    /// Commands received.
    pub commands: u64,
    /// Telemetry samples read (one per executive frame in lock-step).
    pub telemetry: u64,
    /// Telemetry frames in Hover.
    pub hover_frames: u64,
    /// Telemetry frames in Degraded.
    pub degraded_frames: u64,
    /// Every health reason in the telemetry read (a `Reason` bit set).
    pub reasons: u32,
    /// Largest frame time the executive reported, µs.
    pub max_frame_time_us: f32,
    /// The plant's watchdog held position for this long, s.
    pub plant_held_s: f64,
    /// Why the flight ended.
    pub ended_by: &'static str,
}

/// Runs the plant against an executive on the same prefix until the flight
/// ends, crashes, `max_time_s` passes, or SIGTERM.
pub fn run_plant(flight: &Flight, opt: &PlantOptions) -> Result<FlightRecord> {
    let bus = Bus::<ipc::Service>::open("tunnel-sim", &opt.prefix)?;
    let scan_pub = bus.publisher(&SCAN_TOPIC)?;
    let scan_notifier = bus.notifier(SCAN)?;
    let imu_pub = bus.publisher(&IMU_TOPIC)?;
    let truth_pub = bus.publisher(&TRUTH_TOPIC)?;
    let command_listener = bus.listener(COMMAND)?;
    // The executive creates the output board; until it has, there is none.
    let mut board: Option<OutputReader<ipc::Service>> = None;
    let mut last_command_seq = 0u64;
    let mut last_telemetry_seq = 0u64;
    let mut last_latency_scan_seq = 0u64;

    let mut rng = ChaCha8Rng::seed_from_u64(opt.seed);
    let imu = if opt.noise {
        ImuConfig {
            // The paper reads roll and pitch from inclinometers; the filter
            // still integrates the noisy gyro and accelerometer between them.
            inclinometer: true,
            ..ImuConfig::default()
        }
    } else {
        ImuConfig::ideal()
    };
    let config = PlantConfig {
        imu,
        ..PlantConfig::default()
    };
    let (mut top, mut bottom) = flight.lidars;
    if !opt.noise {
        for c in [&mut top, &mut bottom] {
            c.range_noise_sigma_m = 0.0;
            c.dropout_probability = 0.0;
        }
    }
    let lidars = LidarPair::new(top, bottom)?;
    let mut plant = Plant::new(config, flight.start, &mut rng)?;
    if let Some(c) = plant.check(flight.world.trimesh()) {
        return Err(anyhow!(
            "the start pose is inside a wall (clearance {:.2} m)",
            c.contact.distance_m
        ));
    }
    let axis = flight.world.axis();
    let start_q = axis.map(|a| a.nearest(&Point3::from(flight.start.translation.vector)));
    let mut progress = Progress::new(start_q.map_or(0.0, |q| q.s_m));
    let target = match flight.end {
        End::Distance(d) | End::Flown(d) => d,
        End::Laps(l) => f64::from(l) * axis.map_or(f64::INFINITY, |a| a.length_m()),
    };

    let scan_period_ns = (1e9 / opt.scan_rate_hz).round() as u64;
    let base_ns = if opt.realtime {
        now_ns()
    } else {
        1_000_000_000
    };
    let mut release = if opt.realtime {
        Some(PeriodicRelease::new(scan_period_ns, base_ns)?)
    } else {
        None
    };
    let mut latency = LatencyHistogram::new(HistogramBounds::default())?;
    let mut rows = Vec::with_capacity((opt.max_time_s * opt.scan_rate_hz) as usize + 1);
    let mut rc_by_seq: (u64, f32, f32) = (0, f32::NAN, f32::NAN);
    let mut rec = FlightRecord {
        rows: Vec::new(),
        completed: false,
        crash: None,
        laps: 0,
        latency: LatencyHistogram::new(HistogramBounds::default())?,
        unanswered: 0,
        speedup: 0.0,
        commands: 0,
        telemetry: 0,
        hover_frames: 0,
        degraded_frames: 0,
        reasons: 0,
        max_frame_time_us: 0.0,
        plant_held_s: 0.0,
        ended_by: "time limit",
    };
    let mut mode = 255u8;
    let mut seq = 0u64;
    let mut answered_once = false;
    let mut executive_lost = false;
    let mut flown_m = 0.0;
    let mut last_pos = flight.start.translation.vector;
    let wall_start = now_ns();
    let max_t_ns = (opt.max_time_s * 1e9) as u64;

    loop {
        if termination_requested() {
            rec.ended_by = "signal";
            break;
        }
        let t_ns = plant.time_ns();
        if t_ns >= max_t_ns {
            break;
        }
        // Real time: the scan is stamped with its wall-clock release, and the
        // plant integrates up to the next release (skipping the scans it was
        // too late for), so its clock never falls behind the wall clock.
        let rel = release.as_mut().map(|r| r.wait_next());
        let stamp_ns = rel.map_or(base_ns + t_ns, |r| r.scheduled_ns);
        // Scan at the current pose, written in place in shared memory.
        seq += 1;
        let pose = plant.state().pose;
        let mut loan = scan_pub.loan_uninit()?;
        let scan = tunnel_ipc::ScanSample::zeroed_in_place(loan.payload_mut());
        lidars.cast(&flight.world, &pose, stamp_ns, seq, &mut rng, scan);
        // SAFETY: zeroed and then filled by `cast`.
        let loan = unsafe { loan.assume_init() };
        let q = axis.map(|a| a.nearest(&Point3::from(pose.translation.vector)));
        let psi_true = axis.map_or(f64::NAN, |a| a.psi_d(&pose));
        let mut truth = TruthSample::zeroed();
        truth.scan_seq = seq;
        truth.stamp_ns = stamp_ns;
        truth.position_m = pose.translation.vector.map(|v| v as f32).into();
        let [r, p, y] = plant.state().roll_pitch_yaw_rad();
        truth.attitude_rad = [r as f32, p as f32, y as f32];
        truth.psi_d_rad = psi_true as f32;
        truth.lateral_m = q.map_or(f32::NAN, |q| q.lateral_m as f32);
        truth.arc_length_m = q.map_or(f32::NAN, |q| q.s_m as f32);
        truth_pub.send_copy(truth)?;
        let sent_ns = now_ns();
        loan.send()?;
        scan_notifier.notify()?;

        // The command answering this scan (lock-step), or the newest one.
        let mut answered = false;
        let wait_start = now_ns();
        loop {
            if board.is_none() {
                board = bus.open_output_board().ok();
            }
            let mut run_ended = false;
            if let Some(b) = &board {
                let c = b.command();
                if c.seq > last_command_seq {
                    // The run's last command: hold at once, then let go of
                    // the board (below) for the next run.
                    run_ended = c.reason().contains(Reason::STOPPED);
                    if run_ended && plant.set_command(&c) {
                        mode = c.mode;
                    }
                    last_command_seq = c.seq;
                    // Real time: a time-triggered executive stamps its command
                    // as it sends it, on CLOCK_MONOTONIC like the scan's stamp:
                    // scan stamp → command sent, for the first command that
                    // answers each scan.
                    if opt.realtime
                        && c.scan_seq > last_latency_scan_seq
                        && c.scan_stamp_ns > 0
                        && c.stamp_ns >= c.scan_stamp_ns
                    {
                        last_latency_scan_seq = c.scan_seq;
                        latency.record(c.stamp_ns - c.scan_stamp_ns);
                    }
                    rec.commands += 1;
                    if opt.realtime && plant.set_command(&c) {
                        mode = c.mode;
                    }
                }
                // Lock-step: the answer is what the frame that ran on this
                // scan sent, kept in its telemetry: a Hover the executive
                // published since, while it waited in vain for this scan (the
                // plant was late), must not replace it.
                let t = b.telemetry();
                if !opt.realtime && t.seq > 0 && t.scan_seq >= seq {
                    let answer = t.command();
                    if plant.set_command(&answer) {
                        mode = answer.mode;
                    }
                    answered = true;
                }
                run_ended |= executive_lost && b.writer_gone();
            }
            if run_ended {
                board = None;
                (last_command_seq, last_telemetry_seq) = (0, 0);
            }
            if answered || opt.realtime {
                break;
            }
            let limit_s = if !answered_once {
                opt.startup_timeout_s
            } else if executive_lost {
                0.002
            } else {
                opt.command_timeout_s
            };
            let waited_s = now_ns().saturating_sub(wait_start) as f64 * 1e-9;
            if waited_s >= limit_s {
                break;
            }
            let slice = Duration::from_secs_f64((limit_s - waited_s).min(0.1));
            if let Err(e) = command_listener.timed_wait(|_| {}, slice) {
                // A signal cuts the wait short: the loop's next turn ends the flight.
                if termination_requested() {
                    break;
                }
                return Err(e.into());
            }
            if !answered_once {
                // An executive that subscribed after the first scan was sent
                // gets it only when the publisher delivers its history
                // (lazily, on the next send or this call); then wake it.
                scan_pub.update_connections()?;
                truth_pub.update_connections()?;
                scan_notifier.notify()?;
            }
        }
        if !answered && termination_requested() {
            rec.ended_by = "signal";
            break;
        }
        if answered {
            latency.record(now_ns().saturating_sub(sent_ns));
            answered_once = true;
            executive_lost = false;
        } else if !opt.realtime {
            rec.unanswered += 1;
            executive_lost = answered_once;
            if !answered_once {
                rec.ended_by = "no executive answered";
                break;
            }
        }
        if let Some(t) = board
            .as_ref()
            .map(|b| b.telemetry())
            .filter(|t| t.seq > last_telemetry_seq)
        {
            last_telemetry_seq = t.seq;
            rec.telemetry += 1;
            rec.reasons |= t.reason;
            match Mode::from_code(t.mode) {
                Some(Mode::Hover) => rec.hover_frames += 1,
                Some(Mode::Degraded) => rec.degraded_frames += 1,
                _ => {}
            }
            rec.max_frame_time_us = rec.max_frame_time_us.max(t.frame_time_us);

            if t.scan_seq >= rc_by_seq.0 {
                rc_by_seq = (t.scan_seq, t.radius_m, t.psi_d_rad);
            }
        }

        // Integrate to the next scan, publishing the IMU samples due. Lock-step
        // scans fall on the plant step nearest below k / rate: the rate holds
        // on average although a frame is not a whole number of steps.
        let lockstep_next_ns = (seq as f64 * 1e9 / opt.scan_rate_hz).round() as u64;
        let next_ns = rel.map_or(lockstep_next_ns, |r| {
            (r.scheduled_ns + (r.missed + 1) * scan_period_ns).saturating_sub(base_ns)
        });
        let mut crash = None;
        while crash.is_none() && plant.next_imu_due_ns() <= next_ns {
            let due = plant.next_imu_due_ns();
            crash = plant.advance_to(due, Some(flight.world.trimesh()));
            if crash.is_some() {
                break;
            }
            let mut s = ImuSample::zeroed();
            plant.imu_sample(&mut rng, &mut s);
            s.stamp_ns += base_ns;
            imu_pub.send_copy(s)?;
        }
        if crash.is_none() {
            crash = plant.advance_to(next_ns, Some(flight.world.trimesh()));
        }

        let st = plant.state();
        let pos = st.pose.translation.vector;
        flown_m += (pos - last_pos).norm();
        last_pos = pos;
        let q = axis.map(|a| a.nearest(&Point3::from(pos)));
        let progressed = match (axis, q) {
            (Some(a), Some(q)) => progress.update(q.s_m, a),
            _ => flown_m,
        };
        rows.push(Row {
            t_s: plant.time_ns() as f64 * 1e-9,
            position_m: [pos.x, pos.y, pos.z],
            speed_mps: st.velocity_world_mps.norm(),
            psi_d_rad: axis.map_or(f64::NAN, |a| a.psi_d(&st.pose)),
            lateral_m: q.map_or(f64::NAN, |q| q.lateral_m),
            vertical_m: q.map_or(f64::NAN, |q| q.vertical_m),
            clearance_m: flight.world.clearance(&Point3::from(pos)),
            progress_m: progressed,
            s_m: q.map_or(f64::NAN, |q| q.s_m),
            mode,
            plant_hold: st.hold.is_some(),
            rc_m: if rc_by_seq.0 + 1 >= seq {
                rc_by_seq.1
            } else {
                f32::NAN
            },
            psi_est_rad: rc_by_seq.2,
        });
        if let Some(c) = crash {
            rec.crash = Some((
                [c.position_m.x, c.position_m.y, c.position_m.z],
                c.time_ns as f64 * 1e-9,
            ));
            rec.ended_by = "crash";
            break;
        }
        if let (End::Laps(_), Some(a)) = (flight.end, axis) {
            rec.laps = (progressed / a.length_m()).floor().max(0.0) as u32;
        }
        if progressed >= target {
            rec.completed = true;
            rec.ended_by = "end condition";
            break;
        }
    }
    rec.plant_held_s = plant.state().held_ns as f64 * 1e-9;
    let wall_s = now_ns().saturating_sub(wall_start) as f64 * 1e-9;
    rec.speedup = plant.time_ns() as f64 * 1e-9 / wall_s.max(1e-9);
    rec.latency = latency;
    rec.rows = rows;
    Ok(rec)
}
