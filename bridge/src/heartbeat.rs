//! The autopilot's heartbeat, watched: lost when none arrived for the timeout.
//!
//! ```
//! use tunnel_bridge::heartbeat::{HeartbeatMonitor, LinkHealth};
//! let mut hb = HeartbeatMonitor::new(1_500_000_000);
//! assert_eq!(hb.check(0), LinkHealth::NeverSeen);
//! hb.beat(1_000);
//! assert_eq!(hb.check(1_000_000_000), LinkHealth::Alive);
//! assert_eq!(hb.check(2_000_000_000), LinkHealth::Lost);
//! assert_eq!(hb.losses(), 1);
//! ```

/// The state of the autopilot link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum LinkHealth {
    /// No heartbeat has arrived yet.
    NeverSeen,
    /// The newest heartbeat is within the timeout.
    Alive,
    /// The newest heartbeat is older than the timeout.
    Lost,
}

impl LinkHealth {
    /// The code the executive reads ([`tunnel_ipc::FcLinkSample::link`]).
    pub fn code(self) -> tunnel_ipc::FcLink {
        match self {
            Self::NeverSeen => tunnel_ipc::FcLink::NeverSeen,
            Self::Alive => tunnel_ipc::FcLink::Alive,
            Self::Lost => tunnel_ipc::FcLink::Lost,
        }
    }
}

/// Tracks the newest heartbeat and counts losses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HeartbeatMonitor {
    timeout_ns: u64,
    last_ns: Option<u64>,
    lost: bool,
    losses: u64,
}

impl HeartbeatMonitor {
    /// A monitor that declares the link lost after `timeout_ns` without a heartbeat.
    pub const fn new(timeout_ns: u64) -> Self {
        Self {
            timeout_ns,
            last_ns: None,
            lost: false,
            losses: 0,
        }
    }

    /// A heartbeat arrived at `now_ns`.
    pub fn beat(&mut self, now_ns: u64) {
        self.last_ns = Some(now_ns);
        self.lost = false;
    }

    /// The link's health at `now_ns`; a change to Lost is counted once.
    pub fn check(&mut self, now_ns: u64) -> LinkHealth {
        match self.last_ns {
            None => LinkHealth::NeverSeen,
            Some(t) if now_ns.saturating_sub(t) > self.timeout_ns => {
                if !self.lost {
                    self.lost = true;
                    self.losses += 1;
                }
                LinkHealth::Lost
            }
            Some(_) => LinkHealth::Alive,
        }
    }

    /// Times the link was lost.
    pub fn losses(&self) -> u64 {
        self.losses
    }

    /// Time since the newest heartbeat at `now_ns` (`None`: none yet).
    pub fn age_ns(&self, now_ns: u64) -> Option<u64> {
        self.last_ns.map(|t| now_ns.saturating_sub(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loss_is_counted_once_and_a_beat_restores_the_link() {
        let mut hb = HeartbeatMonitor::new(1_500);
        hb.beat(0);
        assert_eq!(hb.check(1_500), LinkHealth::Alive);
        assert_eq!(hb.check(1_501), LinkHealth::Lost);
        assert_eq!(hb.check(9_000), LinkHealth::Lost);
        assert_eq!(hb.losses(), 1);
        hb.beat(9_001);
        assert_eq!(hb.check(9_002), LinkHealth::Alive);
        assert_eq!(hb.check(20_000), LinkHealth::Lost);
        assert_eq!(hb.losses(), 2);
    }
}
