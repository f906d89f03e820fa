//! `tunnel fly`: the closed-loop bench. Starts the simulator plant and the
//! executive as two separate processes that talk only through iceoryx2
//! shared memory, flies the course, stops both and reports.

mod procs;

use super::branch::BranchArg;
use super::exec::{EstimatorArg, SummaryFile};
use super::sim::{CourseArgs, LidarChoice};
use anyhow::{Context, Result, bail};
use procs::{Loop, Paths};
use std::path::{Path, PathBuf};
use tunnel_bench::child::{ScratchDir, unique_prefix};
use tunnel_bench::ended_by::EndedBy;
use tunnel_bench::flight::Flight;
use tunnel_bench::plant_loop::MAX_FLIGHT_TIME_S;
use tunnel_bench::report::{BridgeFigures, FlightReport};
use tunnel_bench::row::Row;
use tunnel_executive::RunSummary;
use tunnel_executive::config::{Config, LidarMount, ReleaseMode};
use tunnel_timing::signals;

/// Arguments of `tunnel fly`.
#[derive(Debug, clap::Args)]
pub struct FlyArgs {
    /// The course.
    #[command(flatten)]
    pub course: CourseArgs,
    /// Fly at this constant speed, m/s (vmin = vmax = V; the watchdog may
    /// still slow it). Without it the preset's speed law applies.
    #[arg(long)]
    pub speed: Option<f64>,
    /// The branch to take at a junction (default: the `--config` file's
    /// `[junction] branch`, else straight on). `tunnel gen --network` prints
    /// the one of its route.
    #[arg(long, value_enum)]
    pub branch: Option<BranchArg>,
    /// Where ψd comes from (default: the `--config` file's `[estimator]`, else
    /// the CNN cross-checked by the geometric estimator).
    #[arg(long, value_enum)]
    pub estimator: Option<EstimatorArg>,
    /// Run at 60 Hz wall clock (time-triggered executive) instead of lock-step.
    #[arg(long)]
    pub realtime: bool,
    /// Executive configuration to start from (TOML). The bench sets its
    /// `ipc.prefix`, `frame.release` and `control` vmax/vmin (from `--speed`,
    /// else those the file sets, else the course's speed law); the rest is
    /// the file's.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Seed of sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Turn sensor noise off.
    #[arg(long)]
    pub no_noise: bool,
    /// Stop after this much simulated time, s (default: long enough for the course).
    #[arg(long)]
    pub max_time: Option<f64>,
    /// Write the report as JSON here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Draw the flight (top view coloured by speed, circle C, heading error) as SVG here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Record the flight here (MCAP): the executive records what it took and
    /// what it wrote (`tunnel exec --record`), and the simulator's truth; `tunnel replay`
    /// re-runs it. Through the wire (`--lidar-wire`, `--hil`) each driver records its
    /// raw bytes beside it (`F.lidar-top.mcap`, `F.lidar-bottom.mcap`, and with `--hil`
    /// `F.bridge.mcap`).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// The LiDARs (the executive is configured to expect them).
    #[command(flatten)]
    pub lidar: LidarChoice,
    /// Fly the LiDARs through the wire: the plant serves them as SCIP 2.0 sensors on
    /// loopback, two `tunnel lidar` drivers read them and publish the sweeps (real time).
    #[arg(long)]
    pub lidar_wire: bool,
    /// Hardware in the loop over real protocols: the LiDARs through the wire (as
    /// `--lidar-wire`), and the flight controller over MAVLink — the plant emulates PX4 on
    /// loopback UDP and `tunnel bridge` links it to the executive (real time).
    #[arg(long)]
    pub hil: bool,
    /// Kill a process of the loop mid-flight with SIGKILL at `--kill-at`: the executive,
    /// or (with `--hil`) the bridge. The flight then runs to `--max-time` (default: the
    /// kill + 8 s) and is judged by its report: 0 collisions, and what the autopilot flew.
    #[arg(long, value_enum)]
    pub kill: Option<KillArg>,
    /// Simulated time of `--kill`, s.
    #[arg(long, default_value_t = 5.0, requires = "kill")]
    pub kill_at: f64,
    /// With `--hil`: the emulated PX4's offboard-loss timeout (`COM_OF_LOSS_T`), s: how
    /// long it flies the last setpoint once setpoints stop, before it holds position.
    #[arg(long, default_value_t = tunnel_bridge::emulator::PX4_OFFBOARD_LOSS_S, requires = "hil")]
    pub offboard_loss_s: f64,
}

/// `--kill`: the process killed mid-flight.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum KillArg {
    /// The executive.
    Exec,
    /// The MAVLink bridge (`--hil`).
    Bridge,
}

impl FlyArgs {
    /// Real time: asked for, or needed by the protocols on the wire.
    fn realtime(&self) -> bool {
        self.realtime || self.lidar_wire || self.hil
    }

    /// The LiDARs go through SCIP drivers.
    fn lidars_on_wire(&self) -> bool {
        self.lidar_wire || self.hil
    }

    /// The flight's simulated time limit, s.
    fn max_time_s(&self, distance_m: f64, min_speed_mps: f64) -> f64 {
        match (self.max_time, self.kill) {
            (Some(t), _) => t,
            (None, Some(_)) => self.kill_at + 8.0,
            (None, None) => (30.0 + 2.0 * distance_m / min_speed_mps).min(MAX_FLIGHT_TIME_S),
        }
    }

    fn check(&self) -> Result<()> {
        if let Some(t) = self.max_time
            && !(t.is_finite() && t > 0.0 && t <= MAX_FLIGHT_TIME_S)
        {
            bail!(
                "--max-time must be a positive number of seconds, at most {MAX_FLIGHT_TIME_S} (a day)"
            );
        }
        if self.kill.is_some() && !(self.kill_at.is_finite() && self.kill_at > 0.0) {
            bail!("--kill-at must be a positive number of seconds");
        }
        if let (Some(_), Some(t)) = (self.kill, self.max_time)
            && self.kill_at >= t
        {
            bail!(
                "--kill-at {} s comes after the flight's --max-time {t} s",
                self.kill_at
            );
        }
        if !(self.offboard_loss_s.is_finite() && self.offboard_loss_s > 0.0) {
            bail!("--offboard-loss-s must be a positive number of seconds");
        }
        if self.kill == Some(KillArg::Bridge) && !self.hil {
            bail!("--kill bridge needs --hil: only then is there a bridge");
        }
        Ok(())
    }
}

/// The executive's configuration for this flight.
fn exec_config(args: &FlyArgs, prefix: &str, flight: &Flight) -> Result<Config> {
    let speed_law = flight.speed_law;
    let mut cfg = match &args.config {
        Some(p) => Config::from_file(p)?,
        None => Config::default(),
    };
    cfg.ipc.prefix = prefix.to_string();
    let (top, bottom) = flight.lidars;
    cfg.lidar.top = LidarMount::from_geometry(&top.geometry, top.rate_hz);
    cfg.lidar.bottom = LidarMount::from_geometry(&bottom.geometry, bottom.rate_hz);
    cfg.frame.release = if args.realtime() {
        ReleaseMode::Time
    } else {
        ReleaseMode::Data
    };
    if let Some(e) = args.estimator {
        cfg.set_estimator(e.estimator());
    }
    if let Some(b) = args.branch {
        cfg.junction.branch = b.branch();
    }
    let (vmax, vmin) = match args.speed {
        Some(v) => {
            if !(v.is_finite() && v > 0.0) {
                bail!("--speed must be a positive speed in m/s");
            }
            (v, v)
        }
        None => {
            let (file_vmax, file_vmin) = match &args.config {
                Some(p) => file_speed_limits(p)?,
                None => (None, None),
            };
            let vmax = file_vmax.unwrap_or(speed_law.0);
            (vmax, file_vmin.unwrap_or(speed_law.1.min(vmax)))
        }
    };
    cfg.set_speed_law(vmax as f32, vmin as f32);
    cfg.validate().with_context(|| match args.speed {
        Some(v) => format!("--speed {v} m/s is not a speed the executive flies"),
        None => "the flight's speed limits are not ones the executive flies".to_string(),
    })?;
    Ok(cfg)
}

/// The `[control]` `vmax_mps` and `vmin_mps` that the configuration file `path` sets
/// itself (not its defaults): without `--speed` they are the flight's limits.
fn file_speed_limits(path: &Path) -> Result<(Option<f64>, Option<f64>)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let table: toml::Table =
        toml::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let control = table.get("control").and_then(|c| c.as_table());
    let get = |key: &str| {
        control
            .and_then(|c| c.get(key))
            .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
    };
    Ok((get("vmax_mps"), get("vmin_mps")))
}

/// Runs the bench.
pub fn run(args: &FlyArgs) -> Result<()> {
    signals::install_termination_handler();
    super::outputs::check_files(&[
        ("--report", args.report.as_deref()),
        ("--plot", args.plot.as_deref()),
        ("--record", args.record.as_deref()),
    ])?;
    if let Some(record) = &args.record {
        for role in procs::wire_roles(args) {
            super::outputs::check_file("--record", &procs::beside(record, role))?;
        }
    }
    args.check()?;
    let course = args.course.course()?;
    let mut flight = Flight::new(&course, args.course.laps)?;
    flight.lidars = args.lidar.models()?;
    let prefix = unique_prefix("fly");
    let dir = ScratchDir::create(&prefix.replace('/', "-"))?;
    let cfg = exec_config(args, &prefix, &flight)?;
    let paths = Paths::in_dir(dir.path());
    std::fs::write(&paths.cfg, cfg.to_toml())?;
    let mut procs = Loop::start(args, &flight, &prefix, &paths)?;
    let ended = procs.watch(args)?;
    let lost = procs.stop(args, ended)?;
    let (report, rows) = flight_report(args, &flight, &cfg, &paths, &lost)?;
    println!("{}", report.table());
    if let Some(path) = &args.report {
        std::fs::write(path, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &args.plot {
        tunnel_bench::plot::flight::write_flight_svg(path, &flight, &rows, &report)?;
    }
    verdict(args, &report, lost)
}

/// The flight's report from the plant's record, the executive's summary and
/// the bridge's figures, marked not completed if the flight was `lost`.
fn flight_report(
    args: &FlyArgs,
    flight: &Flight,
    cfg: &Config,
    paths: &Paths,
    lost: &Option<(String, EndedBy)>,
) -> Result<(FlightReport, Vec<Row>)> {
    let (mut report, rows) = match (read_record(&paths.record), lost) {
        (Ok(record), _) => record,
        (Err(_), Some((why, _))) => bail!("{why} before the flight began"),
        (Err(e), None) => return Err(e),
    };
    report.scenario = flight.name.clone();
    report.speed_mps = args.speed;
    report.yaw_estimator = cfg.estimator.primary.name().to_string();
    if let Some((why, ended_by)) = lost {
        if report.frames == 0 {
            bail!("{why} before the flight began");
        }
        report.completed = false;
        report.ended_by = ended_by.clone();
    }
    if let Some(summary) = read_summary(&paths.summary) {
        take_budget_counts(&mut report, &summary);
    }
    report.bridge = read_bridge_figures(&paths.bridge_stats);
    Ok((report, rows))
}

/// The command's verdict on a flight: a lost flight, a collision, or (with
/// no process killed on purpose, which is judged by its report) a flight
/// that did not complete fails it.
fn verdict(args: &FlyArgs, report: &FlightReport, lost: Option<(String, EndedBy)>) -> Result<()> {
    if let Some((why, _)) = lost {
        bail!(
            "{why} during the flight; the plant held position for {:.1} s",
            report.plant_held_s
        );
    }
    if report.collisions > 0 {
        bail!("the vehicle hit a wall: {}", report.ended_by);
    }
    if !report.completed && args.kill.is_none() {
        bail!("the flight did not complete: {}", report.ended_by);
    }
    Ok(())
}

/// The bridge's `--stats` file as the report quotes it, or `None` if it is missing (the
/// bridge was killed) or unreadable.
fn read_bridge_figures(path: &Path) -> Option<BridgeFigures> {
    #[derive(serde::Deserialize)]
    struct Stats {
        scan_to_setpoint_us: tunnel_timing::PercentilesUs,
        latency_us: tunnel_timing::PercentilesUs,
        setpoints_sent: u64,
        imu_samples: u64,
        timesync_rtt_us: Option<f64>,
    }
    let text = std::fs::read_to_string(path).ok()?;
    let s: Stats = serde_json::from_str(&text).ok()?;
    Some(BridgeFigures {
        scan_to_setpoint_us: s.scan_to_setpoint_us,
        command_to_setpoint_us: s.latency_us,
        setpoints_sent: s.setpoints_sent,
        imu_samples: s.imu_samples,
        timesync_rtt_us: s.timesync_rtt_us,
    })
}

fn read_record(path: &Path) -> Result<(FlightReport, Vec<Row>)> {
    #[derive(serde::Deserialize)]
    struct Record {
        report: FlightReport,
        rows: Vec<Row>,
    }
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the flight record {}", path.display()))?;
    let r: Record = serde_json::from_str(&text)
        .with_context(|| format!("parsing the flight record {}", path.display()))?;
    Ok((r.report, r.rows))
}

/// The executive's `--summary` file, or `None` if it is missing or unreadable.
fn read_summary(path: &Path) -> Option<RunSummary> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str::<SummaryFile>(&text)
        .ok()
        .map(|f| f.summary)
}

/// Copies the executive's budget counters into the report: total overruns and stalls, the
/// tasks that overran with their largest CPU time, and the longest runs of overruns.
fn take_budget_counts(report: &mut FlightReport, s: &RunSummary) {
    let overran = || s.tasks.iter().filter(|t| t.overruns > 0);
    report.overruns = Some(s.overruns);
    report.overruns_by_task = overran()
        .map(|t| (t.name.to_string(), t.overruns))
        .collect();
    report.overrun_cpu_max_us = overran()
        .map(|t| (t.name.to_string(), t.cpu_max_us))
        .collect();
    report.stalls = Some(s.stalls);
    report.max_consecutive_overruns = s.tasks.iter().map(|t| t.max_consecutive_overruns).max();
    report.data_timeouts = Some(s.data_timeouts);
    report.max_consecutive_overrun_frames = Some(s.max_consecutive_overrun_frames);
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::borrow::Cow;
    use tunnel_bench::record::FlightRecord;
    use tunnel_timing::TaskSummary;

    fn task(name: &'static str, overruns: u64, run: u32, cpu_max_us: f64) -> TaskSummary {
        TaskSummary {
            name: Cow::Borrowed(name),
            budget_us: 100,
            time_us: Default::default(),
            cpu_max_us,
            overruns,
            stalls: 0,
            max_consecutive_overruns: run,
            pass: overruns == 0,
        }
    }

    fn summary() -> RunSummary {
        RunSummary {
            frames: 10,
            hover_frames: 0,
            degraded_frames: 0,
            cycle_slips: 0,
            deadline_misses: 0,
            overruns: 3,
            stalls: 4,
            transitions: 0,
            ipc_errors: 0,
            data_timeouts: 5,
            stale_stamps: 0,
            spurious_wakeups: 0,
            late_releases: 0,
            scan_writer_changes: 0,
            lidar_missing_frames: 0,
            fc_link_lost_frames: 0,
            branch_commands_refused: 0,
            record_dropped_frames: 0,
            max_consecutive_overrun_frames: 3,
            release_jitter_us: Default::default(),
            frame_time_us: Default::default(),
            scan_age_us: Default::default(),
            processing_latency_us: Default::default(),
            tasks: vec![
                task("attitude", 0, 0, 10.0),
                task("raster", 1, 1, 250.5),
                task("cnn", 2, 2, 1600.0),
            ],
        }
    }

    #[test]
    fn the_summary_is_read_back_as_written_and_its_overruns_reported_by_task() {
        let dir = std::env::temp_dir().join(format!("fly-summary-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("summary.json");
        let rt = tunnel_timing::rt::apply(&tunnel_timing::RtConfig {
            priority: None,
            cpu: None,
            mlockall: false,
            required: false,
        })
        .unwrap();
        let file = SummaryFile {
            summary: summary(),
            rt,
            recording: None,
        };
        std::fs::write(&path, serde_json::to_string(&file).unwrap()).unwrap();
        let s = read_summary(&path).unwrap();
        let rec = FlightRecord::new(Vec::new()).unwrap();
        let mut r = FlightReport::new("straight", None, "geometric", None, &rec, None);
        take_budget_counts(&mut r, &s);
        assert_eq!((r.overruns, r.stalls), (Some(3), Some(4)));
        assert_eq!(r.max_consecutive_overruns, Some(2));
        assert_eq!(r.data_timeouts, Some(5));
        assert_eq!(r.max_consecutive_overrun_frames, Some(3));
        assert_eq!(
            r.overruns_by_task.into_iter().collect::<Vec<_>>(),
            [("cnn".to_string(), 2), ("raster".to_string(), 1)]
        );
        assert_eq!(
            r.overrun_cpu_max_us.into_iter().collect::<Vec<_>>(),
            [("cnn".to_string(), 1600.0), ("raster".to_string(), 250.5)]
        );
        std::fs::write(&path, "not json").unwrap();
        assert!(read_summary(&path).is_none());
        assert!(read_summary(&dir.join("missing.json")).is_none());
    }
}
