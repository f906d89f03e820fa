//! The ahead task: both rings' reach along the flight line, watched over the
//! metres flown (`tunnel_tasks::ahead`). A wall across the passage within the
//! braking distance at the speed sent stops the UAV: Hover (`WALL_AHEAD`),
//! or, while the frame steers into a chosen side branch, no forward speed at
//! once with the yaw and the centring going on (Degraded), so the nose can
//! turn to the branch that leaves the wall's side. So too, with no yaw,
//! past a junction while circle C's centre lies outside the rings' corridor (`half_width_m`
//! either side of the heading): the wall may stand beside the passage — a
//! chamber's far wall by its exit, seen by a UAV 1 m off the exit's axis —
//! and a Hover, which commands no centring, would hold the UAV there for
//! good; centred, the rings see down the passage, or see the wall again and
//! Hover. Not at an end cap of a plain tunnel: there the cap's points in the
//! section make C flicker, and centring on it wanders. Likewise a circle C too
//! narrow for the UAV while it turns ([`crate::health::HealthConfig::narrow`]:
//! at a fork's septum the section across the branch's heading is narrow until
//! the nose has turned to it). For `[junction]
//! after_junction_m` after a junction the speed is also held to the one the
//! rings can stop from (a pocket or a branch may be a dead end), whatever
//! `[ahead] sight_limited`.

use super::{Build, FrameTask, Step};
use crate::frame_error::FrameError;
use crate::health::HealthConfig;
use tunnel_tasks::ahead::WallAhead;

/// Stabilized points → the free distance ahead and the stop, in frames with a
/// new scan.
pub struct AheadTask {
    wall: WallAhead,
    health: HealthConfig,
}

impl FrameTask for AheadTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        Ok(Self {
            wall: WallAhead::new(b.config.ahead),
            health: b.config.health,
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        let d = &mut *step.data;
        let seen = self.wall.step(
            d.cloud.top(),
            d.cloud.bottom(),
            d.estimate.attitude.gyro_yaw_rad,
            d.scan_travelled_m,
            d.sent_vx_mps,
        );
        d.estimate.free_ahead_m = seen.free_m;
        d.estimate.wall_ahead = seen.stop;
        // NaN (no circle) compares false: no passage claimed beside the wall.
        let centre_y_m = d.estimate.circle.map_or(f32::NAN, |c| c.center_m[0]);
        d.estimate.wall_beside_passage = seen.stop
            && d.estimate.after_junction
            && !d.estimate.turning_into_branch
            && self.wall.beside_corridor(centre_y_m);
        let rc_m = d.estimate.circle.map_or(f32::NAN, |c| c.radius_m);
        let narrow_turn = d.estimate.turning_into_branch && self.health.narrow(rc_m);
        let limit = &mut d.estimate.speed_limit_mps;
        *limit = if seen.stop || narrow_turn {
            0.0
        } else {
            limit.min(seen.sight_speed_mps)
        };
        if d.estimate.after_junction {
            // A passage just entered may end within the rings' reach: no
            // faster than they can stop from.
            *limit = limit.min(seen.stoppable_mps);
        }
    }
}
