//! `tunnel fly`: the closed-loop bench. Starts the simulator plant and the
//! executive as two separate processes that talk only through iceoryx2
//! shared memory, flies the course, stops both and reports.

use crate::bench::child::{Reaped, ScratchDir, unique_prefix};
use crate::bench::plant_loop::Row;
use crate::bench::report::FlightReport;
use crate::cmd::exec::EstimatorArg;
use crate::cmd::sim::CourseArgs;
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;
use tunnel_executive::config::{Config, ReleaseMode};
use tunnel_executive::signals;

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
    /// Where ψd comes from (default: the `--config` file's `[estimator]`, else
    /// the CNN cross-checked by the geometric estimator).
    #[arg(long, value_enum)]
    pub estimator: Option<EstimatorArg>,
    /// Run at 60 Hz wall clock (time-triggered executive) instead of lock-step.
    #[arg(long)]
    pub realtime: bool,
    /// Executive configuration to start from (TOML). The bench sets its
    /// `ipc.prefix`, `frame.release` and `control` vmax/vmin (from `--speed`
    /// or the course's speed law); the rest is the file's.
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
}

/// The executive's configuration for this flight.
fn exec_config(args: &FlyArgs, prefix: &str, speed_law: (f64, f64)) -> Result<Config> {
    let mut cfg = match &args.config {
        Some(p) => Config::from_file(p)?,
        None => Config::default(),
    };
    cfg.ipc.prefix = prefix.to_string();
    cfg.frame.release = if args.realtime {
        ReleaseMode::Time
    } else {
        ReleaseMode::Data
    };
    if let Some(e) = args.estimator {
        cfg.set_estimator(e.estimator());
    }
    let (vmax, vmin) = match args.speed {
        Some(v) => {
            if !(v.is_finite() && v > 0.0) {
                bail!("--speed must be a positive speed in m/s");
            }
            (v, v)
        }
        None => speed_law,
    };
    cfg.control.vmax_mps = vmax as f32;
    cfg.control.vmin_mps = vmin as f32;
    cfg.health.degraded_speed_mps = cfg.health.degraded_speed_mps.min(vmin as f32);
    cfg.validate()?;
    Ok(cfg)
}

/// How the two processes ended.
enum Ended {
    /// The plant ended the flight (its exit status).
    Plant(std::process::ExitStatus),
    /// The executive exited first (its status); the plant was then stopped.
    ExecutiveLost(std::process::ExitStatus),
    /// A signal to the bench stopped both.
    Signal,
}

/// Runs the bench.
pub fn run(args: &FlyArgs) -> Result<()> {
    signals::install_termination_handler();
    super::outputs::check_files(&[
        ("--report", args.report.as_deref()),
        ("--plot", args.plot.as_deref()),
    ])?;
    if let Some(t) = args.max_time
        && !(t.is_finite() && t > 0.0)
    {
        bail!("--max-time must be a positive number of seconds");
    }
    let course = args.course.course()?;
    let flight = crate::bench::flight::Flight::new(&course, args.course.laps)?;
    let lap_len = flight
        .world
        .axis()
        .filter(|a| a.is_closed())
        .map(|a| a.length_m());
    let prefix = unique_prefix("fly");
    let dir = ScratchDir::create(&prefix.replace('/', "-"))?;
    let cfg = exec_config(args, &prefix, flight.speed_law)?;
    let cfg_path = dir.path().join("exec.toml");
    std::fs::write(&cfg_path, cfg.to_toml())?;
    let summary_path = dir.path().join("exec-summary.json");
    let record_path = dir.path().join("flight.json");
    let exe = std::env::current_exe().context("locating the tunnel executable")?;

    let mut exec = Reaped::new(
        Command::new(&exe)
            .arg("exec")
            .arg("--config")
            .arg(&cfg_path)
            .arg("--summary")
            .arg(&summary_path)
            .stdout(Stdio::null())
            .spawn()
            .context("starting the executive process")?,
    );
    let min_speed = args.speed.unwrap_or(flight.speed_law.1).max(0.5);
    let distance = match flight.end {
        crate::bench::flight::End::Distance(d) | crate::bench::flight::End::Flown(d) => d,
        crate::bench::flight::End::Laps(l) => f64::from(l) * lap_len.unwrap_or(100.0),
    };
    let max_time = args.max_time.unwrap_or(30.0 + 2.0 * distance / min_speed);
    let mut sim_cmd = Command::new(&exe);
    sim_cmd
        .arg("sim")
        .args(course_args(&args.course))
        .arg("--prefix")
        .arg(&prefix)
        .arg("--seed")
        .arg(args.seed.to_string())
        .arg("--max-time")
        .arg(max_time.to_string())
        .arg("--record")
        .arg(&record_path)
        .stdout(Stdio::null());
    if args.realtime {
        sim_cmd.arg("--realtime");
    }
    if args.no_noise {
        sim_cmd.arg("--no-noise");
    }
    let mut sim = Reaped::new(sim_cmd.spawn().context("starting the plant process")?);
    let grace = Duration::from_secs(10);
    // Watch both: a signal to the bench stops both children, and an
    // executive that dies mid-flight ends the flight (the plant has been
    // holding position on its own watchdog since).
    let ended = loop {
        if signals::termination_requested() {
            // The plant writes its record on SIGTERM: the report says how far it got.
            sim.terminate(grace)?;
            exec.terminate(grace)?;
            break Ended::Signal;
        }
        if let Some(s) = sim.try_wait()? {
            break Ended::Plant(s);
        }
        if let Some(s) = exec.try_wait()? {
            sim.terminate(grace)?;
            break Ended::ExecutiveLost(s);
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let lost = match ended {
        Ended::Plant(status) => {
            match exec.terminate(grace)? {
                Some(s) if !s.success() => bail!("the executive exited with {s}"),
                _ => {}
            }
            if !status.success() {
                bail!("the plant process exited with {status}");
            }
            None
        }
        // Why the flight was cut short, and the report's `ended_by` for it.
        Ended::ExecutiveLost(s) => Some((
            format!("the executive exited with {s}"),
            format!("executive lost ({s})"),
        )),
        Ended::Signal => Some(("stopped by a signal".to_string(), "signal".to_string())),
    };

    let (mut report, rows) = match (read_record(&record_path), &lost) {
        (Ok(record), _) => record,
        (Err(_), Some((why, _))) => bail!("{why} before the flight began"),
        (Err(e), None) => return Err(e),
    };
    report.scenario = flight.name.clone();
    report.speed_mps = args.speed;
    report.yaw_estimator = cfg.estimator.primary.name().to_string();
    if let Some((why, ended_by)) = &lost {
        if report.frames == 0 {
            bail!("{why} before the flight began");
        }
        report.completed = false;
        report.ended_by = ended_by.clone();
    }
    if let Some(counts) = read_overruns(&summary_path) {
        report.overruns = Some(counts.overruns);
        report.overruns_by_task = counts.overruns_by_task;
        report.stalls = counts.stalls;
        report.overrun_cpu_max_us = counts.overrun_cpu_max_us;
        report.max_consecutive_overruns = counts.max_consecutive_overruns;
        report.data_timeouts = counts.data_timeouts;
        report.max_consecutive_overrun_frames = counts.max_consecutive_overrun_frames;
    }
    println!("{}", report.table());
    if let Some(path) = &args.report {
        std::fs::write(path, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &args.plot {
        crate::plot::flight::write_flight_svg(path, &flight, &rows, &report)?;
    }
    if let Some((why, _)) = lost {
        bail!(
            "{why} during the flight; the plant held position for {:.1} s",
            report.plant_held_s
        );
    }
    if !report.completed {
        bail!("the flight did not complete: {}", report.ended_by);
    }
    Ok(())
}

fn course_args(c: &CourseArgs) -> Vec<String> {
    let mut v = Vec::new();
    if let Some(s) = &c.scenario {
        v.extend(["--scenario".to_string(), s.clone()]);
    }
    if let Some(m) = &c.mesh {
        v.extend(["--mesh".to_string(), m.display().to_string()]);
    }
    if let Some(a) = &c.axis {
        v.extend(["--axis".to_string(), a.display().to_string()]);
    }
    if let Some(s) = &c.start {
        let xyzy = s.map(|x| x.to_string()).join(",");
        v.push(format!("--start={xyzy}"));
    }
    if let Some(d) = c.distance {
        v.extend(["--distance".to_string(), d.to_string()]);
    }
    if let Some(l) = c.laps {
        v.extend(["--laps".to_string(), l.to_string()]);
    }
    v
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

/// The budget counters of the executive's summary.
#[derive(Debug, Clone, PartialEq)]
struct ExecCounts {
    /// Task executions whose CPU time exceeded their budget.
    overruns: u64,
    /// The same by task name, only the tasks that overran.
    overruns_by_task: std::collections::BTreeMap<String, u64>,
    /// Task executions over budget in wall time only (`None`: not in the summary).
    stalls: Option<u64>,
    /// The longest CPU time of each task that overran, µs.
    overrun_cpu_max_us: std::collections::BTreeMap<String, f64>,
    /// The longest run of consecutive overruns of any task (`None`: not in the summary).
    max_consecutive_overruns: Option<u32>,
    /// Lock-step waits without a scan (`None`: not in the summary).
    data_timeouts: Option<u64>,
    /// The longest run of frames with an overrun (`None`: not in the summary).
    max_consecutive_overrun_frames: Option<u32>,
}

/// Total task overruns, the tasks that overran and total stalls, from the
/// executive's `--summary` JSON (`None` if it is missing or unreadable).
fn read_overruns(path: &Path) -> Option<ExecCounts> {
    use std::collections::BTreeMap;
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let as_u32 = |x: &serde_json::Value| x.as_u64().and_then(|k| u32::try_from(k).ok());
    let (mut overruns_by_task, mut overrun_cpu_max_us) = (BTreeMap::new(), BTreeMap::new());
    let mut max_consecutive_overruns = None;
    // One pass over the tasks: the ones that overran, their largest CPU time,
    // and the longest run of any one task's overruns.
    for t in v["summary"]["tasks"].as_array().into_iter().flatten() {
        max_consecutive_overruns =
            max_consecutive_overruns.max(as_u32(&t["max_consecutive_overruns"]));
        let (Some(name), Some(n)) = (t["name"].as_str(), t["overruns"].as_u64()) else {
            continue;
        };
        if n == 0 {
            continue;
        }
        overruns_by_task.insert(name.to_string(), n);
        if let Some(cpu) = t["cpu_max_us"].as_f64() {
            overrun_cpu_max_us.insert(name.to_string(), cpu);
        }
    }
    Some(ExecCounts {
        overrun_cpu_max_us,
        max_consecutive_overruns,
        data_timeouts: v["summary"]["data_timeouts"].as_u64(),
        max_consecutive_overrun_frames: as_u32(&v["summary"]["max_consecutive_overrun_frames"]),
        overruns: v["summary"]["overruns"].as_u64()?,
        overruns_by_task,
        stalls: v["summary"]["stalls"].as_u64(),
    })
}

#[cfg(test)]
mod tests {
    use super::read_overruns;

    #[test]
    fn overruns_are_read_by_task_and_stalls_in_total() {
        let dir = std::env::temp_dir().join(format!("fly-overruns-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("summary.json");
        let json = r#"{"summary": {"overruns": 3, "stalls": 4, "data_timeouts": 5,
            "max_consecutive_overrun_frames": 3, "tasks": [
            {"name": "attitude", "overruns": 0, "stalls": 4},
            {"name": "raster", "overruns": 1, "stalls": 0, "cpu_max_us": 250.5,
             "max_consecutive_overruns": 1},
            {"name": "cnn", "overruns": 2, "stalls": 0, "cpu_max_us": 1600.0,
             "max_consecutive_overruns": 2}]}}"#;
        std::fs::write(&path, json).unwrap();
        let c = read_overruns(&path).unwrap();
        assert_eq!((c.overruns, c.stalls), (3, Some(4)));
        assert_eq!(c.max_consecutive_overruns, Some(2));
        assert_eq!(c.data_timeouts, Some(5));
        assert_eq!(c.max_consecutive_overrun_frames, Some(3));
        assert_eq!(
            c.overruns_by_task.into_iter().collect::<Vec<_>>(),
            [("cnn".to_string(), 2), ("raster".to_string(), 1)]
        );
        assert_eq!(
            c.overrun_cpu_max_us.into_iter().collect::<Vec<_>>(),
            [("cnn".to_string(), 1600.0), ("raster".to_string(), 250.5)]
        );
        // A summary without stalls still gives its overruns.
        std::fs::write(&path, r#"{"summary": {"overruns": 0, "tasks": []}}"#).unwrap();
        let c = read_overruns(&path).unwrap();
        assert_eq!((c.overruns, c.stalls), (0, None));
        assert_eq!(c.max_consecutive_overruns, None);
        assert!(c.overruns_by_task.is_empty());
        std::fs::write(&path, "not json").unwrap();
        assert!(read_overruns(&path).is_none());
        assert!(read_overruns(&dir.join("missing.json")).is_none());
    }
}
