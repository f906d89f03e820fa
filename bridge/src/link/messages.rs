//! The MAVLink messages the bridge sends besides setpoints: its heartbeat, the stream-rate
//! requests and the mode request, and the autopilot flavours that choose the mode.

use mavlink::dialects::common::{
    COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavState,
    MavType, TIMESYNC_DATA,
};

/// MAVLink message id of ATTITUDE.
pub const ATTITUDE_ID: u32 = 30;
/// MAVLink message id of HIGHRES_IMU.
pub const HIGHRES_IMU_ID: u32 = 105;

/// The autopilot on the other end, which decides how the mode request is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Autopilot {
    /// PX4: OFFBOARD is custom main mode 6.
    Px4,
    /// ArduPilot Copter: GUIDED is custom mode 4.
    Ardupilot,
}

impl Autopilot {
    /// `MAV_CMD_DO_SET_MODE` param1 (base mode: custom mode enabled) and param2 (custom
    /// mode) of the mode that follows velocity setpoints.
    pub fn mode_params(self) -> (f32, f32) {
        match self {
            Self::Px4 => (1.0, 6.0),
            Self::Ardupilot => (1.0, 4.0),
        }
    }

    /// The mode's name, for logs.
    pub fn mode_name(self) -> &'static str {
        match self {
            Self::Px4 => "OFFBOARD",
            Self::Ardupilot => "GUIDED",
        }
    }
}

/// The companion computer's heartbeat.
pub fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn command(target: (u8, u8), command: MavCmd, p1: f32, p2: f32) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p1,
        param2: p2,
        command,
        target_system: target.0,
        target_component: target.1,
        ..COMMAND_LONG_DATA::DEFAULT
    })
}

/// `MAV_CMD_SET_MESSAGE_INTERVAL`: message `id` at `rate_hz`.
pub fn set_message_interval(target: (u8, u8), id: u32, rate_hz: f64) -> MavMessage {
    let interval_us = (1e6 / rate_hz).round() as f32;
    command(
        target,
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        id as f32,
        interval_us,
    )
}

/// A TIMESYNC request sent at `now_ns` (companion clock).
pub fn timesync_request(now_ns: u64) -> MavMessage {
    MavMessage::TIMESYNC(TIMESYNC_DATA {
        tc1: 0,
        ts1: i64::try_from(now_ns).unwrap_or(i64::MAX),
    })
}

/// The answer to a TIMESYNC request whose sender stamped `ts1`, read at `now_ns`.
pub fn timesync_reply(ts1: i64, now_ns: u64) -> MavMessage {
    MavMessage::TIMESYNC(TIMESYNC_DATA {
        tc1: i64::try_from(now_ns).unwrap_or(i64::MAX),
        ts1,
    })
}

/// `MAV_CMD_DO_SET_MODE` to the autopilot's setpoint-following mode.
pub fn set_mode(target: (u8, u8), autopilot: Autopilot) -> MavMessage {
    let (p1, p2) = autopilot.mode_params();
    command(target, MavCmd::MAV_CMD_DO_SET_MODE, p1, p2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mode_requests_are_offboard_and_guided() {
        let MavMessage::COMMAND_LONG(c) = set_mode((1, 1), Autopilot::Px4) else {
            panic!()
        };
        assert_eq!((c.command as u32, c.param1, c.param2), (176, 1.0, 6.0));
        let MavMessage::COMMAND_LONG(c) = set_mode((1, 1), Autopilot::Ardupilot) else {
            panic!()
        };
        assert_eq!((c.param1, c.param2), (1.0, 4.0));
    }

    #[test]
    fn interval_is_in_microseconds() {
        let MavMessage::COMMAND_LONG(c) = set_message_interval((1, 1), ATTITUDE_ID, 100.0) else {
            panic!()
        };
        assert_eq!(
            (c.command as u32, c.param1, c.param2),
            (511, 30.0, 10_000.0)
        );
    }

    #[test]
    fn the_heartbeat_is_an_onboard_controller() {
        let MavMessage::HEARTBEAT(h) = heartbeat() else {
            panic!()
        };
        assert_eq!((h.mavtype as u32, h.autopilot as u32), (18, 8));
    }
}
