//! The bridge's periodic work: its 1 Hz heartbeat, the watch on the autopilot's, TIMESYNC
//! requests, the stream rate requests, the mode request (only when asked for) and the board check.

use super::{BOARD_CHECK_NS, Bridge, HEARTBEAT_PERIOD_NS, messages};
use crate::config::s_to_ns;
use crate::heartbeat::LinkHealth;
use crate::link::messages::{ATTITUDE_ID, HIGHRES_IMU_ID};
use crate::watchdog::Phase;
use mavlink::dialects::common::{MavCmd, MavMessage};
use tunnel_ipc::{FC_LINK_PERIOD_NS, FcLinkSample, Zeroed};

impl Bridge {
    /// Heartbeat out and in, requests, the board's presence and writer.
    pub(super) fn housekeeping(&mut self, now_ns: u64) {
        if now_ns >= self.next_heartbeat_ns {
            self.next_heartbeat_ns = now_ns + HEARTBEAT_PERIOD_NS;
            if self.send(&messages::heartbeat()) {
                self.stats.heartbeats_sent += 1;
            }
        }
        if now_ns >= self.next_timesync_ns {
            self.next_timesync_ns = now_ns + s_to_ns(1.0 / self.opts.config.timesync_rate_hz);
            self.send(&messages::timesync_request(tunnel_timing::now_ns()));
        }
        let losses = self.heartbeat.losses();
        let health = self.heartbeat.check(now_ns);
        if self.heartbeat.losses() > losses {
            tracing::warn!("flight controller heartbeat lost");
        }
        self.report_link(now_ns, health);
        if health == LinkHealth::Alive && !self.intervals_requested && self.imu_pub.is_some() {
            self.intervals_requested = true;
            let t = self.target();
            let c = self.opts.config;
            let cmd = MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL;
            self.requests.push(
                cmd,
                messages::set_message_interval(t, ATTITUDE_ID, c.attitude_rate_hz),
                now_ns,
            );
            self.requests.push(
                cmd,
                messages::set_message_interval(t, HIGHRES_IMU_ID, c.imu_rate_hz),
                now_ns,
            );
        }
        self.maybe_request_mode(now_ns, health);
        let due: Vec<MavMessage> = self.requests.due(now_ns).collect();
        for m in &due {
            self.send(m);
        }
        if now_ns >= self.next_board_check_ns {
            self.next_board_check_ns = now_ns + BOARD_CHECK_NS;
            self.check_board();
        }
    }

    /// Publishes the link's health for the executive at each change and every
    /// [`FC_LINK_PERIOD_NS`].
    fn report_link(&mut self, now_ns: u64, health: LinkHealth) {
        let r = &mut self.link_report;
        if r.last == Some(health) && now_ns < r.next_ns {
            return;
        }
        r.seq += 1;
        r.last = Some(health);
        r.next_ns = now_ns + FC_LINK_PERIOD_NS;
        let mut s = FcLinkSample::zeroed();
        s.seq = r.seq;
        s.stamp_ns = now_ns;
        s.heartbeat_age_ns = self.heartbeat.age_ns(now_ns).unwrap_or(u64::MAX);
        s.losses = self.heartbeat.losses();
        s.link = health.code() as u8;
        if self.link_pub.send_copy(s).is_err() {
            self.stats.send_errors += 1;
        }
    }

    pub(super) fn maybe_request_mode(&mut self, now_ns: u64, health: LinkHealth) {
        let streaming = matches!(
            self.watchdog.phase(),
            Phase::Following | Phase::Hovering { .. }
        );
        self.streaming_since_ns = streaming.then(|| self.streaming_since_ns.unwrap_or(now_ns));
        let streamed_ns = self
            .streaming_since_ns
            .map_or(0, |t| now_ns.saturating_sub(t));
        if self.opts.set_mode
            && !self.mode_requested
            && health == LinkHealth::Alive
            && self.watchdog.phase() == Phase::Following
            && streamed_ns >= s_to_ns(self.opts.config.set_mode_after_s)
        {
            self.mode_requested = true;
            self.stats.mode_requests += 1;
            tracing::info!(
                "asking the flight controller for {}",
                self.opts.autopilot.mode_name()
            );
            let m = messages::set_mode(self.target(), self.opts.autopilot);
            self.requests.push(MavCmd::MAV_CMD_DO_SET_MODE, m, now_ns);
        }
    }
}
