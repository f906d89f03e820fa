//! What one bridge run did, for its report.

use crate::heartbeat::LinkHealth;
use crate::watchdog::WatchdogCounts;
use tunnel_timing::PercentilesUs;

/// The answer to one command the bridge sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Ack {
    /// `MAV_CMD` number.
    pub command: u32,
    /// `MAV_RESULT` number (0 accepted).
    pub result: u32,
}

/// Statistics of a bridge run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BridgeStats {
    /// Setpoint datagrams sent (new, re-sent and hover).
    pub setpoints_sent: u64,
    /// The watchdog's counts: forwarded, re-sent, hovers, stale and foreign commands.
    pub watchdog: WatchdogCounts,
    /// Heartbeats sent.
    pub heartbeats_sent: u64,
    /// Autopilot heartbeats received.
    pub heartbeats_received: u64,
    /// Times the autopilot's heartbeat was lost.
    pub heartbeat_losses: u64,
    /// The link's health at the end.
    pub link: LinkHealth,
    /// IMU samples published.
    pub imu_samples: u64,
    /// HIGHRES_IMU messages refused (non-finite numbers).
    pub imu_refused: u64,
    /// Times the autopilot's clock went back or jumped (reboots).
    pub autopilot_clock_restarts: u64,
    /// TIMESYNC replies of the autopilot used for the clock offset.
    pub timesync_replies: u64,
    /// TIMESYNC requests of the autopilot answered.
    pub timesync_requests_answered: u64,
    /// Round trip of the TIMESYNC estimate in use at the end, µs (`None`: no reply).
    pub timesync_rtt_us: Option<f64>,
    /// Companion minus autopilot clock at the end, ns (`None`: no reply).
    pub timesync_offset_ns: Option<i64>,
    /// COMMAND_ACKs of the bridge's requests, in order (at most the first 32).
    pub acks: Vec<Ack>,
    /// COMMAND_ACKs of no request awaiting one (repeats, or never asked for).
    pub unsolicited_acks: u64,
    /// Mode requests sent.
    pub mode_requests: u64,
    /// Messages that failed to send.
    pub send_errors: u64,
    /// Frames that failed to parse, and failed reads (e.g. nobody listening yet).
    pub receive_errors: u64,
    /// Board command (its `stamp_ns`) → setpoint datagram sent, µs.
    pub latency_us: PercentilesUs,
    /// Board command (its `stamp_ns`) → the bridge's turn that read it began: the part of
    /// `latency_us` spent before the bridge ran (the writer's publish and notify, the
    /// wake-up), µs.
    pub wake_latency_us: PercentilesUs,
    /// The newest sweep's last beam of the command's pair (its `scan_stamp_ns`, as the
    /// LiDAR driver stamped it on this clock) → setpoint datagram sent: sensor to
    /// flight-controller link, µs. Forwarded commands only.
    pub scan_to_setpoint_us: PercentilesUs,
    /// CPU time of reading, converting and sending each forwarded command, mean ns.
    pub cpu_per_setpoint_ns: u64,
    /// CPU time of the whole run (waiting included), ns.
    pub cpu_total_ns: u64,
    /// Wall time of the run, ns.
    pub wall_ns: u64,
}
