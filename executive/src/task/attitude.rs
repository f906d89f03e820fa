//! The attitude task: drains the IMU queue into the complementary filter
//! (`tunnel_tasks::attitude`), which gives the roll and pitch fusion and
//! raster stabilize with. Each sample's stamp is judged against the frame
//! clock as well as against the previous sample's.

use super::{Build, FrameTask, Step};
use crate::frame_error::FrameError;
use tunnel_tasks::attitude::AttitudeFilter;

/// Most IMU samples drained in one frame: a guard against a misbehaving
/// source (the subscriber's buffer bounds the queue already).
const MAX_IMU_SAMPLES: usize = 1024;

/// Roll and pitch from the IMU, every frame.
pub struct AttitudeTask {
    filter: AttitudeFilter,
}

impl FrameTask for AttitudeTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        Ok(Self {
            filter: AttitudeFilter::new(b.config.attitude),
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        if step.input.imu_restarted {
            self.filter.restart();
            step.data.gyro_yaw_restarted = true;
        }
        for sample in step.imu.take(MAX_IMU_SAMPLES) {
            if self.filter.update_at(&sample, step.input.now_ns).valid {
                step.data.imu_fresh = true;
            }
        }
        step.data.estimate.attitude = self.filter.estimate();
        step.data.body_rate_radps = self.filter.body_rate_radps();
    }
}
