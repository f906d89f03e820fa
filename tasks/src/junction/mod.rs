//! Junctions: a second passage opening beside the UAV, seen in the rings. In a
//! tunnel every ring point lies on the wall, within about one tunnel radius of
//! the tunnel's middle across the heading (halfway between the walls abeam);
//! where a gallery, a crossing or a chamber opens on
//! one side, the beams on that side reach into it, far beyond the wall. A side
//! is *open* when at least `opening_points` points lie more than
//! `opening_ratio` tunnel radii to that side, ahead or abreast (within 110° of
//! ahead: what lies behind is where the UAV came from); the opening's bearing
//! is the mean horizontal direction of those points (0 ahead, positive to the
//! left).
//!
//! The branch to take (`straight`, `left`, `right`) comes from a higher level
//! (configuration). Going straight holds the heading of travel through the
//! junction. Taking a side branch turns it to the branch's opening once the UAV
//! is abreast of it ([`Abreast`], [`crate::forward::ForwardGuard::turn_to`]); while the junction is
//! in view the branch's heading is refined by a fit of the section along it,
//! else by the opening nearest it ([`fitted_branch`], [`follow_branch`]), and the UAV steers on that heading, not on the scans'
//! ψd (which a junction makes ambiguous). Another turn is armed only after
//! `rearm_m` flown, so the passage just left, now beside the UAV, is not taken
//! for a new opening. While a junction is in view the UAV flies no faster
//! than `junction_speed_mps`.
//!
//! ```
//! use tunnel_tasks::junction::{openings, JunctionConfig};
//! // A 2 m tunnel with a gallery opening 10 m to the left, about 83° from ahead.
//! let mut points = vec![[0.5f32, -2.0, 0.0]; 40];
//! points.extend((0..12).map(|k| [1.7, 10.0 + k as f32, 1.9]));
//! let v = openings(&points, 2.0, &JunctionConfig::default());
//! assert!(v.right.is_none());
//! let left = v.left.unwrap();
//! assert!((left.bearing_rad - 1.45).abs() < 0.02 && left.points == 12);
//! ```

mod after;
mod entry;
mod follow;

pub use after::{AfterJunction, MIN_JUNCTION_SCANS};
pub use entry::{EntryHeading, MAX_FROM_ENTRY_RAD};
pub use follow::{MIN_FROM_ENTRY_FIT_RAD, SAME_BRANCH_RAD, fitted_branch, follow_branch};

use crate::distance::flown;
use crate::key_error::{KeyError, within};

/// Which way to go at a junction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Branch {
    /// Keep the heading of travel (the default).
    #[default]
    Straight,
    /// Take the passage opening on the left.
    Left,
    /// Take the passage opening on the right.
    Right,
}

/// Opening points may lie this far behind abreast, per metre aside
/// (tan 20°): an opening is ahead of the UAV or abreast, within 110° of ahead.
const BEHIND_SLOPE: f32 = 0.364;

/// Settings of junction handling (`[junction]`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JunctionConfig {
    /// The branch to take.
    pub branch: Branch,
    /// A side is open beyond this many tunnel radii across the heading.
    pub opening_ratio: f32,
    /// Points needed beyond it.
    pub opening_points: u32,
    /// Top speed while a junction is in view, m/s.
    pub junction_speed_mps: f32,
    /// Distance flown after a branch turn before another is armed, m.
    pub rearm_m: f32,
    /// A side branch is turned into once its opening's bearing has not grown
    /// over this distance flown (the UAV is abreast of it), m.
    pub settle_m: f32,
    /// Distance flown after a junction was last in view during which the
    /// forward speed stays one the rings can stop from (a passage just
    /// entered may end in a wall within their reach: a dead-end pocket), m;
    /// 0: none.
    pub after_junction_m: f32,
}

impl Default for JunctionConfig {
    fn default() -> Self {
        Self {
            branch: Branch::Straight,
            opening_ratio: 1.8,
            opening_points: 8,
            junction_speed_mps: 1.0,
            rearm_m: 10.0,
            settle_m: 0.5,
            after_junction_m: 20.0,
        }
    }
}

impl JunctionConfig {
    /// Checks the ranges: `opening_ratio` within [1.2, 10], `opening_points`
    /// within [1, 1000], `junction_speed_mps` within [0.2, 10] m/s, `rearm_m`
    /// within [1, 100] m, `settle_m` within [0.05, 10] m, `after_junction_m`
    /// within [0, 200] m.
    pub fn validate(&self) -> Result<(), KeyError> {
        let err = |key, why| Err(KeyError::new("junction", key, why));
        if !within(self.opening_ratio, 1.2, 10.0) {
            return err("opening_ratio", "must be within [1.2, 10]");
        }
        if !(1..=1000).contains(&self.opening_points) {
            return err("opening_points", "must be within [1, 1000]");
        }
        if !within(self.junction_speed_mps, 0.2, 10.0) {
            return err("junction_speed_mps", "must be within [0.2, 10] m/s");
        }
        if !within(self.rearm_m, 1.0, 100.0) {
            return err("rearm_m", "must be within [1, 100] m");
        }
        if !within(self.settle_m, 0.05, 10.0) {
            return err("settle_m", "must be within [0.05, 10] m");
        }
        if !within(self.after_junction_m, 0.0, 200.0) {
            return err("after_junction_m", "must be within [0, 200] m");
        }
        Ok(())
    }
}

/// A passage opening on one side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Opening {
    /// Mean horizontal direction of its points from the heading, rad (left +).
    pub bearing_rad: f32,
    /// Points beyond the opening distance.
    pub points: u32,
}

/// The openings one scan shows.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JunctionView {
    /// Opening on the left (+y).
    pub left: Option<Opening>,
    /// Opening on the right (−y).
    pub right: Option<Opening>,
}

impl JunctionView {
    /// A second passage is in view.
    pub fn junction(&self) -> bool {
        self.left.is_some() || self.right.is_some()
    }

    /// The opening of `branch`'s side (none for straight).
    pub fn of(&self, branch: Branch) -> Option<Opening> {
        match branch {
            Branch::Straight => None,
            Branch::Left => self.left,
            Branch::Right => self.right,
        }
    }
}

/// The openings among stabilized `points` (x along the heading, y left, m)
/// in a tunnel of radius `radius_m` (the scan's own wall distance); none when
/// the radius is not finite and positive.
pub fn openings(points: &[[f32; 3]], radius_m: f32, config: &JunctionConfig) -> JunctionView {
    if !(radius_m.is_finite() && radius_m > 0.0) {
        return JunctionView::default();
    }
    let beyond_m = config.opening_ratio * radius_m;
    let centre_m = lateral_centre_m(points);
    // Ahead of the UAV or abreast, not behind: behind is where it came from.
    let ahead = |p: &[f32; 3]| p[0] >= -BEHIND_SLOPE * p[1].abs();
    let side = |sign: f32| {
        let (n, sx, sy) = points
            .iter()
            .filter(|p| sign * (p[1] - centre_m) > beyond_m && p[0].is_finite() && ahead(p))
            .fold((0u32, 0.0f32, 0.0f32), |(n, sx, sy), p| {
                let r = p[0].hypot(p[1]);
                (n + 1, sx + p[0] / r, sy + p[1] / r)
            });
        (n >= config.opening_points).then(|| Opening {
            bearing_rad: sy.atan2(sx),
            points: n,
        })
    };
    JunctionView {
        left: side(1.0),
        right: side(-1.0),
    }
}

/// An opening this far from ahead is abreast of the UAV: turn now, rad (80°).
pub const ABREAST_RAD: f32 = 80.0 * std::f32::consts::PI / 180.0;

/// Growth of the bearing that counts as still growing, rad.
const GROWING_RAD: f32 = 0.02;

/// Waits until the UAV is abreast of an opening: its bearing at [`ABREAST_RAD`],
/// or no longer growing over `settle_m` flown (a branch at 30° stays at 30°).
/// Turning at the first sight of an opening would cut the corner before it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Abreast {
    peak_rad: f32,
    since_peak_m: f32,
}

impl Abreast {
    /// One scan with the opening's bearing and the distance flown since the
    /// previous scan, m: whether the UAV is abreast of it now.
    pub fn step(&mut self, bearing_rad: f32, travelled_m: f32, settle_m: f32) -> bool {
        let b = bearing_rad.abs();
        if b > self.peak_rad + GROWING_RAD {
            self.peak_rad = b;
            self.since_peak_m = 0.0;
        } else {
            self.since_peak_m += flown(travelled_m);
        }
        b >= ABREAST_RAD || self.since_peak_m >= settle_m
    }

    /// No opening in view: start again.
    pub fn reset(&mut self) {
        *self = Self::default();
    }
}

/// Points this near abreast (|x|, m) show the walls beside the UAV.
const ABEAM_M: f32 = 0.5;

/// The tunnel's middle across the heading, m (y, left +): halfway between the
/// nearest walls abeam on either side, so a UAV off the middle does not take
/// the far wall for an opening; 0 without a wall abeam on both sides.
fn lateral_centre_m(points: &[[f32; 3]]) -> f32 {
    let abeam = || points.iter().filter(|p| p[0].abs() < ABEAM_M);
    let left = abeam()
        .map(|p| p[1])
        .filter(|y| *y > 0.0)
        .fold(f32::INFINITY, f32::min);
    let right = abeam()
        .map(|p| p[1])
        .filter(|y| *y < 0.0)
        .fold(f32::NEG_INFINITY, f32::max);
    if left.is_finite() && right.is_finite() {
        0.5 * (left + right)
    } else {
        0.0
    }
}

/// Arms branch turns: one per junction, the next after `rearm_m` flown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BranchArm {
    rearm_m: f32,
    since_turn_m: Option<f32>,
}

impl BranchArm {
    /// Armed.
    pub fn new(config: &JunctionConfig) -> Self {
        Self {
            rearm_m: config.rearm_m,
            since_turn_m: None,
        }
    }

    /// Counts `travelled_m` flown; whether a turn may be taken now.
    pub fn armed(&mut self, travelled_m: f32) -> bool {
        if let Some(s) = self.since_turn_m.as_mut() {
            *s += flown(travelled_m);
            if *s >= self.rearm_m {
                self.since_turn_m = None;
            }
        }
        self.since_turn_m.is_none()
    }

    /// A turn was taken: disarmed for `rearm_m`.
    pub fn turned(&mut self) {
        self.since_turn_m = Some(0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ring of a 2 m tunnel: points on the wall, none beyond 1.2 radii.
    fn tunnel_ring() -> Vec<[f32; 3]> {
        (0..360)
            .map(|k| {
                let b = (k as f32).to_radians();
                let (y, z) = (2.0 * b.sin(), 2.0 * b.cos());
                [0.7 * z.abs(), y, z]
            })
            .collect()
    }

    #[test]
    fn a_plain_tunnel_has_no_opening() {
        let v = openings(&tunnel_ring(), 2.0, &JunctionConfig::default());
        assert!(!v.junction());
    }

    #[test]
    fn a_gallery_on_the_right_at_45_degrees_is_found_with_its_bearing() {
        let mut p = tunnel_ring();
        // Far points along a gallery leaving 45° to the right.
        p.extend((0..20).map(|k| {
            let d = 5.0 + k as f32;
            [d * 0.707, -d * 0.707, 1.5]
        }));
        let v = openings(&p, 2.0, &JunctionConfig::default());
        let right = v.of(Branch::Right).unwrap();
        assert!((right.bearing_rad + std::f32::consts::FRAC_PI_4).abs() < 0.01);
        assert!(v.left.is_none() && v.of(Branch::Straight).is_none());
    }

    #[test]
    fn far_off_the_middle_the_far_wall_is_no_opening() {
        // 1.4 m left of the axis of a 2 m tunnel: the right wall is 3.4 m away.
        let p: Vec<_> = tunnel_ring()
            .iter()
            .map(|p| [p[0], p[1] - 1.4, p[2]])
            .collect();
        assert!((lateral_centre_m(&p) + 1.4).abs() < 0.05);
        assert!(!openings(&p, 1.8, &JunctionConfig::default()).junction());
    }

    #[test]
    fn the_passage_behind_is_no_opening() {
        let mut p = tunnel_ring();
        // Far points 150° to the left: the tunnel the UAV came from, after a turn.
        p.extend((0..20).map(|k| {
            let d = 5.0 + k as f32;
            [-d * 0.866, d * 0.5, 1.0]
        }));
        assert!(!openings(&p, 2.0, &JunctionConfig::default()).junction());
    }

    #[test]
    fn too_few_far_points_or_no_radius_is_no_opening() {
        let mut p = tunnel_ring();
        p.extend([[1.0, 9.0, 1.0]; 7]);
        let c = JunctionConfig::default();
        assert!(!openings(&p, 2.0, &c).junction());
        p.push([1.0, 9.0, 1.0]);
        assert!(openings(&p, 2.0, &c).junction());
        for r in [f32::NAN, 0.0, -1.0] {
            assert!(!openings(&p, r, &c).junction());
        }
    }

    #[test]
    fn a_gallery_is_turned_into_abreast_and_a_fork_once_its_bearing_settles() {
        // A 90° gallery: the bearing grows as the UAV nears the mouth.
        let mut a = Abreast::default();
        let turned_at = (0..40)
            .position(|k| a.step((30.0 + 2.0 * k as f32).to_radians(), 0.05, 0.5))
            .unwrap();
        assert_eq!(turned_at, 26, "past 80°");
        // A fork at 30°: the bearing stays; after 0.5 m flown.
        let mut a = Abreast::default();
        let turned_at = (0..40).position(|_| a.step(-0.52, 0.05, 0.5)).unwrap();
        assert_eq!(turned_at, 10);
        a.reset();
        assert!(!a.step(0.3, 0.05, 0.5));
    }

    #[test]
    fn a_turn_disarms_until_rearm_m_flown() {
        let c = JunctionConfig::default();
        let mut arm = BranchArm::new(&c);
        assert!(arm.armed(0.1));
        arm.turned();
        let mut flown = 0.0;
        while !arm.armed(0.5) {
            flown += 0.5;
            assert!(flown < 20.0);
        }
        assert!((flown + 0.5 - c.rearm_m).abs() < 1e-4, "{flown}");
        arm.turned();
        assert!(!arm.armed(f32::NAN) && !arm.armed(-5.0));
    }

    #[test]
    fn bounds_are_checked_by_key() {
        let bad = [
            JunctionConfig {
                opening_ratio: 1.0,
                ..Default::default()
            },
            JunctionConfig {
                opening_points: 0,
                ..Default::default()
            },
            JunctionConfig {
                junction_speed_mps: 0.0,
                ..Default::default()
            },
            JunctionConfig {
                rearm_m: f32::NAN,
                ..Default::default()
            },
            JunctionConfig {
                settle_m: 0.0,
                ..Default::default()
            },
        ];
        let keys: Vec<_> = bad.iter().map(|c| c.validate().unwrap_err().key).collect();
        assert_eq!(
            keys,
            [
                "opening_ratio",
                "opening_points",
                "junction_speed_mps",
                "rearm_m",
                "settle_m"
            ]
        );
    }
}
