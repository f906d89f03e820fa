//! The chosen branch's heading, better known as the UAV turns into it. Two
//! measurements refine it while the junction is in view:
//!
//! - a valid fit of the section ([`fitted_branch`]): the axis of the passage
//!   the rings now lie in, when it lies on the branch's side of the heading the
//!   junction was entered on, [`MIN_FROM_ENTRY_FIT_RAD`] to
//!   [`MAX_FROM_ENTRY_RAD`] from it, so that neither the passage the UAV came
//!   from nor a branch on the other side is taken for it;
//! - else the opening nearest the heading the branch was chosen on
//!   ([`follow_branch`]), within [`SAME_BRANCH_RAD`]: where the wall is
//!   missing, which is the branch's direction only from afar. From a fork's
//!   septum the branch opens abreast (about 90°) whatever its own direction
//!   (30°), and with the nose across the branch its own length reads as an
//!   opening beside the UAV.
//!
//! ```
//! use tunnel_tasks::junction::{Branch, fitted_branch};
//! // Entered on heading 0; nose at 1.5 rad, the fit's ψd 1.0 rad: the axis at
//! // 0.5 rad, to the left.
//! let h = fitted_branch(1.5, 1.0, 0.0, Branch::Left).unwrap();
//! assert!((h - 0.5).abs() < 1e-6);
//! // Not the right branch's, nor a fit of the passage the UAV came from.
//! assert!(fitted_branch(1.5, 1.0, 0.0, Branch::Right).is_none());
//! assert!(fitted_branch(1.5, 1.5, 0.0, Branch::Left).is_none());
//! ```

use super::{Branch, JunctionView, MAX_FROM_ENTRY_RAD};
use crate::angle::wrap_pi;

/// How far from the branch's heading an opening may lie and still be that
/// branch, seen from farther on, rad (45°).
pub const SAME_BRANCH_RAD: f32 = std::f32::consts::FRAC_PI_4;

/// Least angle between a side branch's fitted axis and the heading the
/// junction was entered on, rad (20°): the passage the UAV came from lies
/// along that heading, and a fork's branches 30° from it.
pub const MIN_FROM_ENTRY_FIT_RAD: f32 = 20.0 * std::f32::consts::PI / 180.0;

/// The heading (in the gyro's yaw frame) of the opening nearest the branch
/// heading `target_rad`, within [`SAME_BRANCH_RAD`] of it, with the UAV's
/// heading `gyro_yaw_rad`: the same branch, its direction better known from
/// where the UAV is now (none when no opening is that branch).
pub fn follow_branch(view: &JunctionView, gyro_yaw_rad: f32, target_rad: f32) -> Option<f32> {
    [view.left, view.right]
        .into_iter()
        .flatten()
        .map(|o| wrap_pi(gyro_yaw_rad + o.bearing_rad))
        .map(|h| (h, wrap_pi(h - target_rad).abs()))
        .filter(|(_, off)| *off <= SAME_BRANCH_RAD)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(h, _)| h)
}

/// The axis heading (gyro yaw − ψd, in the gyro's yaw frame) of a valid fit's
/// ψd `psi_fit_rad`, with the UAV's heading `gyro_yaw_rad`, when it is the
/// side branch `branch`'s: on its side of the entry heading `entry_rad`, from
/// [`MIN_FROM_ENTRY_FIT_RAD`] to [`MAX_FROM_ENTRY_RAD`] from it (none
/// otherwise, for [`Branch::Straight`], or when an angle is not finite).
pub fn fitted_branch(
    gyro_yaw_rad: f32,
    psi_fit_rad: f32,
    entry_rad: f32,
    branch: Branch,
) -> Option<f32> {
    let side = match branch {
        Branch::Left => 1.0,
        Branch::Right => -1.0,
        Branch::Straight => return None,
    };
    let axis_rad = wrap_pi(gyro_yaw_rad - psi_fit_rad);
    let off = side * wrap_pi(axis_rad - entry_rad);
    (MIN_FROM_ENTRY_FIT_RAD..=MAX_FROM_ENTRY_RAD)
        .contains(&off)
        .then_some(axis_rad)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::junction::Opening;

    #[test]
    fn the_branch_is_followed_by_the_opening_nearest_its_heading() {
        let o = |b: f32| {
            Some(Opening {
                bearing_rad: b,
                points: 10,
            })
        };
        // Nose at 0.5 rad; openings 1.0 rad left and 1.2 rad right of it.
        let v = JunctionView {
            left: o(1.0),
            right: o(-1.2),
        };
        let h = follow_branch(&v, 0.5, 1.3).unwrap();
        assert!((h - 1.5).abs() < 1e-6, "{h}");
        assert!((follow_branch(&v, 0.5, -0.9).unwrap() + 0.7).abs() < 1e-6);
        // Nothing within 45° of straight behind.
        assert!(follow_branch(&v, 0.5, 3.0).is_none());
        assert!(follow_branch(&JunctionView::default(), 0.0, 0.0).is_none());
    }

    #[test]
    fn only_a_fit_beside_the_way_in_on_the_branch_s_side_is_the_branch() {
        // A 30° fork entered on 0.2 rad, the nose at 1.2 rad: a fit of the
        // left branch is taken for the left, not for the right or straight.
        let (entry, yaw) = (0.2, 1.2);
        let left = entry + 30f32.to_radians();
        let h = fitted_branch(yaw, yaw - left, entry, Branch::Left).unwrap();
        assert!((h - left).abs() < 1e-6, "{h}");
        assert!(fitted_branch(yaw, yaw - left, entry, Branch::Right).is_none());
        assert!(fitted_branch(yaw, yaw - left, entry, Branch::Straight).is_none());
        // The way in, the right branch, and beyond 100° (turning back).
        assert!(fitted_branch(yaw, yaw - entry, entry, Branch::Left).is_none());
        let right = entry - 30f32.to_radians();
        assert!(fitted_branch(yaw, yaw - right, entry, Branch::Left).is_none());
        assert!(fitted_branch(yaw, yaw - right, entry, Branch::Right).is_some());
        let back = entry + 110f32.to_radians();
        assert!(fitted_branch(yaw, yaw - back, entry, Branch::Left).is_none());
        // Both bounds, across ±π.
        let entry = 3.0;
        let at =
            |deg: f32| fitted_branch(-3.0, -3.0 - (entry + deg.to_radians()), entry, Branch::Left);
        assert!(at(20.1).is_some() && at(19.9).is_none());
        assert!(at(99.9).is_some() && at(100.1).is_none());
        assert!(fitted_branch(0.0, f32::NAN, 0.0, Branch::Left).is_none());
        assert!(fitted_branch(f32::NAN, 0.0, 0.0, Branch::Left).is_none());
    }
}
