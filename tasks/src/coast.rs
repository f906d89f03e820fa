//! Coasting: for at most `coast_m` flown after the last scan with a valid ψd,
//! the frame may steer on the heading of travel instead of hovering, slowed to
//! the junction speed and Degraded. A widening passage, a chamber's mouth or a
//! fork can leave every estimator's ψd invalid a few metres before the
//! openings themselves are seen; coasting carries the UAV to where the
//! junction logic takes over. It never starts before a first valid ψd, and
//! ends after [`MAX_COAST_SCANS`] scans even where nothing is flown (stopped
//! before a wall). Whether the scan itself is sound (both rings whole) is the
//! caller's to judge: a blind LiDAR is no passage to coast through.
//!
//! ```
//! use tunnel_tasks::coast::Coast;
//! let mut c = Coast::default();
//! assert!(!c.step(true, 0.1, 3.0)); // no ψd ever: no heading to coast on
//! assert!(!c.step(false, 0.1, 3.0)); // a valid ψd
//! assert!(c.step(true, 1.0, 3.0) && c.step(true, 2.0, 3.0)); // 3 m on
//! assert!(!c.step(true, 0.1, 3.0)); // 3.1 m: hover
//! ```

use crate::distance::flown;

/// The most scans in a row a coast lasts, whatever is flown (6 s at 40 scans/s).
pub const MAX_COAST_SCANS: u32 = 240;

/// Distance and scans since the last valid ψd.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Coast {
    since: Option<(f32, u32)>,
}

impl Coast {
    /// One scan: whether ψd is missing, the distance flown since the previous
    /// scan (negative or non-finite: 0) and `coast_m`; whether the frame may
    /// coast on the heading of travel.
    pub fn step(&mut self, psi_missing: bool, travelled_m: f32, coast_m: f32) -> bool {
        if !psi_missing {
            self.since = Some((0.0, 0));
            return false;
        }
        let Some((m, scans)) = self.since.as_mut() else {
            return false;
        };
        *m += flown(travelled_m);
        *scans = scans.saturating_add(1);
        *m <= coast_m && *scans <= MAX_COAST_SCANS
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_coast_is_bounded_by_distance_and_by_scans_and_starts_again_on_a_valid_psi() {
        let mut c = Coast::default();
        c.step(false, 0.0, 3.0);
        // Stopped: nothing flown, the scan count ends it.
        let coasting = (0..MAX_COAST_SCANS + 5)
            .filter(|_| c.step(true, 0.0, 3.0))
            .count();
        assert_eq!(coasting as u32, MAX_COAST_SCANS);
        // A valid ψd starts it again; bad distances fly nothing.
        c.step(false, 0.0, 3.0);
        assert!(c.step(true, f32::NAN, 3.0) && c.step(true, -4.0, 3.0));
        assert!(!c.step(true, 3.5, 3.0));
        // 0 m turns coasting off.
        c.step(false, 0.0, 0.0);
        assert!(!c.step(true, 0.1, 0.0));
    }
}
