//! The CNN task: image → ψd by the yaw CNN (`tunnel_models::YawNet`), when
//! the configuration uses it (as primary, or as cross-check of the geometric
//! estimator). Its ψd is valid only inside the CNN's envelope
//! ([`crate::envelope`]): both rings whole, a tunnel no wider than it was
//! trained in, and enough of the points inside the image window.

use super::{Build, FrameTask, Step};
use crate::angle::wrap_pi;
use crate::envelope::EnvelopeConfig;
use crate::frame_error::FrameError;
use crate::task::Estimate;
use tunnel_models::YawNet;

/// Image → ψd(CNN), in frames with a new scan.
pub struct CnnTask {
    net: Option<YawNet>,
    wanted: bool,
    envelope: EnvelopeConfig,
}

impl FrameTask for CnnTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        Ok(Self {
            wanted: b.config.estimator.uses_cnn(),
            net: b.take_cnn(),
            envelope: b.config.envelope,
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
            d.estimate.cnn_valid = inside_cnn_envelope(&d.estimate, &self.envelope);
        }
    }
}

/// Whether ψd(CNN) of this scan can be trusted: finite, both rings whole, a
/// tunnel no wider than `max_cnn_radius_m` and at least `min_in_window` of
/// the points drawn in the image.
fn inside_cnn_envelope(e: &Estimate, envelope: &EnvelopeConfig) -> bool {
    let in_window = e.in_window_points as f32 >= envelope.min_in_window * e.valid_points as f32;
    e.psi_cnn_rad.is_finite()
        && e.valid_points > 0
        && in_window
        && envelope.rings_whole(e.min_sector_returns)
        && e.wall_distance_m <= envelope.max_cnn_radius_m
}
