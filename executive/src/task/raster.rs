//! The raster task: points → the 3×60×80 network image
//! (`tunnel_tasks::raster`), when a CNN is loaded and used; it keeps how
//! many points fell inside the image window (the CNN's envelope). A scan of
//! a tunnel wider than `[envelope] cnn_shrink_above_m` is drawn shrunk to
//! that radius ([`tunnel_tasks::raster::shrink_factor`]).

use super::{Build, FrameTask, Step};
use crate::frame_error::FrameError;
use tunnel_tasks::raster::{raster_scaled, shrink_factor};

/// Points → image, in frames with a new scan.
pub struct RasterTask {
    wanted: bool,
    shrink_above_m: f32,
}

impl FrameTask for RasterTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        Ok(Self {
            wanted: b.cnn_loaded() && b.config.estimator.uses_cnn(),
            shrink_above_m: b.config.envelope.cnn_shrink_above_m,
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        if self.wanted {
            let d = &mut *step.data;
            let a = d.estimate.attitude;
            let scale = shrink_factor(d.estimate.wall_distance_m, self.shrink_above_m);
            let points = d.cloud.points();
            let drawn = raster_scaled(points, scale, a.roll_rad, a.pitch_rad, &mut d.image);
            d.estimate.in_window_points = u32::try_from(drawn).unwrap_or(u32::MAX);
        }
    }
}
