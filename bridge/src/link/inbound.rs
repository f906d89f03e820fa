//! What the autopilot sends the bridge: its heartbeat, ATTITUDE and HIGHRES_IMU (made into
//! IMU samples on the bus) and the answers to the bridge's commands.

use super::Bridge;
use super::messages;
use super::stats::Ack;
use mavlink::MavConnection;
use mavlink::MavHeader;
use mavlink::dialects::common::{MavCmd, MavMessage};
use tunnel_timing::now_ns;

/// Most autopilot messages handled in one turn.
const MAX_RECEIVED_PER_TURN: usize = 256;
/// Most COMMAND_ACKs kept in the statistics.
pub(super) const MAX_ACKS_KEPT: usize = 32;

impl Bridge {
    /// Handles what the autopilot sent, up to a bound per turn.
    pub(super) fn receive(&mut self, now_ns: u64) {
        for _ in 0..MAX_RECEIVED_PER_TURN {
            let received = match self.wire.as_mut().and_then(super::wire::Wire::try_recv) {
                Some(r) => r,
                None => self.conn.try_recv(),
            };
            match received {
                Ok((header, msg)) => self.handle(&header, &msg, now_ns),
                Err(mavlink::error::MessageReadError::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return;
                }
                Err(mavlink::error::MessageReadError::Io(_)) => {
                    // A closed or failing link: counted, and the loop goes on (a TCP or
                    // serial peer may come back; the heartbeat watch reports the loss).
                    self.stats.receive_errors += 1;
                    return;
                }
                Err(_) => self.stats.receive_errors += 1,
            }
        }
    }

    pub(super) fn handle(&mut self, header: &MavHeader, msg: &MavMessage, now_ns: u64) {
        let (sys, comp) = self.target();
        if header.system_id != u32::from(sys) || header.component_id != comp {
            return;
        }
        match msg {
            MavMessage::HEARTBEAT(_) => {
                self.heartbeat.beat(now_ns);
                self.stats.heartbeats_received += 1;
            }
            MavMessage::ATTITUDE(d) => self.imu.on_attitude(d),
            MavMessage::HIGHRES_IMU(d) => {
                if let Some(p) = &self.imu_pub
                    && let Some(s) = self.imu.on_highres_imu(d, now_ns)
                    && p.send_copy(s).is_ok()
                {
                    self.stats.imu_samples += 1;
                }
            }
            MavMessage::COMMAND_ACK(a) => self.on_ack(a.command, a.result as u32),
            MavMessage::TIMESYNC(t) => self.on_timesync(t.tc1, t.ts1),
            _ => {}
        }
    }

    /// A request of the autopilot (`tc1` 0) is answered with this clock; a reply to ours
    /// updates the offset the IMU samples are stamped with.
    fn on_timesync(&mut self, tc1: i64, ts1: i64) {
        let now = now_ns();
        if tc1 == 0 {
            let reply = messages::timesync_reply(ts1, now);
            self.stats.timesync_requests_answered += u64::from(self.send(&reply));
        } else if self.timesync.on_reply(tc1, ts1, now)
            && let Some(offset) = self.timesync.offset_ns()
        {
            self.stats.timesync_replies += 1;
            self.imu.set_sync_offset(offset);
        }
    }

    /// An ACK of a request still awaited is logged and kept; any other (a repeat,
    /// or one the bridge never asked for) is only counted, so a peer flooding ACKs
    /// neither floods the log nor grows anything.
    pub(super) fn on_ack(&mut self, command: MavCmd, result: u32) {
        if !self.requests.answer(command) {
            self.stats.unsolicited_acks += 1;
            return;
        }
        if self.stats.acks.len() < MAX_ACKS_KEPT {
            self.stats.acks.push(Ack {
                command: command as u32,
                result,
            });
        }
        if result == 0 {
            tracing::info!("flight controller accepted {command:?}");
        } else {
            tracing::warn!("flight controller refused {command:?}: MAV_RESULT {result}");
        }
    }
}
