//! The plant's side of the executive's outputs: lock-step waits for the command that
//! answers each scan (on the command event, sliced so a signal ends the wait, and shorter
//! once the executive has missed one), real time takes whatever is newest; the board is let
//! go when the executive's run ends, so a restarted executive can claim it; telemetry feeds
//! the record.

use super::PlantLoop;
use crate::ended_by::EndedBy;
use crate::plant_error::{IpcContext, PlantError};
use tunnel_ipc::{CommandSample, Mode, Reason};
use tunnel_timing::now_ns;
use tunnel_timing::signals::termination_requested;

/// Lock-step: how long the plant waits for each scan's answer once the executive has
/// missed one, s. Short, so a lost executive costs the flight little wall time while the
/// plant's own watchdog holds position; long enough to catch an executive that is only
/// late (one lock-step frame takes well under 2 ms).
pub const LOST_EXECUTIVE_WAIT_S: f64 = 0.002;

/// Lock-step: how long the plant waits for the executive's next command when a fault
/// withheld the scan, s: about two frames, in which the executive's scan wait times out
/// and it answers on its own.
pub const WITHHELD_SCAN_WAIT_S: f64 = 0.035;

/// The longest single wait on the command event, s: the wait is sliced so the loop checks
/// for termination at least this often.
const WAIT_SLICE_S: f64 = 0.1;

/// Sequence numbers of the executive's outputs already taken in.
#[derive(Debug, Default)]
pub(super) struct Seen {
    pub(super) command_seq: u64,
    pub(super) telemetry_seq: u64,
    pub(super) latency_scan_seq: u64,
}

/// Whether the executive is answering, as lock-step's wait needs to know.
#[derive(Debug, Default)]
pub(super) struct Link {
    pub(super) answered_once: bool,
    pub(super) lost: bool,
}

impl PlantLoop<'_> {
    /// Takes in the executive's newest outputs until the command answering this scan
    /// arrives (lock-step), the wait times out, or a signal cuts it short; real time takes
    /// in what is there and returns at once. True when the scan was answered.
    pub fn await_answer(&mut self) -> Result<bool, PlantError> {
        let wait_start = now_ns();
        loop {
            let answered = self.take_outputs();
            if answered || self.opt.realtime {
                return Ok(answered);
            }
            let limit_s = self.wait_limit_s();
            let waited_s = now_ns().saturating_sub(wait_start) as f64 * 1e-9;
            if waited_s >= limit_s || !self.wait_for_command(limit_s - waited_s)? {
                return Ok(false);
            }
        }
    }

    /// How long lock-step waits for this scan's answer, s.
    pub(super) fn wait_limit_s(&self) -> f64 {
        if self.withheld {
            WITHHELD_SCAN_WAIT_S
        } else if !self.link.answered_once {
            self.opt.startup_timeout_s
        } else if self.link.lost {
            LOST_EXECUTIVE_WAIT_S
        } else {
            self.opt.command_timeout_s
        }
    }

    /// Waits on the command event for at most `left_s` (sliced); false when a signal cut
    /// the wait short.
    pub(super) fn wait_for_command(&mut self, left_s: f64) -> Result<bool, PlantError> {
        let slice = core::time::Duration::from_secs_f64(left_s.min(WAIT_SLICE_S));
        if let Err(e) = tunnel_ipc::wait::wait_at_most(&self.ports.command_listener, |_| {}, slice)
        {
            // A signal cuts the wait short: the loop's next turn ends the flight.
            if termination_requested() {
                return Ok(false);
            }
            return Err(e).ipc("waiting for a command");
        }
        if !self.link.answered_once {
            // An executive that subscribed after the first scan was sent
            // gets it only when the publisher delivers its history
            // (lazily, on the next send or this call); then wake it.
            self.ports.deliver_history()?;
        }
        Ok(true)
    }

    /// Reads the output board once: applies a new command (real time) or the answer to
    /// this scan (lock-step). True when this scan is answered (lock-step only). When the
    /// executive's run ends (a command with reason STOPPED, or no writer left after the
    /// executive was lost) the plant lets go of the board, so a restarted executive can
    /// create it again and the plant's watchdog takes up the new run.
    pub(super) fn take_outputs(&mut self) -> bool {
        let Some(c) = self.ports.open_board().map(|b| b.command()) else {
            return false;
        };
        let mut run_ended = false;
        let mut answered = false;
        if c.seq > self.seen.command_seq {
            self.seen.command_seq = c.seq;
            // The run's last command: hold at once, then let go of the board (below); an
            // answer the run gave this scan before it stopped does not replace it.
            run_ended = c.reason().contains(Reason::STOPPED);
            // Without a scan to answer (a fault withheld it) any new command answers.
            answered = self.withheld && !self.opt.realtime;
            if run_ended || answered {
                self.apply(&c);
            }
            self.take_command(&c);
        }
        answered |= !run_ended && self.take_answer();
        run_ended |= self.link.lost && self.ports.board().is_some_and(|b| b.writer_gone());
        if run_ended {
            self.ports.release_board();
            self.seen.command_seq = 0;
            self.seen.telemetry_seq = 0;
        }
        answered
    }

    /// Lock-step: the answer is what the frame that ran on this scan sent, kept in its
    /// telemetry: a Hover the executive published since, while it waited in vain for this
    /// scan (the plant was late), must not replace it. True when this scan is answered.
    pub(super) fn take_answer(&mut self) -> bool {
        let Some(t) = self.ports.board().map(|b| b.telemetry()) else {
            return false;
        };
        let answers = t
            .scan_seqs
            .iter()
            .zip(self.lidar_seqs)
            .all(|(a, s)| *a >= s);
        if !self.opt.realtime && t.seq > 0 && answers {
            self.apply(&t.command());
            return true;
        }
        false
    }

    /// Counts a new command; real time also times and applies it.
    pub(super) fn take_command(&mut self, c: &CommandSample) {
        // Real time: a time-triggered executive stamps its command
        // as it sends it, on CLOCK_MONOTONIC like the scan's stamp:
        // scan stamp → command sent, for the first command that
        // answers each scan.
        let newest_seq = c.scan_seqs[0].max(c.scan_seqs[1]);
        if self.opt.realtime
            && newest_seq > self.seen.latency_scan_seq
            && c.scan_stamp_ns > 0
            && c.stamp_ns >= c.scan_stamp_ns
        {
            self.seen.latency_scan_seq = newest_seq;
            self.latency.record(c.stamp_ns - c.scan_stamp_ns);
        }
        self.rec.commands += 1;
        if self.opt.realtime {
            self.apply(c);
        }
    }

    /// Hands a command of the output board to the plant (not when the commands come over
    /// MAVLink); the mode in force changes if the plant took it.
    pub(super) fn apply(&mut self, c: &CommandSample) {
        if self.autopilot.is_none() {
            self.follow(c);
        }
    }

    /// Hands a command to the plant; the mode in force changes if the plant took it.
    pub(super) fn follow(&mut self, c: &CommandSample) {
        if self.plant.set_command(c) {
            self.mode = Mode::from_code(c.mode);
            self.applied = Some(*c);
        }
    }

    /// Books the scan as answered or not. `Some` when the flight ends here: a signal cut
    /// the wait, or no executive ever answered.
    pub(super) fn judge_answer(&mut self, answered: bool, sent_ns: u64) -> Option<EndedBy> {
        if answered {
            self.latency.record(now_ns().saturating_sub(sent_ns));
            self.link = Link {
                answered_once: true,
                lost: false,
            };
            return None;
        }
        if termination_requested() {
            return Some(EndedBy::Signal);
        }
        if !self.opt.realtime && !self.withheld {
            self.rec.unanswered += 1;
            self.link.lost = self.link.answered_once;
            if !self.link.answered_once {
                return Some(EndedBy::NoExecutiveAnswered);
            }
        }
        None
    }

    /// Takes in the executive's telemetry if there is a new sample: counters, health
    /// reasons and the latest circle C and ψd.
    pub(super) fn read_telemetry(&mut self) {
        let Some(t) = self
            .ports
            .board()
            .map(|b| b.telemetry())
            .filter(|t| t.seq > self.seen.telemetry_seq)
        else {
            return;
        };
        self.seen.telemetry_seq = t.seq;
        self.rec.take_telemetry(&t);
        let truth = self.truths.at(t.scan_stamp_ns);
        self.latest.update(
            t.scan_stamp_ns,
            t.radius_m,
            [t.psi_d_rad, t.psi_cnn_rad],
            truth,
        );
    }
}
