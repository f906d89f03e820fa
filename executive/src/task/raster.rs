//! The raster task: points → the 3×60×80 network image
//! (`tunnel_tasks::raster`), when a CNN is loaded and used; it keeps how
//! many points fell inside the image window (the CNN's envelope).

use super::{Build, FrameTask, Step};
use crate::frame_error::FrameError;
use tunnel_tasks::raster::raster;

/// Points → image, in frames with a new scan.
pub struct RasterTask {
    wanted: bool,
}

impl FrameTask for RasterTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        Ok(Self {
            wanted: b.cnn_loaded() && b.config.estimator.uses_cnn(),
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        if self.wanted {
            let d = &mut *step.data;
            let a = d.estimate.attitude;
            let drawn = raster(d.cloud.points(), a.roll_rad, a.pitch_rad, &mut d.image);
            d.estimate.in_window_points = u32::try_from(drawn).unwrap_or(u32::MAX);
        }
    }
}
