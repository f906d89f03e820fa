//! The bridge's own command watchdog: which setpoint to stream to the autopilot, if any.
//!
//! It follows one executive run ([`tunnel_ipc::RunFollower`]) and forwards each new
//! command of that run as it arrives (the executive's rate), re-sending the newest at
//! least every `resend_period_ns` (≥ 2 Hz, which PX4's offboard mode needs) while it is
//! fresh. It hovers — streams zero velocity and zero yaw rate — for `hold_ns` when
//!
//! - the newest command is older than `command_timeout_ns` (the executive is dead or
//!   stuck),
//! - a command of another run arrives while the followed one is alive (not stopped, its
//!   board writer not gone, not stale), or
//! - the followed run stopped (its last command carries `STOPPED`).
//!
//! After the hold it goes silent: with no setpoint stream the autopilot's own
//! offboard-loss failsafe (PX4 `COM_OF_LOSS_T` → `COM_OBL_RC_ACT`, ArduPilot
//! `GUID_TIMEOUT`) takes over. A new command of the followed run, or the first one of a
//! new run once the followed one has ended, resumes forwarding. Pure: times are passed in.
//!
//! ```
//! use tunnel_bridge::watchdog::{SetpointWatchdog, WatchdogConfig, SendKind};
//! use tunnel_ipc::{CommandSample, Mode};
//! let mut wd = SetpointWatchdog::new(WatchdogConfig::default());
//! let mut cmd = CommandSample::hover(1, 0, [0, 0], 0).with_epoch(7);
//! cmd.mode = Mode::Nominal as u8;
//! cmd.vx_mps = 1.0;
//! assert!(wd.accept(&cmd, 0, false));
//! assert_eq!(wd.poll(0).unwrap().kind, SendKind::New);
//! // 0.3 s later the command is stale: hover, then silence after the hold.
//! assert_eq!(wd.poll(300_000_000).unwrap().kind, SendKind::Hover);
//! assert!(wd.poll(1_400_000_000).is_none());
//! ```

use crate::convert::setpoint::HeadingVelocity;
use tunnel_ipc::{Admission, CommandSample, Reason, RunFollower};

/// The watchdog's timing, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WatchdogConfig {
    /// A command older than this is stale.
    pub command_timeout_ns: u64,
    /// How long to stream hover before going silent.
    pub hold_ns: u64,
    /// Longest gap between two setpoints while streaming.
    pub resend_period_ns: u64,
}

impl Default for WatchdogConfig {
    /// 0.2 s timeout, 1 s hold, re-send at 10 Hz.
    fn default() -> Self {
        Self {
            command_timeout_ns: 200_000_000,
            hold_ns: 1_000_000_000,
            resend_period_ns: 100_000_000,
        }
    }
}

/// Why the bridge is streaming hover.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HoverCause {
    /// The newest command is older than the timeout.
    Stale,
    /// A command of another executive run arrived while the followed one is alive.
    OtherRun,
    /// The followed run stopped.
    Stopped,
}

/// What the watchdog is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// No command yet: silent.
    Waiting,
    /// Forwarding the followed run's commands.
    Following,
    /// Streaming hover since `since_ns`.
    Hovering {
        /// When the hover began.
        since_ns: u64,
        /// Why.
        cause: HoverCause,
    },
    /// Hover held for its time: silent, the autopilot's failsafe has the vehicle.
    Released,
}

/// Why a setpoint is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SendKind {
    /// A new command of the followed run.
    New,
    /// The newest command again, to keep the stream at its minimum rate.
    Resend,
    /// Zero velocity and yaw rate.
    Hover,
}

/// A setpoint to send now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Send {
    /// The velocity, heading frame FLU.
    pub velocity: HeadingVelocity,
    /// Why it is sent.
    pub kind: SendKind,
    /// `stamp_ns` of the command forwarded (`New` only, else 0).
    pub command_stamp_ns: u64,
    /// `scan_stamp_ns` of the command forwarded (`New` only, else 0).
    pub scan_stamp_ns: u64,
}

/// Counts of what the watchdog saw and did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct WatchdogCounts {
    /// New commands forwarded.
    pub forwarded: u64,
    /// Re-sent setpoints.
    pub resent: u64,
    /// Hover setpoints sent.
    pub hover_setpoints: u64,
    /// Times hover began.
    pub hovers: u64,
    /// Hovers begun because the command went stale.
    pub stale: u64,
    /// Commands of another run refused.
    pub foreign: u64,
    /// Commands whose `seq` was not newer than the last.
    pub not_newer: u64,
    /// Times the stream went silent after the hold.
    pub releases: u64,
}

/// The setpoint state machine.
#[derive(Debug, Clone)]
pub struct SetpointWatchdog {
    cfg: WatchdogConfig,
    run: RunFollower,
    newest: Option<(CommandSample, u64)>,
    phase: Phase,
    pending: bool,
    last_sent_ns: Option<u64>,
    counts: WatchdogCounts,
}

impl SetpointWatchdog {
    /// A watchdog that has seen no command.
    pub fn new(cfg: WatchdogConfig) -> Self {
        Self {
            cfg,
            run: RunFollower::new(),
            newest: None,
            phase: Phase::Waiting,
            pending: false,
            last_sent_ns: None,
            counts: WatchdogCounts::default(),
        }
    }

    fn stale(&self, now_ns: u64) -> bool {
        self.newest
            .as_ref()
            .is_some_and(|(_, t)| now_ns.saturating_sub(*t) > self.cfg.command_timeout_ns)
    }

    fn hover(&mut self, cause: HoverCause, now_ns: u64) {
        if !matches!(self.phase, Phase::Hovering { .. }) {
            self.counts.hovers += 1;
            self.counts.stale += u64::from(cause == HoverCause::Stale);
            self.phase = Phase::Hovering {
                since_ns: now_ns,
                cause,
            };
            self.pending = true;
        }
    }

    /// Takes a command read from the board at `now_ns`; `writer_gone`: the board has no
    /// writer any more (its executive ended). True when it is followed from now on.
    pub fn accept(&mut self, cmd: &CommandSample, now_ns: u64, writer_gone: bool) -> bool {
        let ended = self.stale(now_ns) || writer_gone;
        match self.run.admit(cmd, ended) {
            Admission::OtherRun => {
                self.counts.foreign += 1;
                if self.phase == Phase::Following {
                    self.hover(HoverCause::OtherRun, now_ns);
                }
                return false;
            }
            Admission::SameRun => {
                if self
                    .newest
                    .as_ref()
                    .is_some_and(|(last, _)| cmd.seq <= last.seq)
                {
                    self.counts.not_newer += 1;
                    return false;
                }
            }
            Admission::NewRun => {}
        }
        self.newest = Some((*cmd, now_ns));
        if cmd.reason().contains(Reason::STOPPED) {
            self.phase = Phase::Following;
            self.hover(HoverCause::Stopped, now_ns);
        } else {
            self.phase = Phase::Following;
            self.pending = true;
        }
        true
    }

    fn due(&self, now_ns: u64) -> bool {
        self.pending
            || self
                .last_sent_ns
                .is_none_or(|t| now_ns.saturating_sub(t) >= self.cfg.resend_period_ns)
    }

    /// The setpoint to send at `now_ns`, if any; call it often (at least every
    /// `resend_period_ns`) and after every accepted command.
    pub fn poll(&mut self, now_ns: u64) -> Option<Send> {
        if self.phase == Phase::Following && self.stale(now_ns) {
            self.hover(HoverCause::Stale, now_ns);
        }
        let send = match self.phase {
            Phase::Waiting | Phase::Released => return None,
            Phase::Hovering { since_ns, .. } => {
                if now_ns.saturating_sub(since_ns) >= self.cfg.hold_ns {
                    self.phase = Phase::Released;
                    self.counts.releases += 1;
                    return None;
                }
                if !self.due(now_ns) {
                    return None;
                }
                self.counts.hover_setpoints += 1;
                Send {
                    velocity: HeadingVelocity::HOVER,
                    kind: SendKind::Hover,
                    command_stamp_ns: 0,
                    scan_stamp_ns: 0,
                }
            }
            Phase::Following => {
                let (cmd, _) = self.newest?;
                if !self.due(now_ns) {
                    return None;
                }
                let new = self.pending;
                if new {
                    self.counts.forwarded += 1;
                } else {
                    self.counts.resent += 1;
                }
                Send {
                    velocity: HeadingVelocity::from_command(&cmd),
                    kind: if new { SendKind::New } else { SendKind::Resend },
                    command_stamp_ns: if new { cmd.stamp_ns } else { 0 },
                    scan_stamp_ns: if new { cmd.scan_stamp_ns } else { 0 },
                }
            }
        };
        self.pending = false;
        self.last_sent_ns = Some(now_ns);
        Some(send)
    }

    /// What the watchdog is doing.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The counts so far.
    pub fn counts(&self) -> WatchdogCounts {
        self.counts
    }

    /// The epoch of the run followed, if any.
    pub fn epoch(&self) -> Option<u64> {
        self.run.epoch()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tunnel_ipc::Mode;

    const MS: u64 = 1_000_000;

    fn cmd(epoch: u64, seq: u64, vx: f32) -> CommandSample {
        let mut c = CommandSample::hover(seq, seq * 16 * MS, [seq, seq], 0).with_epoch(epoch);
        c.mode = Mode::Nominal as u8;
        c.vx_mps = vx;
        c
    }

    fn wd() -> SetpointWatchdog {
        SetpointWatchdog::new(WatchdogConfig::default())
    }

    #[test]
    fn silent_until_the_first_command_then_forwards_each_new_one_once() {
        let mut w = wd();
        assert!(w.poll(0).is_none());
        assert!(w.accept(&cmd(1, 1, 2.0), 0, false));
        let s = w.poll(0).unwrap();
        assert_eq!(
            (s.kind, s.velocity.vx_mps, s.command_stamp_ns),
            (SendKind::New, 2.0, 16 * MS)
        );
        assert!(w.poll(MS).is_none(), "nothing new, not yet due");
        assert!(w.accept(&cmd(1, 2, 3.0), 16 * MS, false));
        assert_eq!(w.poll(16 * MS).unwrap().velocity.vx_mps, 3.0);
        assert!(!w.accept(&cmd(1, 2, 9.0), 17 * MS, false), "same seq again");
        assert_eq!(w.counts().not_newer, 1);
    }

    #[test]
    fn resends_at_the_minimum_rate_while_the_command_is_fresh() {
        let cfg = WatchdogConfig {
            command_timeout_ns: 2_000 * MS,
            resend_period_ns: 400 * MS,
            ..Default::default()
        };
        let mut w = SetpointWatchdog::new(cfg);
        w.accept(&cmd(1, 1, 1.0), 0, false);
        w.poll(0).unwrap();
        let mut sends = Vec::new();
        for t_ms in (10..=1_990).step_by(10) {
            if let Some(s) = w.poll(t_ms * MS) {
                sends.push((t_ms, s.kind, s.velocity.vx_mps));
            }
        }
        assert_eq!(sends.len(), 4, "{sends:?}");
        assert!(
            sends
                .iter()
                .all(|&(_, k, v)| k == SendKind::Resend && v == 1.0)
        );
        let gaps: Vec<u64> = sends.windows(2).map(|p| p[1].0 - p[0].0).collect();
        assert!(gaps.iter().all(|&g| g == 400), "{gaps:?}: at least 2.5 Hz");
        assert_eq!(w.counts().resent, 4);
    }

    #[test]
    fn a_stale_command_hovers_for_the_hold_then_stops_streaming() {
        let mut w = wd();
        w.accept(&cmd(1, 1, 1.0), 0, false);
        w.poll(0);
        assert_eq!(
            w.poll(200 * MS).unwrap().kind,
            SendKind::Resend,
            "at the timeout still fresh"
        );
        let h = w.poll(201 * MS).unwrap();
        assert_eq!(
            (h.kind, h.velocity),
            (SendKind::Hover, HeadingVelocity::HOVER)
        );
        assert_eq!(
            w.phase(),
            Phase::Hovering {
                since_ns: 201 * MS,
                cause: HoverCause::Stale
            }
        );
        let hovers = (202..1_201).filter(|t| w.poll(t * MS).is_some()).count();
        assert_eq!(hovers, 9, "hover re-sent at 10 Hz during the hold");
        assert!(w.poll(1_201 * MS).is_none());
        assert_eq!(w.phase(), Phase::Released);
        assert!(
            (1_202..5_000).all(|t| w.poll(t * MS).is_none()),
            "silent after the hold"
        );
        let c = w.counts();
        assert_eq!(
            (c.hovers, c.stale, c.releases, c.hover_setpoints),
            (1, 1, 1, 10)
        );
        // The run comes back: forwarding resumes.
        assert!(w.accept(&cmd(1, 2, 0.5), 6_000 * MS, false));
        assert_eq!(w.poll(6_000 * MS).unwrap().kind, SendKind::New);
    }

    #[test]
    fn another_run_hovers_while_the_followed_one_is_alive() {
        let mut w = wd();
        w.accept(&cmd(1, 5, 1.0), 0, false);
        w.poll(0);
        assert!(!w.accept(&cmd(2, 1, 4.0), 10 * MS, false));
        assert_eq!(w.counts().foreign, 1);
        let h = w.poll(10 * MS).unwrap();
        assert_eq!(h.kind, SendKind::Hover);
        assert!(matches!(
            w.phase(),
            Phase::Hovering {
                cause: HoverCause::OtherRun,
                ..
            }
        ));
        // Once the followed run is stale the new run is taken up at its first command.
        assert!(w.accept(&cmd(2, 2, 4.0), 300 * MS, false));
        assert_eq!(w.epoch(), Some(2));
        let s = w.poll(300 * MS).unwrap();
        assert_eq!((s.kind, s.velocity.vx_mps), (SendKind::New, 4.0));
    }

    #[test]
    fn a_gone_writer_hands_over_to_the_new_run_at_once() {
        let mut w = wd();
        w.accept(&cmd(1, 5, 1.0), 0, false);
        w.poll(0);
        assert!(w.accept(&cmd(2, 1, 3.0), 10 * MS, true));
        assert_eq!(w.poll(10 * MS).unwrap().velocity.vx_mps, 3.0);
        assert_eq!(w.counts().foreign, 0);
    }

    #[test]
    fn stopped_hovers_at_once_and_the_next_run_follows_without_waiting() {
        let mut w = wd();
        w.accept(&cmd(1, 5, 1.0), 0, false);
        w.poll(0);
        let mut last = CommandSample::hover(6, 0, [0, 0], 0).with_epoch(1);
        last.reason = Reason::STOPPED.0;
        assert!(w.accept(&last, 16 * MS, false));
        assert_eq!(w.poll(16 * MS).unwrap().kind, SendKind::Hover);
        assert!(matches!(
            w.phase(),
            Phase::Hovering {
                cause: HoverCause::Stopped,
                ..
            }
        ));
        assert!(
            w.accept(&cmd(3, 1, 2.0), 50 * MS, false),
            "the stopped run gives way"
        );
        assert_eq!(w.poll(50 * MS).unwrap().velocity.vx_mps, 2.0);
        // Without a new run: silent after the hold.
        let mut w = wd();
        w.accept(&last, 0, false);
        assert!(w.poll(0).is_some());
        assert!(w.poll(1_000 * MS).is_none());
        assert_eq!(w.phase(), Phase::Released);
    }
}
