//! Just past a junction: within `after_junction_m` flown since one was last
//! in view, of a junction seen in at least [`MIN_JUNCTION_SCANS`] scans (one
//! scan's opening is no passage). The passage there may end within the
//! rings' reach, so the executive flies it no faster than they can stop from.
//!
//! ```
//! use tunnel_tasks::junction::AfterJunction;
//! let mut a = AfterJunction::default();
//! let seen: Vec<bool> = (0..3).map(|_| a.step(true, 0.1, 20.0)).collect();
//! assert_eq!(seen, [false, false, true]); // the third scan of a junction
//! assert!(a.step(false, 19.0, 20.0)); // 19 m past it
//! assert!(!a.step(false, 2.0, 20.0)); // 21 m past it
//! ```

use crate::distance::flown;

/// Scans a junction must be in view before the passage after it counts as
/// one that may end.
pub const MIN_JUNCTION_SCANS: u32 = 3;

/// Distance since the last junction and the scans that saw it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AfterJunction {
    since_m: Option<f32>,
    scans: u32,
}

impl AfterJunction {
    /// One scan: whether a junction is in view, the distance flown since the
    /// previous scan (negative or non-finite: 0) and `after_junction_m`;
    /// whether the UAV is at or just past a junction.
    pub fn step(&mut self, junction: bool, travelled_m: f32, after_junction_m: f32) -> bool {
        self.since_m = if junction {
            Some(0.0)
        } else {
            self.since_m.map(|s| s + flown(travelled_m))
        };
        let near = self.since_m.is_some_and(|s| s < after_junction_m);
        self.scans = if near {
            self.scans.saturating_add(u32::from(junction))
        } else {
            0
        };
        near && self.scans >= MIN_JUNCTION_SCANS
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flicker_is_no_junction_and_the_count_starts_again_away_from_one() {
        let mut a = AfterJunction::default();
        assert!(!a.step(false, 1.0, 20.0), "none yet");
        // Two scans of an opening, then 25 m away: forgotten.
        assert!(!a.step(true, 0.1, 20.0) && !a.step(true, 0.1, 20.0));
        assert!(!a.step(false, 25.0, 20.0));
        assert!(!a.step(true, 0.1, 20.0), "the count started again");
        // Scans of a junction with gaps between them add up while near.
        assert!(!a.step(false, 1.0, 20.0));
        assert!(!a.step(true, 0.1, 20.0));
        assert!(a.step(true, 0.1, 20.0));
        // Bad distances fly nothing; 0 m turns it off.
        assert!(a.step(false, f32::NAN, 20.0) && a.step(false, -5.0, 20.0));
        assert!(!a.step(true, 0.1, 0.0));
    }
}
