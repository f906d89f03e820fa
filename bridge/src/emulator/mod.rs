//! An autopilot emulator for the simulator plant: PX4's side of the MAVLink link.
//!
//! Over any `mavlink` connection (e.g. `udpin:127.0.0.1:14540`, where the bridge points
//! `udpout:`) it takes `SET_POSITION_TARGET_LOCAL_NED` velocity setpoints in
//! `MAV_FRAME_BODY_NED` and hands them to the plant as heading-frame velocities
//! ([`Guidance`]); it sends HEARTBEAT (`MAV_AUTOPILOT_PX4`, `MAV_TYPE_QUADROTOR`, custom
//! mode OFFBOARD while setpoints stream, Position otherwise), and ATTITUDE and HIGHRES_IMU
//! from the state the plant gives it at the rates asked; it answers
//! `MAV_CMD_SET_MESSAGE_INTERVAL` and `MAV_CMD_DO_SET_MODE` with COMMAND_ACK and TIMESYNC
//! requests with its time since boot (ns, the time base of its ATTITUDE and HIGHRES_IMU);
//! and it keeps PX4's offboard-loss failsafe ([`offboard`]).
//!
//! It never blocks and never starts a thread, so a plant drives it in lock-step or real
//! time alike: each step it calls [`AutopilotEmulator::poll`] (read what arrived, get the
//! guidance) and [`AutopilotEmulator::publish_state`] (send what is due). All times are
//! the plant's. (Opening a `tcpin:` endpoint waits for its client; `udpin:` does not.)

pub mod offboard;
pub mod state;
pub mod streams;

use crate::convert::setpoint::HeadingVelocity;
use mavlink::dialects::common::{
    COMMAND_ACK_DATA, COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavMessage,
    MavModeFlag, MavResult, MavState, MavType, TIMESYNC_DATA,
};
use mavlink::{MavConnection, MavHeader};
pub use offboard::{FlightMode, Guidance, HoldCause, Offboard};
pub use state::VehicleState;
use streams::{Schedule, Stream};

/// Most messages read in one [`AutopilotEmulator::poll`].
const MAX_RECEIVED_PER_POLL: usize = 256;
const HEARTBEAT_PERIOD_NS: u64 = 1_000_000_000;

/// PX4's default offboard-loss timeout (`COM_OF_LOSS_T`), s.
pub const PX4_OFFBOARD_LOSS_S: f64 = 1.0;

/// The emulator's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmulatorConfig {
    /// Offboard-loss timeout (PX4 `COM_OF_LOSS_T`), ns.
    pub offboard_loss_timeout_ns: u64,
    /// ATTITUDE rate until asked otherwise, Hz (0: off).
    pub attitude_rate_hz: f64,
    /// HIGHRES_IMU rate until asked otherwise, Hz (0: off).
    pub imu_rate_hz: f64,
    /// The autopilot's MAVLink system id.
    pub system_id: u8,
    /// The autopilot's MAVLink component id.
    pub component_id: u8,
}

impl Default for EmulatorConfig {
    /// PX4 on an Onboard link: 1 s loss timeout, ATTITUDE 100 Hz, HIGHRES_IMU 50 Hz.
    fn default() -> Self {
        Self {
            offboard_loss_timeout_ns: (PX4_OFFBOARD_LOSS_S * 1e9) as u64,
            attitude_rate_hz: 100.0,
            imu_rate_hz: 50.0,
            system_id: 1,
            component_id: 1,
        }
    }
}

/// Why the emulator cannot run.
#[derive(Debug, thiserror::Error)]
pub enum EmulatorError {
    /// The connection could not be made.
    #[error("cannot open the emulator's MAVLink endpoint {url:?}: {source}")]
    Connect {
        /// The URL.
        url: String,
        /// The reason.
        source: std::io::Error,
    },
}

/// What the emulator received, sent and did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct EmulatorStats {
    /// Valid setpoints taken.
    pub setpoints: u64,
    /// Setpoints refused (other frame or mask, non-finite).
    pub setpoints_refused: u64,
    /// Heartbeats received from the peer.
    pub peer_heartbeats: u64,
    /// Offboard-loss failsafes.
    pub failsafes: u64,
    /// COMMAND_ACKs sent.
    pub acks: u64,
    /// TIMESYNC requests answered.
    pub timesync_answered: u64,
    /// Heartbeats sent.
    pub heartbeats_sent: u64,
    /// ATTITUDE messages sent.
    pub attitude_sent: u64,
    /// HIGHRES_IMU messages sent.
    pub imu_sent: u64,
    /// Frames that failed to parse.
    pub receive_errors: u64,
}

/// The emulated autopilot.
pub struct AutopilotEmulator {
    conn: mavlink::Connection<MavMessage>,
    cfg: EmulatorConfig,
    offboard: Offboard,
    attitude: Schedule,
    imu: Schedule,
    boot_ns: Option<u64>,
    next_heartbeat_ns: u64,
    stats: EmulatorStats,
}

impl AutopilotEmulator {
    /// Opens the endpoint `url` (any `mavlink::connect` address).
    pub fn connect(url: &str, cfg: EmulatorConfig) -> Result<Self, EmulatorError> {
        let mut conn =
            mavlink::connect::<MavMessage>(url).map_err(|source| EmulatorError::Connect {
                url: url.to_string(),
                source,
            })?;
        // MAVLink 2 is sent; a peer still on MAVLink 1 (before it switches) is heard.
        conn.set_allow_recv_any_version(true);
        Ok(Self {
            conn,
            cfg,
            offboard: Offboard::new(cfg.offboard_loss_timeout_ns),
            attitude: Schedule::new(cfg.attitude_rate_hz),
            imu: Schedule::new(cfg.imu_rate_hz),
            boot_ns: None,
            next_heartbeat_ns: 0,
            stats: EmulatorStats::default(),
        })
    }

    /// Reads what arrived (without blocking, a bounded number of messages), answers
    /// commands, sends the 1 Hz heartbeat when due, and returns what to fly at `now_ns`.
    pub fn poll(&mut self, now_ns: u64) -> Guidance {
        self.boot_ns.get_or_insert(now_ns);
        for _ in 0..MAX_RECEIVED_PER_POLL {
            match self.conn.try_recv() {
                Ok((h, msg)) => self.handle(&h, &msg, now_ns),
                Err(mavlink::error::MessageReadError::Io(_)) => break,
                Err(_) => self.stats.receive_errors += 1,
            }
        }
        if now_ns >= self.next_heartbeat_ns {
            self.next_heartbeat_ns = now_ns + HEARTBEAT_PERIOD_NS;
            let hb = self.heartbeat(now_ns);
            self.stats.heartbeats_sent += u64::from(self.send(&hb));
        }
        self.guidance(now_ns)
    }

    /// What to fly at `now_ns` (without reading the link).
    pub fn guidance(&mut self, now_ns: u64) -> Guidance {
        self.offboard.guidance(now_ns)
    }

    /// Sends the ATTITUDE and HIGHRES_IMU due at `state.time_ns`; returns how many
    /// messages were sent.
    pub fn publish_state(&mut self, state: &VehicleState) -> usize {
        let now = state.time_ns;
        let since_boot_ns = self.since_boot_ns(now);
        let mut sent = 0;
        if self.attitude.due(now) {
            let m = MavMessage::ATTITUDE(state.attitude((since_boot_ns / 1_000_000) as u32));
            if self.send(&m) {
                self.stats.attitude_sent += 1;
                sent += 1;
            }
        }
        if self.imu.due(now) {
            let m = MavMessage::HIGHRES_IMU(state.highres_imu(since_boot_ns / 1_000));
            if self.send(&m) {
                self.stats.imu_sent += 1;
                sent += 1;
            }
        }
        sent
    }

    /// The mode reported at `now_ns`.
    pub fn mode(&mut self, now_ns: u64) -> FlightMode {
        self.offboard.mode(now_ns)
    }

    /// The counts so far.
    pub fn stats(&self) -> EmulatorStats {
        EmulatorStats {
            failsafes: self.offboard.failsafes(),
            ..self.stats
        }
    }

    /// The current interval of ATTITUDE and HIGHRES_IMU, ns (0 = off).
    pub fn intervals_ns(&self) -> (u64, u64) {
        (self.attitude.interval_ns(), self.imu.interval_ns())
    }

    fn send(&self, msg: &MavMessage) -> bool {
        let h = MavHeader {
            system_id: u32::from(self.cfg.system_id),
            component_id: self.cfg.component_id,
            sequence: 0,
        };
        // Before a udpin endpoint has heard its peer a send goes nowhere (Ok(0)).
        matches!(self.conn.send(&h, msg), Ok(n) if n > 0)
    }

    /// The autopilot's time since boot at `now_ns` (it boots at the first call), ns: the
    /// time base of its ATTITUDE, HIGHRES_IMU and TIMESYNC answers.
    fn since_boot_ns(&mut self, now_ns: u64) -> u64 {
        now_ns.saturating_sub(*self.boot_ns.get_or_insert(now_ns))
    }

    fn heartbeat(&mut self, now_ns: u64) -> MavMessage {
        let mode = self.offboard.mode(now_ns);
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: mode.px4_custom_mode(),
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    fn handle(&mut self, _h: &MavHeader, msg: &MavMessage, now_ns: u64) {
        match msg {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(d) => {
                let ours = d.target_system == self.cfg.system_id || d.target_system == 0;
                match HeadingVelocity::from_setpoint(d) {
                    Ok(v) if ours => {
                        self.offboard.setpoint(v, now_ns);
                        self.stats.setpoints += 1;
                    }
                    _ => self.stats.setpoints_refused += 1,
                }
            }
            MavMessage::HEARTBEAT(_) => self.stats.peer_heartbeats += 1,
            MavMessage::TIMESYNC(t) if t.tc1 == 0 => {
                let since_boot_ns = self.since_boot_ns(now_ns);
                let reply = MavMessage::TIMESYNC(TIMESYNC_DATA {
                    tc1: i64::try_from(since_boot_ns).unwrap_or(i64::MAX).max(1),
                    ts1: t.ts1,
                });
                self.stats.timesync_answered += u64::from(self.send(&reply));
            }
            MavMessage::COMMAND_LONG(c) => {
                let result = self.command(c, now_ns);
                let ack = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                    command: c.command,
                    result,
                });
                self.stats.acks += u64::from(self.send(&ack));
            }
            _ => {}
        }
    }

    fn command(&mut self, c: &COMMAND_LONG_DATA, now_ns: u64) -> MavResult {
        match c.command {
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                let stream = Stream::from_message_id(c.param1 as u32);
                let schedule = match stream {
                    Some(Stream::Attitude) => &mut self.attitude,
                    Some(Stream::HighresImu) => &mut self.imu,
                    None => return MavResult::MAV_RESULT_UNSUPPORTED,
                };
                if schedule.set_interval_us(c.param2) {
                    MavResult::MAV_RESULT_ACCEPTED
                } else {
                    MavResult::MAV_RESULT_DENIED
                }
            }
            MavCmd::MAV_CMD_DO_SET_MODE => {
                let main_mode = c.param2 as u32;
                match main_mode {
                    offboard::PX4_MAIN_MODE_OFFBOARD
                        if self.offboard.mode(now_ns) == FlightMode::Offboard =>
                    {
                        MavResult::MAV_RESULT_ACCEPTED
                    }
                    // PX4 refuses OFFBOARD without a setpoint stream.
                    offboard::PX4_MAIN_MODE_OFFBOARD => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
                    // The emulated mode follows the setpoint stream; no other mode is kept.
                    _ => MavResult::MAV_RESULT_UNSUPPORTED,
                }
            }
            _ => MavResult::MAV_RESULT_UNSUPPORTED,
        }
    }
}
