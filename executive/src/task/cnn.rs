//! The CNN task: image → ψd by the yaw CNN (`tunnel_models::YawNet`), when
//! the configuration uses it (as primary, or as cross-check of the geometric
//! estimator).

use super::{Build, FrameTask, Step};
use crate::angle::wrap_pi;
use crate::frame_error::FrameError;
use tunnel_models::YawNet;

/// Image → ψd(CNN), in frames with a new scan.
pub struct CnnTask {
    net: Option<YawNet>,
    wanted: bool,
}

impl FrameTask for CnnTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        Ok(Self {
            wanted: b.config.estimator.uses_cnn(),
            net: b.take_cnn(),
        })
    }

    fn warm_up(&mut self) {
        if let Some(net) = self.net.as_mut() {
            net.warm_up();
        }
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        if self.wanted
            && let Some(net) = self.net.as_mut()
        {
            let d = &mut *step.data;
            d.estimate.psi_cnn_rad = wrap_pi(net.infer(&d.image));
        }
    }
}
