//! From the board to the autopilot: the newest command through the watchdog into a
//! setpoint datagram, and the board itself, opened once the executive made it and let go
//! once its run ended.

use super::Bridge;
use crate::watchdog::{Phase, Send, SendKind};
use mavlink::dialects::common::MavMessage;
use tunnel_timing::{now_ns, thread_cpu_ns};

impl Bridge {
    /// Reads the board and sends what the watchdog decides; the CPU time of a turn that
    /// forwards a new command is counted.
    pub(super) fn forward(&mut self, now_ns: u64) {
        let fresh = self.board.as_ref().is_some_and(|b| {
            let c = b.command();
            self.seen != Some((c.epoch, c.seq))
        });
        let cpu0 = if fresh { thread_cpu_ns() } else { 0 };
        if fresh {
            self.read_board(now_ns);
        }
        if let Some(send) = self.watchdog.poll(now_ns) {
            self.send_setpoint(&send, now_ns);
        }
        if fresh {
            self.forward_cpu_ns += thread_cpu_ns().saturating_sub(cpu0);
        }
    }

    /// Reads the newest board command; true when a new one was accepted.
    pub(super) fn read_board(&mut self, now_ns: u64) -> bool {
        let Some(board) = self.board.as_ref() else {
            return false;
        };
        let cmd = board.command();
        if self.seen == Some((cmd.epoch, cmd.seq)) {
            return false;
        }
        self.seen = Some((cmd.epoch, cmd.seq));
        self.watchdog.accept(&cmd, now_ns, self.writer_gone)
    }

    /// Sends a setpoint decided in the turn that began at `turn_ns`.
    pub(super) fn send_setpoint(&mut self, send: &Send, turn_ns: u64) {
        let ms = (now_ns().saturating_sub(self.start_ns) / 1_000_000) as u32;
        let (sys, comp) = self.target();
        let msg =
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(send.velocity.to_setpoint(ms, sys, comp));
        if self.send(&msg) {
            self.stats.setpoints_sent += 1;
            if send.kind == SendKind::New && send.command_stamp_ns > 0 {
                self.latency
                    .record(now_ns().saturating_sub(send.command_stamp_ns));
                self.wake_latency
                    .record(turn_ns.saturating_sub(send.command_stamp_ns));
                if send.scan_stamp_ns > 0 {
                    self.scan_latency
                        .record(now_ns().saturating_sub(send.scan_stamp_ns));
                }
            }
        }
    }

    /// Opens the board once it exists; lets go of it once its run has ended and its writer
    /// is gone, so a restarted executive can create it again.
    pub(super) fn check_board(&mut self) {
        match &self.board {
            None => {
                self.board = self.bus.open_output_board().ok();
                self.writer_gone = false;
            }
            // Only once the commands have stopped coming: the check cleans up dead
            // nodes, which is not free.
            Some(b)
                if matches!(
                    self.watchdog.phase(),
                    Phase::Hovering { .. } | Phase::Released
                ) =>
            {
                self.writer_gone = b.writer_gone();
                if self.writer_gone {
                    self.board = None;
                }
            }
            Some(_) => {}
        }
    }
}
