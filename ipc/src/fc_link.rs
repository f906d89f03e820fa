//! `FcLinkSample`: the flight-controller link as the bridge sees it, a health input of
//! the executive.
//!
//! The bridge publishes one at every change of the autopilot's heartbeat and at least
//! every [`FC_LINK_PERIOD_NS`]. The executive hovers (reason `FC_LINK_LOST`) while the
//! newest sample says the link is lost; a link never seen is not a loss (nothing has
//! flown yet), and a code the executive does not know counts as lost: the bytes come from
//! another process.
//!
//! ```
//! use tunnel_ipc::{FcLink, FcLinkSample, Zeroed};
//! let mut s = FcLinkSample::zeroed();
//! s.link = FcLink::Lost as u8;
//! assert!(s.lost());
//! s.link = 7; // not a code of this version
//! assert!(s.lost());
//! s.link = FcLink::Alive as u8;
//! assert!(!s.lost());
//! ```

use iceoryx2::prelude::*;

/// Longest interval between two samples of a running bridge, ns.
pub const FC_LINK_PERIOD_NS: u64 = 100_000_000;

/// The autopilot link's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum FcLink {
    /// No heartbeat yet.
    NeverSeen = 0,
    /// Heartbeats arrive within the timeout.
    Alive = 1,
    /// The heartbeat stopped for longer than the timeout.
    Lost = 2,
}

/// One report of the flight-controller link.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("tunnel::FcLinkSample/v1")]
pub struct FcLinkSample {
    /// Sequence number, +1 per sample.
    pub seq: u64,
    /// When the state was judged, CLOCK_MONOTONIC ns.
    pub stamp_ns: u64,
    /// Time since the autopilot's last heartbeat, ns (`u64::MAX`: none yet).
    pub heartbeat_age_ns: u64,
    /// Times the link was lost so far.
    pub losses: u64,
    /// An [`FcLink`] code.
    pub link: u8,
    /// Reserved, zero.
    pub _pad: [u8; 7],
}

impl FcLinkSample {
    /// True when the link is lost, or the code is none this version knows.
    pub fn lost(&self) -> bool {
        self.link != FcLink::NeverSeen as u8 && self.link != FcLink::Alive as u8
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Zeroed;

    #[test]
    fn every_code_but_never_seen_and_alive_is_lost() {
        let mut s = FcLinkSample::zeroed();
        for code in 0..=u8::MAX {
            s.link = code;
            assert_eq!(s.lost(), code >= 2, "code {code}");
        }
    }
}
