//! The bridge process core: one loop between the executive's output board and the
//! autopilot's MAVLink link.
//!
//! Each turn it drains what the autopilot sent (heartbeat, ATTITUDE, HIGHRES_IMU,
//! COMMAND_ACK, TIMESYNC), reads the newest board command and lets the [`watchdog`](crate::watchdog)
//! decide which setpoint to send, sends its own 1 Hz heartbeat, its TIMESYNC requests and
//! the outstanding requests, then waits on the board's `command` event for at most [`POLL_SLICE_NS`]. IMU
//! samples go out on the bus's IMU topic (the bridge is its only publisher). The bridge
//! never arms; it asks for the setpoint-following mode only when told to, after
//! setpoints have streamed for `set_mode_after_s`.

mod inbound;
pub mod messages;
mod outbound;
mod periodic;
pub mod requests;
pub mod stats;
mod wake;
mod wire;

use crate::config::{BridgeConfig, s_to_ns};
use crate::convert::imu::ImuAssembler;
use crate::convert::timesync::TimeSync;
use crate::heartbeat::{HeartbeatMonitor, LinkHealth};
use crate::watchdog::SetpointWatchdog;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use mavlink::dialects::common::{MavCmd, MavComponent, MavMessage};
use mavlink::{MavConnection, MavHeader};
use messages::Autopilot;
use requests::Requests;
use stats::BridgeStats;
use tunnel_ipc::wire_tap::WireTap;
use tunnel_ipc::{
    Bus, BusError, COMMAND, FC_LINK_TOPIC, FcLinkSample, IMU_TOPIC, ImuSample, OutputReader,
};
use tunnel_timing::{HistogramBounds, LatencyHistogram, now_ns, thread_cpu_ns};

/// Longest wait for a board command before the loop turns again (to read the autopilot).
pub const POLL_SLICE_NS: u64 = 1_000_000;
/// How often a missing board is looked for and a present one's writer checked.
const BOARD_CHECK_NS: u64 = 100_000_000;
/// The bridge's heartbeat period.
const HEARTBEAT_PERIOD_NS: u64 = 1_000_000_000;

/// Why the bridge cannot run.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The configuration is out of range.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// The MAVLink connection could not be made.
    #[error("cannot connect to the flight controller at {url:?}: {source}")]
    Connect {
        /// The connection URL.
        url: String,
        /// The reason.
        source: std::io::Error,
    },
    /// The bus could not be opened.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// The latency histogram could not be made.
    #[error(transparent)]
    Histogram(#[from] tunnel_timing::HistogramCreateError),
}

/// What the bridge last told the executive of the autopilot link.
#[derive(Debug, Clone, Copy, Default)]
struct LinkReport {
    seq: u64,
    last: Option<LinkHealth>,
    next_ns: u64,
}

/// Where and how the bridge runs.
#[derive(Debug, Clone)]
pub struct BridgeOptions {
    /// MAVLink URL of the flight controller (`udpout:`, `tcpout:`, `serial:PORT:BAUD`, …).
    pub fc_url: String,
    /// Which autopilot: decides the mode request.
    pub autopilot: Autopilot,
    /// The bus prefix of the executive.
    pub prefix: String,
    /// iceoryx2 root directory (as the executive's `ipc.root_path`), if not the default.
    pub root: Option<std::path::PathBuf>,
    /// Timeouts and rates.
    pub config: BridgeConfig,
    /// Ask for OFFBOARD/GUIDED after streaming `set_mode_after_s`.
    pub set_mode: bool,
}

/// The bridge: its ports, its watchdogs and its counts.
pub struct Bridge {
    opts: BridgeOptions,
    conn: mavlink::Connection<MavMessage>,
    bus: Bus<ipc::Service>,
    board: Option<OutputReader<ipc::Service>>,
    listener: Listener<ipc::Service>,
    wake: wake::Wake,
    imu_pub: Option<Publisher<ipc::Service, ImuSample, ()>>,
    link_pub: Publisher<ipc::Service, FcLinkSample, ()>,
    link_report: LinkReport,
    watchdog: SetpointWatchdog,
    heartbeat: HeartbeatMonitor,
    imu: ImuAssembler,
    timesync: TimeSync,
    requests: Requests,
    latency: LatencyHistogram,
    wake_latency: LatencyHistogram,
    scan_latency: LatencyHistogram,
    stats: BridgeStats,
    seen: Option<(u64, u64)>,
    writer_gone: bool,
    start_ns: u64,
    next_board_check_ns: u64,
    next_heartbeat_ns: u64,
    next_timesync_ns: u64,
    streaming_since_ns: Option<u64>,
    mode_requested: bool,
    intervals_requested: bool,
    forward_cpu_ns: u64,
    /// A duplicate of a `udpout:` link's socket, for the wire tap to read.
    socket: Option<std::net::UdpSocket>,
    /// The wire tap, when recording.
    wire: Option<wire::Wire>,
}

impl Bridge {
    /// Connects to the flight controller and opens the bus (the board is opened once the
    /// executive has made it).
    pub fn open(opts: BridgeOptions) -> Result<Self, BridgeError> {
        opts.config.validate()?;
        let (mut conn, link_fd, socket) =
            connect(&opts.fc_url).map_err(|source| BridgeError::Connect {
                url: opts.fc_url.clone(),
                source,
            })?;
        // MAVLink 2 is sent; a peer still on MAVLink 1 (before it switches) is heard.
        conn.set_allow_recv_any_version(true);
        let bus =
            Bus::<ipc::Service>::open_at("tunnel-bridge", &opts.prefix, opts.root.as_deref())?;
        let listener = bus.listener(COMMAND)?;
        // SAFETY: the descriptor stays open while the listener lives, and the bridge
        // holds both.
        let listener_fd = unsafe { listener.file_descriptor().native_handle() };
        let wake = wake::Wake::new(listener_fd, link_fd);
        let imu_pub = if opts.config.publish_imu {
            Some(bus.publisher(&IMU_TOPIC)?)
        } else {
            None
        };
        let link_pub = bus.publisher(&FC_LINK_TOPIC)?;
        let cfg = opts.config;
        let latency = LatencyHistogram::new(HistogramBounds::default())?;
        let wake_latency = latency.clone();
        let scan_latency = latency.clone();
        let now = now_ns();
        Ok(Self {
            conn,
            board: None,
            listener,
            wake,
            imu_pub,
            link_pub,
            link_report: LinkReport::default(),
            bus,
            watchdog: SetpointWatchdog::new(cfg.watchdog()),
            heartbeat: HeartbeatMonitor::new(s_to_ns(cfg.heartbeat_timeout_s)),
            imu: ImuAssembler::new(
                cfg.max_attitude_age_ms,
                u64::from(cfg.max_imu_lag_ms) * 1_000_000,
            ),
            timesync: TimeSync::new(u64::from(cfg.timesync_max_rtt_ms) * 1_000_000),
            requests: Requests::default(),
            latency,
            wake_latency,
            scan_latency,
            stats: empty_stats(),
            seen: None,
            writer_gone: false,
            start_ns: now,
            next_board_check_ns: now,
            next_heartbeat_ns: now,
            next_timesync_ns: now,
            streaming_since_ns: None,
            mode_requested: false,
            intervals_requested: false,
            forward_cpu_ns: 0,
            socket,
            wire: None,
            opts,
        })
    }

    /// Records the link's bytes into `tap` from now on ([`wire`]).
    pub fn with_wire_tap(mut self, tap: WireTap) -> Result<Self, BridgeError> {
        let wire =
            wire::Wire::new(tap, self.socket.take()).map_err(|source| BridgeError::Connect {
                url: self.opts.fc_url.clone(),
                source,
            })?;
        self.wire = Some(wire);
        Ok(self)
    }

    /// Reads and writes the wire tap had no room for, so far.
    pub fn wire_dropped(&self) -> u64 {
        self.wire.as_ref().map_or(0, wire::Wire::dropped)
    }

    /// Runs until `stop()` is true; returns the run's statistics.
    pub fn run(&mut self, stop: &dyn Fn() -> bool) -> BridgeStats {
        let cpu0 = thread_cpu_ns();
        self.start_ns = now_ns();
        while !stop() {
            self.turn(now_ns());
            self.wait();
        }
        self.stats.cpu_total_ns = thread_cpu_ns().saturating_sub(cpu0);
        self.stats.wall_ns = now_ns().saturating_sub(self.start_ns);
        self.stats()
    }

    /// One turn of the loop at `now_ns`: the board first (a wake-up by the command event
    /// is answered before anything else), then the autopilot, then the periodic work.
    fn turn(&mut self, now_ns: u64) {
        self.forward(now_ns);
        self.receive(now_ns);
        self.housekeeping(now_ns);
    }

    /// Waits for the board's event, the autopilot or the slice, and takes the events.
    fn wait(&mut self) {
        if self.wake.wait(POLL_SLICE_NS) {
            // The events only wake the loop: the turn reads the board itself.
            let _ = self.listener.try_wait(|_| {});
        }
    }

    fn header(&self) -> MavHeader {
        MavHeader {
            system_id: u32::from(self.opts.config.system_id),
            component_id: MavComponent::MAV_COMP_ID_ONBOARD_COMPUTER as u8,
            sequence: 0,
        }
    }

    fn send(&mut self, msg: &MavMessage) -> bool {
        let header = self.header();
        let ok = match self.wire.as_mut() {
            Some(w) => w.send(&self.conn, header, msg),
            None => self.conn.send(&header, msg).is_ok(),
        };
        self.stats.send_errors += u64::from(!ok);
        ok
    }

    fn target(&self) -> (u8, u8) {
        (
            self.opts.config.target_system,
            self.opts.config.target_component,
        )
    }

    /// The statistics so far.
    pub fn stats(&mut self) -> BridgeStats {
        let mut s = self.stats.clone();
        s.watchdog = self.watchdog.counts();
        s.heartbeat_losses = self.heartbeat.losses();
        s.link = self.heartbeat.check(now_ns());
        s.imu_refused = self.imu.refused();
        s.autopilot_clock_restarts = self.imu.clock_restarts() + self.timesync.restarts();
        s.timesync_rtt_us = self.timesync.rtt_ns().map(|ns| ns as f64 / 1e3);
        s.timesync_offset_ns = self
            .timesync
            .offset_ns()
            .and_then(|o| i64::try_from(o).ok());
        s.latency_us = self.latency.summary();
        s.wake_latency_us = self.wake_latency.summary();
        s.scan_to_setpoint_us = self.scan_latency.summary();
        s.cpu_per_setpoint_ns = self.forward_cpu_ns / s.watchdog.forwarded.max(1);
        s
    }

    /// Mode requests and interval requests sent so far (attempts counted).
    pub fn request_attempts(&self, command: MavCmd) -> u32 {
        self.requests.attempts(command)
    }
}

/// A MAVLink connection, and for a `udpout:` endpoint a duplicate of its socket to wait on.
type Link = (
    mavlink::Connection<MavMessage>,
    Option<std::os::fd::OwnedFd>,
    Option<std::net::UdpSocket>,
);

/// The flight-controller URLs the bridge connects with, as `--fc` takes them.
pub const FC_URL_FORMS: [&str; 5] = [
    "udpout:HOST:PORT",
    "udpin:HOST:PORT",
    "tcpout:HOST:PORT",
    "tcpin:HOST:PORT",
    "serial:PORT:BAUD",
];

/// Refuses a URL of none of the [`FC_URL_FORMS`]' schemes, naming them.
fn check_scheme(url: &str) -> std::io::Result<()> {
    let scheme = url.split(':').next().unwrap_or_default();
    let known = FC_URL_FORMS
        .iter()
        .any(|f| f.split(':').next() == Some(scheme) && url.len() > scheme.len() + 1);
    if known {
        Ok(())
    } else {
        Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "not a flight-controller URL; expected {}",
                FC_URL_FORMS.join(", ")
            ),
        ))
    }
}

/// `mavlink::connect`, except that a `udpout:` endpoint gets a connected socket: it sends
/// without a route lookup per datagram and hears only the flight controller.
fn connect(url: &str) -> std::io::Result<Link> {
    use mavlink::Connectable as _;
    check_scheme(url)?;
    let Some(addr) = url.strip_prefix("udpout:") else {
        return Ok((mavlink::connect::<MavMessage>(url)?, None, None));
    };
    let peer = std::net::ToSocketAddrs::to_socket_addrs(addr)?
        .next()
        .ok_or_else(|| std::io::Error::other(format!("{addr}: no address")))?;
    let local = if peer.is_ipv4() {
        "0.0.0.0:0"
    } else {
        "[::]:0"
    };
    let socket = std::net::UdpSocket::bind(local)?;
    socket.connect(peer)?;
    let wait_fd = std::os::fd::OwnedFd::from(socket.try_clone()?);
    let own = socket.try_clone()?;
    let conn = mavlink::UdpConfig::from_socket(socket, mavlink::UdpMode::Udpout)?
        .connect::<MavMessage>()?;
    Ok((conn, Some(wait_fd), Some(own)))
}

fn empty_stats() -> BridgeStats {
    BridgeStats {
        setpoints_sent: 0,
        watchdog: Default::default(),
        heartbeats_sent: 0,
        heartbeats_received: 0,
        heartbeat_losses: 0,
        link: LinkHealth::NeverSeen,
        imu_samples: 0,
        imu_refused: 0,
        autopilot_clock_restarts: 0,
        timesync_replies: 0,
        timesync_requests_answered: 0,
        timesync_rtt_us: None,
        timesync_offset_ns: None,
        acks: Vec::with_capacity(inbound::MAX_ACKS_KEPT),
        unsolicited_acks: 0,
        mode_requests: 0,
        send_errors: 0,
        receive_errors: 0,
        latency_us: Default::default(),
        wake_latency_us: Default::default(),
        scan_to_setpoint_us: Default::default(),
        cpu_per_setpoint_ns: 0,
        cpu_total_ns: 0,
        wall_ns: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_url_of_no_known_scheme_is_refused_naming_the_forms() {
        for good in [
            "udpout:127.0.0.1:14540",
            "serial:/dev/ttyS2:921600",
            "tcpin:0.0.0.0:5760",
        ] {
            assert!(check_scheme(good).is_ok(), "{good}");
        }
        for bad in ["foo:bar", "127.0.0.1:14540", "udpout:", "", "udp:1.2.3.4:5"] {
            let e = check_scheme(bad).unwrap_err().to_string();
            assert!(
                e.contains("udpout:HOST:PORT") && e.contains("serial:PORT:BAUD"),
                "{bad}: {e}"
            );
        }
    }
}
