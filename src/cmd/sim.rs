//! `tunnel sim`: the simulator plant alone (the bench's second process), or
//! against an executive started elsewhere on the same prefix.

use anyhow::{Context, Result, bail};
use std::net::SocketAddr;
use std::path::PathBuf;
use tunnel_bench::fault::Fault;
use tunnel_bench::fault_inject::FaultPlan;
use tunnel_bench::flight::{Course, Flight};
use tunnel_bench::plant_loop::MAX_FLIGHT_TIME_S;
use tunnel_bench::plant_loop::{PlantOptions, run_plant};
use tunnel_bench::report::FlightReport;
use tunnel_ipc::Mount;
use tunnel_sim::lidar::{LidarModel, LidarPreset};
use tunnel_timing::signals;

/// Where to fly: a preset or an imported mesh.
#[derive(Debug, Clone, clap::Args)]
pub struct CourseArgs {
    /// Scenario preset (straight, double-s, eight, rough-triple-s, bent).
    #[arg(long, conflicts_with = "mesh")]
    pub scenario: Option<String>,
    /// Imported tunnel mesh (OBJ, STL, or COLLADA `.dae` as Gazebo worlds hold them).
    #[arg(long, requires = "start")]
    pub mesh: Option<PathBuf>,
    /// Axis of the imported mesh (CSV `x,y,z` per line).
    #[arg(long, requires = "mesh")]
    pub axis: Option<PathBuf>,
    /// Start pose in the mesh frame: x,y,z,yaw (m, m, m, rad), e.g. `-50,0,1.5,0`.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_start, conflicts_with = "scenario")]
    pub start: Option<[f64; 4]>,
    /// Distance to fly in an imported mesh, m (default 50; a preset has its own end).
    #[arg(long, conflicts_with = "scenario")]
    pub distance: Option<f64>,
    /// Laps of a closed circuit (overrides the preset).
    #[arg(long)]
    pub laps: Option<u32>,
}

impl CourseArgs {
    /// The course these arguments describe.
    pub fn course(&self) -> Result<Course> {
        match (&self.scenario, &self.mesh) {
            (Some(s), None) => Ok(Course::Scenario(s.clone())),
            (None, Some(m)) => {
                let Some(start) = self.start else {
                    bail!("--mesh needs --start x,y,z,yaw");
                };
                Ok(Course::Mesh {
                    mesh: m.clone(),
                    axis: self.axis.clone(),
                    start,
                    distance_m: self.distance.unwrap_or(DEFAULT_MESH_DISTANCE_M),
                })
            }
            _ => bail!("give --scenario NAME or --mesh FILE --start x,y,z,yaw"),
        }
    }
}

/// How far a flight through an imported mesh goes without `--distance`, m.
pub const DEFAULT_MESH_DISTANCE_M: f64 = 50.0;

/// Parses `x,y,z,yaw`: four finite numbers separated by commas.
pub fn parse_start(text: &str) -> Result<[f64; 4], String> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("expected x,y,z,yaw (four numbers): {e}"))?;
    match <[f64; 4]>::try_from(values) {
        Ok(v) if v.iter().all(|x| x.is_finite()) => Ok(v),
        Ok(_) => Err("x, y, z and yaw must be finite".into()),
        Err(v) => Err(format!(
            "expected x,y,z,yaw (four numbers), got {} number(s)",
            v.len()
        )),
    }
}

/// Arguments of `tunnel sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// The course.
    #[command(flatten)]
    pub course: CourseArgs,
    /// Service-name prefix shared with the executive.
    #[arg(long, default_value = "tunnel")]
    pub prefix: String,
    /// Release scans on the wall clock (60 Hz) instead of lock-step.
    #[arg(long)]
    pub realtime: bool,
    /// Seed of sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Turn sensor noise off.
    #[arg(long)]
    pub no_noise: bool,
    /// Stop after this much simulated time, s.
    #[arg(long, default_value_t = 600.0)]
    pub max_time: f64,
    /// Lock-step: seconds to wait for an unanswered scan before flying on.
    #[arg(long, default_value_t = 1.0)]
    pub command_timeout: f64,
    /// Write the flight record (report and one row per frame) as JSON here.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Inject this fault of the campaign (`tunnel faults` names them).
    #[arg(long, value_parser = parse_fault)]
    pub fault: Option<Fault>,
    /// Simulated time of the fault's injection, s.
    #[arg(long, default_value_t = 2.0, requires = "fault")]
    pub fault_at_s: f64,
    /// The pid of the process the signal faults signal (the executive, or the bridge for
    /// `bridge-kill`).
    #[arg(long, requires = "fault")]
    pub fault_pid: Option<u32>,
    /// The CPU the CPU hog is pinned to.
    #[arg(long, requires = "fault")]
    pub fault_cpu: Option<usize>,
    /// The CPU hog's SCHED_FIFO priority.
    #[arg(long, default_value_t = 90, requires = "fault")]
    pub fault_priority: i32,
    /// The LiDARs.
    #[command(flatten)]
    pub lidar: LidarChoice,
    /// Serve the LiDARs as SCIP 2.0 sensors (`top=HOST:PORT,bottom=HOST:PORT`) instead
    /// of publishing their sweeps: `tunnel lidar` drivers read them (needs --realtime).
    #[arg(long, value_parser = parse_servers, requires = "realtime")]
    pub lidar_server: Option<[SocketAddr; 2]>,
    /// Emulate the flight controller (PX4) on this MAVLink endpoint, e.g.
    /// `udpin:127.0.0.1:14540`: setpoints come from `tunnel bridge`, and the IMU goes out
    /// as ATTITUDE and HIGHRES_IMU (needs --realtime).
    #[arg(long, requires = "realtime")]
    pub mavlink: Option<String>,
    /// The emulated autopilot's offboard-loss timeout (PX4 `COM_OF_LOSS_T`), s: how long
    /// it flies the last setpoint before it holds position.
    #[arg(long, default_value_t = tunnel_bridge::emulator::PX4_OFFBOARD_LOSS_S, requires = "mavlink")]
    pub offboard_loss_s: f64,
}

/// `--lidar` and `--lidar-phase-ms`: which LiDARs the plant casts.
#[derive(Debug, Clone, clap::Args)]
pub struct LidarChoice {
    /// The LiDAR pair: the paper's (360 beams at 1°, 60 Hz, instantaneous) or two
    /// Hokuyo UST-10LX (1081 beams at 0.25°, 40 Hz, 18.75 ms sweeps).
    #[arg(long, value_enum, default_value_t = LidarArg::Paper)]
    pub lidar: LidarArg,
    /// How long after the top LiDAR's sweeps the bottom one's end, ms (each sensor
    /// sweeps on its own phase).
    #[arg(long, default_value_t = 0.0)]
    pub lidar_phase_ms: f64,
}

/// `--lidar`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LidarArg {
    /// The paper's simulated LiDARs.
    Paper,
    /// Two Hokuyo UST-10LX.
    Ust10lx,
}

impl LidarChoice {
    /// The top and bottom models.
    pub fn models(&self) -> Result<(LidarModel, LidarModel)> {
        if !(self.lidar_phase_ms.is_finite() && self.lidar_phase_ms >= 0.0) {
            bail!("--lidar-phase-ms must be a time in ms, at least 0");
        }
        let preset = match self.lidar {
            LidarArg::Paper => LidarPreset::Paper,
            LidarArg::Ust10lx => LidarPreset::Ust10lx,
        };
        Ok(preset.models(self.lidar_phase_ms * 1e-3))
    }

    /// The same choice as `tunnel sim` arguments.
    pub fn args(&self) -> Vec<String> {
        let name = match self.lidar {
            LidarArg::Paper => "paper",
            LidarArg::Ust10lx => "ust10lx",
        };
        vec![
            "--lidar".into(),
            name.into(),
            "--lidar-phase-ms".into(),
            self.lidar_phase_ms.to_string(),
        ]
    }
}

fn parse_servers(text: &str) -> Result<[SocketAddr; 2], String> {
    let mut out: [Option<SocketAddr>; 2] = [None, None];
    for part in text.split(',') {
        let (mount, addr) = part
            .split_once('=')
            .ok_or_else(|| format!("{part:?} is not MOUNT=HOST:PORT"))?;
        let mount: Mount = mount
            .trim()
            .parse()
            .map_err(|e: tunnel_ipc::MountNameError| e.to_string())?;
        let addr = addr
            .trim()
            .parse()
            .map_err(|e| format!("{addr:?} is not HOST:PORT: {e}"))?;
        out[mount.index()] = Some(addr);
    }
    match out {
        [Some(top), Some(bottom)] => Ok([top, bottom]),
        _ => Err("give both: top=HOST:PORT,bottom=HOST:PORT".into()),
    }
}

fn parse_fault(name: &str) -> Result<Fault, String> {
    Fault::from_name(name).map_err(|e| e.to_string())
}

/// The plant's options from the arguments.
pub fn plant_options(args: &SimArgs) -> PlantOptions {
    PlantOptions {
        prefix: args.prefix.clone(),
        realtime: args.realtime,
        seed: args.seed,
        noise: !args.no_noise,
        max_time_s: args.max_time,
        command_timeout_s: args.command_timeout,
        fault: args.fault.map(|fault| FaultPlan {
            fault,
            at_s: args.fault_at_s,
            target_pid: args.fault_pid,
            hog_cpu: args.fault_cpu,
            hog_priority: args.fault_priority,
        }),
        lidar_servers: args.lidar_server,
        mavlink: args.mavlink.clone(),
        offboard_loss_s: args.offboard_loss_s,
        ..PlantOptions::default()
    }
}

/// Runs the plant until the flight ends.
pub fn run(args: &SimArgs) -> Result<()> {
    signals::install_termination_handler();
    for (name, v) in [
        ("--max-time", args.max_time),
        ("--command-timeout", args.command_timeout),
    ] {
        if !(v.is_finite() && v > 0.0) {
            bail!("{name} must be a positive number of seconds");
        }
    }
    if args.max_time > MAX_FLIGHT_TIME_S {
        bail!("--max-time must be at most {MAX_FLIGHT_TIME_S} s (a day)");
    }
    if !(args.fault_at_s.is_finite() && args.fault_at_s >= 0.0) {
        bail!("--fault-at-s must be a time in seconds, at least 0");
    }
    let mut flight = Flight::new(&args.course.course()?, args.course.laps)?;
    if let Some(o) = flight.origin_shift_m {
        // Warned by the plant only: `tunnel fly` builds the flight too.
        tracing::warn!(
            "{} lies {:.0} km from its origin: flown in a frame shifted by {},{},{} m \
             (positions in the report are in that frame)",
            flight.name,
            o.norm() * 1e-3,
            o.x,
            o.y,
            o.z
        );
    }
    flight.lidars = args.lidar.models()?;
    let lap_len = flight
        .world
        .axis()
        .filter(|a| a.is_closed())
        .map(|a| a.length_m());
    let rec = run_plant(&flight, &plant_options(args))?;
    let report = FlightReport::new(&flight.name, None, "unknown", lap_len, &rec, None);
    print!("{}", report.table());
    if let Some(path) = &args.record {
        let json = serde_json::json!({ "report": report, "rows": rec.rows });
        std::fs::write(path, serde_json::to_string(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
