//! `tunnel bridge`: the flight-controller bridge between the executive's output board and
//! a PX4 or ArduPilot autopilot over MAVLink (see `tunnel_bridge`), or with `--bench` a
//! measurement of its own latency and CPU over loopback UDP.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use tunnel_bridge::file::BridgeFile;
use tunnel_bridge::{Autopilot, Bridge, BridgeOptions};
use tunnel_recorder::wire::WireInfo;
use tunnel_timing::signals;

/// Arguments of `tunnel bridge`.
#[derive(Debug, clap::Args)]
pub struct BridgeArgs {
    /// MAVLink URL of the flight controller: udpout:HOST:PORT, udpin:HOST:PORT,
    /// tcpout:HOST:PORT, tcpin:HOST:PORT or serial:PORT:BAUD (e.g.
    /// serial:/dev/ttyS2:921600).
    #[arg(long, required_unless_present = "bench")]
    pub fc: Option<String>,
    /// The autopilot: decides how the mode request (--set-mode) is made.
    #[arg(long, value_enum, default_value = "px4")]
    pub autopilot: AutopilotArg,
    /// Configuration file (TOML): a `[bridge]` section and optionally `[ipc]` with
    /// `prefix` and `root_path` (meaning what they mean to the executive). Its own file:
    /// the executive refuses sections it does not know, and so does the bridge.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override `ipc.prefix` (default "tunnel", the executive's).
    #[arg(long)]
    pub prefix: Option<String>,
    /// After streaming `bridge.set_mode_after_s`, ask for OFFBOARD (PX4) or GUIDED
    /// (ArduPilot). Without it the bridge never changes the mode; it never arms.
    #[arg(long)]
    pub set_mode: bool,
    /// SCHED_FIFO priority 1..=99 of the bridge (with `--bench`, of the writer too); a
    /// refusal is warned of.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=99))]
    pub priority: Option<u8>,
    /// Write the run's statistics as JSON here on exit.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// Record the link's bytes here (MCAP, `wire/tx` and, on a `udpout:` link, `wire/rx`;
    /// encoding `mavlink2`).
    #[arg(long, conflicts_with = "bench")]
    pub record: Option<PathBuf>,
    /// Measure the bridge's latency (board command → datagram sent) and CPU over
    /// loopback UDP instead of running it; print the figures (all of them as JSON to
    /// `--stats`).
    #[arg(long, conflicts_with_all = ["fc", "set_mode"])]
    pub bench: bool,
    /// `--bench`: run time, s.
    #[arg(long, default_value_t = 10.0)]
    pub duration: f64,
    /// `--bench`: commands per second.
    #[arg(long, default_value_t = 60.0)]
    pub rate_hz: f64,
}

/// `--autopilot`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum AutopilotArg {
    /// PX4 (OFFBOARD).
    Px4,
    /// ArduPilot Copter (GUIDED).
    Ardupilot,
}

fn read_file(path: Option<&Path>) -> Result<BridgeFile> {
    Ok(match path {
        Some(path) => BridgeFile::read(path)?,
        None => BridgeFile::default(),
    })
}

/// Runs `tunnel bridge`.
pub fn run(a: &BridgeArgs) -> Result<()> {
    super::outputs::check_files(&[
        ("--stats", a.stats.as_deref()),
        ("--record", a.record.as_deref()),
    ])?;
    if a.bench {
        return bench(a);
    }
    let file = read_file(a.config.as_deref())?;
    let opts = BridgeOptions {
        fc_url: a.fc.clone().context("--fc is required")?,
        autopilot: match a.autopilot {
            AutopilotArg::Px4 => Autopilot::Px4,
            AutopilotArg::Ardupilot => Autopilot::Ardupilot,
        },
        prefix: a
            .prefix
            .clone()
            .or(file.ipc.prefix)
            .unwrap_or_else(|| "tunnel".into()),
        root: file.ipc.root_path,
        config: file.bridge,
        set_mode: a.set_mode,
    };
    signals::install_termination_handler();
    tracing::info!(fc = %opts.fc_url, prefix = %opts.prefix, "bridge starting");
    let peer = opts.fc_url.clone();
    let mut bridge = Bridge::open(opts)?;
    let info = WireInfo::new("tunnel bridge", &peer, "mavlink2");
    let recorder = match super::wire_record::start(a.record.as_deref(), &info)? {
        Some((tap, recorder)) => {
            bridge = bridge.with_wire_tap(tap)?;
            Some(recorder)
        }
        None => None,
    };
    tunnel_bridge::bench::set_priority(a.priority);
    let stats = bridge.run(&signals::termination_requested);
    super::wire_record::finish(recorder, "bridge", bridge.wire_dropped())?;
    let json = serde_json::to_string_pretty(&stats)?;
    if let Some(p) = &a.stats {
        std::fs::write(p, &json).with_context(|| format!("writing {}", p.display()))?;
    }
    eprintln!(
        "bridge: {} setpoints ({} forwarded, {} hovers, {} stale, {} foreign; command → datagram p99 {:.0} µs), {} IMU samples, {} heartbeat losses",
        stats.setpoints_sent,
        stats.watchdog.forwarded,
        stats.watchdog.hovers,
        stats.watchdog.stale,
        stats.watchdog.foreign,
        stats.latency_us.p99,
        stats.imu_samples,
        stats.heartbeat_losses
    );
    Ok(())
}

fn bench(a: &BridgeArgs) -> Result<()> {
    anyhow::ensure!(
        a.duration.is_finite() && a.duration > 0.0,
        "--duration must be a positive number"
    );
    anyhow::ensure!(
        a.rate_hz.is_finite() && (1.0..=2_000.0).contains(&a.rate_hz),
        "--rate-hz must be 1..=2000"
    );
    let r = tunnel_bridge::bench::measure(a.duration, a.rate_hz, a.priority)?;
    let l = &r.bridge.latency_us;
    println!(
        "bridge latency, board command → UDP datagram sent ({} commands at {} Hz): p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs",
        l.count, a.rate_hz, l.p50, l.p99, l.p999, l.max
    );
    let w = &r.bridge.wake_latency_us;
    println!(
        "  of which before the bridge's turn began (writer's publish + notify, wake-up): p50 {:.1} µs, p99 {:.1} µs",
        w.p50, w.p99
    );
    println!(
        "bridge CPU: {:.1} µs per forwarded setpoint, {:.2} % of one core in total (1 ms poll included); {} of {} commands forwarded (the board's initial Hover and {} written), {} datagrams received",
        r.bridge.cpu_per_setpoint_ns as f64 / 1e3,
        r.cpu_percent,
        r.bridge.watchdog.forwarded,
        r.commands_written + 1,
        r.commands_written,
        r.datagrams_received
    );
    let json = serde_json::to_string_pretty(&r)?;
    if let Some(p) = &a.stats {
        std::fs::write(p, &json).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}
