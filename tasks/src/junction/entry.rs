//! The heading a junction was entered on: however the scans, the branch
//! refinements and a junction coming in and out of view move the heading of
//! travel, it stays within [`MAX_FROM_ENTRY_RAD`] of that one until the
//! junction is well behind, so a junction never turns the UAV back.
//!
//! ```
//! use tunnel_tasks::junction::{EntryHeading, MAX_FROM_ENTRY_RAD};
//! let mut e = EntryHeading::default();
//! e.step(true, Some(0.0)); // a junction comes into view, heading 0
//! assert_eq!(e.clamp(1.5), None); // a right-angle branch is within the bound
//! assert_eq!(e.clamp(-3.0), Some(-MAX_FROM_ENTRY_RAD)); // back the way it came: not
//! ```

use crate::angle::wrap_pi;

/// Farthest the heading of travel may turn from the one a junction was
/// entered on, until `after_junction_m` past it, rad (100°): a side branch is
/// a right angle at most, and no sequence of refinements, re-entries and
/// accepted scans at one junction turns the UAV back the way it came.
pub const MAX_FROM_ENTRY_RAD: f32 = 1.745;

/// The heading a junction was entered on, kept while a junction is in view
/// and for `after_junction_m` after (see [`MAX_FROM_ENTRY_RAD`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EntryHeading {
    entry_rad: Option<f32>,
}

impl EntryHeading {
    /// Notes the heading of travel `forward_rad` while `near` (a junction in
    /// view or just passed): the first one after a time away from junctions
    /// is kept; away from them it is forgotten.
    pub fn step(&mut self, near: bool, forward_rad: Option<f32>) {
        if !near {
            self.entry_rad = None;
        } else if self.entry_rad.is_none() {
            self.entry_rad = forward_rad.filter(|f| f.is_finite());
        }
    }

    /// The heading the junction near was entered on (None away from one).
    pub fn entry_rad(&self) -> Option<f32> {
        self.entry_rad
    }

    /// `heading_rad` turned back to within [`MAX_FROM_ENTRY_RAD`] of the entry
    /// heading, or `None` when it already is (or no junction was entered).
    pub fn clamp(&self, heading_rad: f32) -> Option<f32> {
        let entry = self.entry_rad?;
        let off = wrap_pi(heading_rad - entry);
        (off.abs() > MAX_FROM_ENTRY_RAD)
            .then(|| wrap_pi(entry + off.clamp(-MAX_FROM_ENTRY_RAD, MAX_FROM_ENTRY_RAD)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_junction_never_turns_the_heading_more_than_100_degrees_from_its_entry() {
        let mut e = EntryHeading::default();
        assert_eq!(e.clamp(3.0), None, "no junction entered");
        e.step(true, Some(0.2));
        // Later headings do not move the entry while near the junction.
        e.step(true, Some(-1.0));
        assert_eq!(e.clamp(0.2 + 1.7), None, "a right-angle branch and more");
        let back = e.clamp(0.2 - 2.5).unwrap();
        assert!((back - (0.2 - MAX_FROM_ENTRY_RAD)).abs() < 1e-6, "{back}");
        // Across ±π: the entry near π, a heading just past −π is near it.
        let mut w = EntryHeading::default();
        w.step(true, Some(3.0));
        assert_eq!(w.clamp(-3.0), None);
        let b = w.clamp(0.5).unwrap();
        assert!((wrap_pi(b - 3.0) + MAX_FROM_ENTRY_RAD).abs() < 1e-5, "{b}");
        // Away from junctions it is forgotten, and the next one starts anew.
        w.step(false, Some(0.5));
        assert_eq!(w.clamp(0.5 + 3.0), None);
        w.step(true, Some(0.5));
        assert!(w.clamp(0.5 + 3.0).is_some());
        w.step(false, None);
        w.step(true, Some(f32::NAN));
        assert_eq!(w.clamp(1.0), None, "no finite entry: none kept");
    }
}
