//! `BranchSample`: the branch a mission planner chooses for the junctions
//! ahead, an input of the executive (`branch` service).
//!
//! The newest sample holds until another replaces it; a run that has seen
//! none takes `[junction] branch` from its configuration. The bytes come
//! from another process: a code this version does not know is refused (the
//! branch in force stays, and the refusal is counted).
//!
//! ```
//! use tunnel_ipc::{BranchCode, BranchSample, Zeroed};
//! let mut s = BranchSample::zeroed();
//! s.branch = BranchCode::Left as u8;
//! assert_eq!(s.code(), Some(BranchCode::Left));
//! s.branch = 9; // not a code of this version
//! assert_eq!(s.code(), None);
//! ```

use iceoryx2::prelude::*;

/// Which way to go at the junctions ahead, as a byte on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum BranchCode {
    /// Keep the heading of travel.
    Straight = 0,
    /// Take the passage opening on the left.
    Left = 1,
    /// Take the passage opening on the right.
    Right = 2,
}

/// One branch command.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("tunnel::BranchSample/v1")]
pub struct BranchSample {
    /// Sequence number, +1 per sample.
    pub seq: u64,
    /// When the branch was chosen, CLOCK_MONOTONIC ns.
    pub stamp_ns: u64,
    /// A [`BranchCode`].
    pub branch: u8,
    /// Reserved, zero.
    pub _pad: [u8; 7],
}

impl BranchSample {
    /// The branch, or `None` for a code this version does not know.
    pub fn code(&self) -> Option<BranchCode> {
        match self.branch {
            0 => Some(BranchCode::Straight),
            1 => Some(BranchCode::Left),
            2 => Some(BranchCode::Right),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Zeroed;

    #[test]
    fn only_the_three_codes_are_branches() {
        let mut s = BranchSample::zeroed();
        for code in 0..=u8::MAX {
            s.branch = code;
            assert_eq!(s.code().map(|c| c as u8), (code <= 2).then_some(code));
        }
    }
}
