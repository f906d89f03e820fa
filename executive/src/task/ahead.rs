//! The ahead task: both rings' reach along the flight line, watched over the
//! metres flown (`tunnel_tasks::ahead`); a wall across the passage within the
//! braking distance at the speed sent makes the frame hover (`WALL_AHEAD`).

use super::{Build, FrameTask, Step};
use crate::frame_error::FrameError;
use tunnel_tasks::ahead::WallAhead;

/// Stabilized points → the free distance ahead and the stop, in frames with a
/// new scan.
pub struct AheadTask {
    wall: WallAhead,
}

impl FrameTask for AheadTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        Ok(Self {
            wall: WallAhead::new(b.config.ahead),
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        let d = &mut *step.data;
        let seen = self.wall.step(
            d.cloud.top(),
            d.cloud.bottom(),
            d.scan_travelled_m,
            d.sent_vx_mps,
        );
        d.estimate.free_ahead_m = seen.free_m;
        d.estimate.wall_ahead = seen.stop;
        d.estimate.sight_speed_mps = seen.sight_speed_mps;
    }
}
