//! The processes of one `tunnel fly`: the executive, the plant, and on the
//! wire the LiDAR drivers and the bridge; how they are started, watched
//! and stopped.

use super::{FlyArgs, KillArg};
use crate::cmd::sim::CourseArgs;
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;
use tunnel_bench::child::Reaped;
use tunnel_bench::ended_by::EndedBy;
use tunnel_bench::flight::{End, Flight};
use tunnel_timing::signals;

/// How the two processes ended.
pub(super) enum Ended {
    /// The plant ended the flight (its exit status).
    Plant(std::process::ExitStatus),
    /// The executive exited first (its status); the plant was then stopped.
    ExecutiveLost(std::process::ExitStatus),
    /// A signal to the bench stopped both.
    Signal,
}

/// The files of one flight in its scratch folder.
pub(super) struct Paths {
    /// The executive's configuration.
    pub(super) cfg: PathBuf,
    /// The executive's `--summary`.
    pub(super) summary: PathBuf,
    /// The plant's record of the flight.
    pub(super) record: PathBuf,
    /// The bridge's `--stats`.
    pub(super) bridge_stats: PathBuf,
}

impl Paths {
    pub(super) fn in_dir(dir: &Path) -> Self {
        Self {
            cfg: dir.join("exec.toml"),
            summary: dir.join("exec-summary.json"),
            record: dir.join("flight.json"),
            bridge_stats: dir.join("bridge-stats.json"),
        }
    }
}

/// The processes of one flight.
pub(super) struct Loop {
    exec: Reaped,
    sim: Reaped,
    bridge: Option<Reaped>,
    drivers: Vec<Reaped>,
}

/// How long a child is given to stop on SIGTERM.
const GRACE: Duration = Duration::from_secs(10);

impl Loop {
    /// Starts the executive, then the bridge and the LiDAR drivers the
    /// flight needs, then the plant.
    pub(super) fn start(
        args: &FlyArgs,
        flight: &Flight,
        prefix: &str,
        paths: &Paths,
    ) -> Result<Self> {
        let exe = std::env::current_exe().context("locating the tunnel executable")?;
        let exec = spawn_exec(&exe, paths, args.record.as_deref())?;
        let mut sim_cmd = plant_command(&exe, args, prefix, max_time_s(args, flight), paths);
        let bridge = if args.hil {
            Some(spawn_bridge(&exe, &mut sim_cmd, args, prefix, paths)?)
        } else {
            None
        };
        if let Some(kill) = args.kill {
            add_kill(&mut sim_cmd, kill, args.kill_at, &exec, bridge.as_ref())?;
        }
        let drivers = if args.lidars_on_wire() {
            spawn_drivers(&exe, &mut sim_cmd, args.record.as_deref(), &paths.cfg)?
        } else {
            Vec::new()
        };
        if args.no_noise {
            sim_cmd.arg("--no-noise");
        }
        let sim = Reaped::new(sim_cmd.spawn().context("starting the plant process")?);
        Ok(Self {
            exec,
            sim,
            bridge,
            drivers,
        })
    }

    /// Watches every process until the flight ends: a signal to the bench
    /// stops the plant and the executive, and an executive that dies
    /// mid-flight ends the flight (the plant has been holding position on its
    /// own watchdog since). A process killed on purpose is not a lost one:
    /// the plant flies on. A driver or bridge that exits fails the flight.
    pub(super) fn watch(&mut self, args: &FlyArgs) -> Result<Ended> {
        loop {
            if signals::termination_requested() {
                // The plant writes its record on SIGTERM: the report says how far it got.
                self.sim.terminate(GRACE)?;
                self.exec.terminate(GRACE)?;
                return Ok(Ended::Signal);
            }
            if let Some(s) = self.sim.try_wait()? {
                return Ok(Ended::Plant(s));
            }
            if args.kill != Some(KillArg::Exec)
                && let Some(s) = self.exec.try_wait()?
            {
                self.sim.terminate(GRACE)?;
                return Ok(Ended::ExecutiveLost(s));
            }
            let watched_bridge = self
                .bridge
                .as_mut()
                .filter(|_| args.kill != Some(KillArg::Bridge));
            if let Some(s) = self
                .drivers
                .iter_mut()
                .chain(watched_bridge)
                .find_map(|d| d.try_wait().ok().flatten())
            {
                self.sim.terminate(GRACE)?;
                self.exec.terminate(GRACE)?;
                bail!("a LiDAR driver or the bridge exited with {s}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Stops what still runs once the flight `ended`; why the flight was cut
    /// short and the report's `ended_by` for it, or `None` if the plant ended
    /// it. A plant or (unless killed on purpose) an executive that failed
    /// fails the flight.
    pub(super) fn stop(
        &mut self,
        args: &FlyArgs,
        ended: Ended,
    ) -> Result<Option<(String, EndedBy)>> {
        for d in self.drivers.iter_mut().chain(self.bridge.as_mut()) {
            d.terminate(GRACE)?;
        }
        Ok(match ended {
            Ended::Plant(status) => {
                match self.exec.terminate(GRACE)? {
                    Some(s) if !s.success() && args.kill != Some(KillArg::Exec) => {
                        bail!("the executive exited with {s}")
                    }
                    _ => {}
                }
                if !status.success() {
                    bail!("the plant process exited with {status} (its own message is above)");
                }
                None
            }
            Ended::ExecutiveLost(s) => Some((
                format!("the executive exited with {s}"),
                EndedBy::ExecutiveLost(s.to_string()),
            )),
            Ended::Signal => Some(("stopped by a signal".to_string(), EndedBy::Signal)),
        })
    }
}

/// The flight's simulated time limit, s: long enough for its distance or
/// laps at the slowest speed flown.
fn max_time_s(args: &FlyArgs, flight: &Flight) -> f64 {
    let lap_len = flight
        .world
        .axis()
        .filter(|a| a.is_closed())
        .map(|a| a.length_m());
    let min_speed = args.speed.unwrap_or(flight.speed_law.1).max(0.5);
    let distance = match flight.end {
        End::Distance(d) | End::Flown(d) => d,
        End::Laps(l) => f64::from(l) * lap_len.unwrap_or(100.0),
    };
    args.max_time_s(distance, min_speed)
}

/// Starts `tunnel exec` on the flight's configuration.
fn spawn_exec(exe: &Path, paths: &Paths, record: Option<&Path>) -> Result<Reaped> {
    let mut cmd = Command::new(exe);
    cmd.arg("exec")
        .arg("--config")
        .arg(&paths.cfg)
        .arg("--summary")
        .arg(&paths.summary);
    if let Some(path) = record {
        cmd.arg("--record").arg(path).arg("--record-truth");
    }
    Ok(Reaped::new(
        cmd.stdout(Stdio::null())
            .spawn()
            .context("starting the executive process")?,
    ))
}

/// `tunnel sim` for the course, without the options of the bridge, the
/// kill, the drivers and the noise.
fn plant_command(
    exe: &Path,
    args: &FlyArgs,
    prefix: &str,
    max_time_s: f64,
    paths: &Paths,
) -> Command {
    let mut cmd = Command::new(exe);
    cmd.arg("sim")
        .args(course_args(&args.course))
        .arg("--prefix")
        .arg(prefix)
        .arg("--seed")
        .arg(args.seed.to_string())
        .arg("--max-time")
        .arg(max_time_s.to_string())
        .arg("--record")
        .arg(&paths.record)
        .args(args.lidar.args())
        .stdout(Stdio::null());
    if args.realtime() {
        cmd.arg("--realtime");
    }
    cmd
}

/// Starts `tunnel bridge` to the plant's emulated PX4 on a free loopback UDP
/// port, which the plant is told to serve.
fn spawn_bridge(
    exe: &Path,
    sim_cmd: &mut Command,
    args: &FlyArgs,
    prefix: &str,
    paths: &Paths,
) -> Result<Reaped> {
    let port = free_udp_port()?;
    sim_cmd.arg(format!("--mavlink=udpin:127.0.0.1:{port}"));
    sim_cmd.arg(format!("--offboard-loss-s={}", args.offboard_loss_s));
    let mut cmd = Command::new(exe);
    cmd.args(["bridge", "--fc"])
        .arg(format!("udpout:127.0.0.1:{port}"))
        .arg("--prefix")
        .arg(prefix)
        .arg("--stats")
        .arg(&paths.bridge_stats);
    if let Some(path) = &args.record {
        cmd.arg("--record").arg(beside(path, "bridge"));
    }
    Ok(Reaped::new(
        cmd.stdout(Stdio::null())
            .spawn()
            .context("starting the bridge")?,
    ))
}

/// Tells the plant to SIGKILL the process `kill` at `kill_at_s`.
fn add_kill(
    sim_cmd: &mut Command,
    kill: KillArg,
    kill_at_s: f64,
    exec: &Reaped,
    bridge: Option<&Reaped>,
) -> Result<()> {
    let (pid, fault) = match kill {
        KillArg::Exec => (exec.id(), "exec-kill"),
        KillArg::Bridge => (bridge.and_then(Reaped::id), "bridge-kill"),
    };
    let pid = pid.context("the process to kill is not running")?;
    sim_cmd
        .args(["--fault", fault, "--fault-at-s"])
        .arg(kill_at_s.to_string())
        .arg("--fault-pid")
        .arg(pid.to_string());
    Ok(())
}

/// Starts a `tunnel lidar` driver per mount on a free loopback TCP port,
/// which the plant is told to serve as a SCIP sensor.
fn spawn_drivers(
    exe: &Path,
    sim_cmd: &mut Command,
    record: Option<&Path>,
    cfg: &Path,
) -> Result<Vec<Reaped>> {
    let ports = free_ports()?;
    sim_cmd.arg(format!(
        "--lidar-server=top=127.0.0.1:{},bottom=127.0.0.1:{}",
        ports[0], ports[1]
    ));
    let mut drivers = Vec::new();
    for (mount, port) in ["top", "bottom"].into_iter().zip(ports) {
        let mut cmd = Command::new(exe);
        cmd.args(["lidar", "--mount", mount, "--addr"])
            .arg(format!("127.0.0.1:{port}"))
            .arg("--config")
            .arg(cfg);
        if let Some(path) = record {
            cmd.arg("--record")
                .arg(beside(path, &format!("lidar-{mount}")));
        }
        drivers.push(Reaped::new(
            cmd.stdout(Stdio::null())
                .spawn()
                .context("starting a LiDAR driver")?,
        ));
    }
    Ok(drivers)
}

/// The processes that record their wire beside the flight recording in this
/// flight: both drivers when the LiDARs are on the wire, the bridge with `--hil`.
pub(super) fn wire_roles(args: &FlyArgs) -> Vec<&'static str> {
    let drivers = args
        .lidars_on_wire()
        .then_some(["lidar-top", "lidar-bottom"]);
    let bridge = args.hil.then_some("bridge");
    drivers.into_iter().flatten().chain(bridge).collect()
}

/// The wire recording of process `role` beside the flight recording `record`:
/// `flight.mcap` → `flight.lidar-top.mcap`.
pub(super) fn beside(record: &Path, role: &str) -> PathBuf {
    let mut name = record.file_stem().unwrap_or_default().to_os_string();
    name.push(format!(".{role}.mcap"));
    record.with_file_name(name)
}

/// Two loopback TCP ports free now (bound, read and released), for the SCIP sensors.
fn free_ports() -> Result<[u16; 2]> {
    let a = std::net::TcpListener::bind("127.0.0.1:0")?;
    let b = std::net::TcpListener::bind("127.0.0.1:0")?;
    Ok([a.local_addr()?.port(), b.local_addr()?.port()])
}

/// A loopback UDP port free now, for the emulated autopilot.
fn free_udp_port() -> Result<u16> {
    Ok(std::net::UdpSocket::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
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
