//! The geometric task: points → ψd by the geometric estimator
//! (`tunnel_models::geometric`), then the choice of the ψd the frame steers
//! on (CNN, geometric or truth, with the CNN's fallback).

use super::{Build, FrameTask, Step};
use crate::angle::wrap_pi;
use crate::config::Estimator;
use crate::fallback::Fallback;
use crate::frame_error::FrameError;
use crate::task::Estimate;
use tunnel_ipc::PsiSource;
use tunnel_models::GeometricYaw;
use tunnel_models::geometric::GeometricConfig;

/// Points → ψd(geometric) and the ψd to steer on, in frames with a new scan.
pub struct GeometricTask {
    geometric: GeometricYaw,
    wanted: bool,
    estimator: Estimator,
    cross_check: bool,
    disagree_rad: f32,
    fallback: Fallback,
}

impl FrameTask for GeometricTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        let c = b.config;
        Ok(Self {
            geometric: GeometricYaw::new(GeometricConfig::default()),
            wanted: c.estimator.uses_geometric(),
            estimator: c.estimator.primary,
            cross_check: c.estimator.cross_check,
            disagree_rad: c.health.disagree_rad,
            fallback: Fallback::new(c.health.recovery_frames),
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        let d = &mut *step.data;
        if self.wanted {
            let e = &mut d.estimate;
            match self.geometric.estimate(d.cloud.top(), d.cloud.bottom()) {
                Ok(g) => {
                    e.psi_geometric_rad = wrap_pi(g.psi_d_rad);
                    e.geometric_residual_m = g.residual_m;
                }
                Err(_) => {
                    e.psi_geometric_rad = f32::NAN;
                    e.geometric_residual_m = f32::NAN;
                }
            }
        }
        self.select_psi(&mut d.estimate, step.input.truth_psi_rad);
    }
}

impl GeometricTask {
    /// Chooses the ψd this frame steers on. The CNN, cross-checked, gives way
    /// to the geometric estimate while the two disagree by more than the
    /// watchdog's `disagree_rad` and for `recovery_frames` perception frames
    /// after (the watchdog flies Degraded meanwhile): a CNN can be confidently
    /// wrong (weights that do not fit, a tunnel unlike its training set),
    /// where the geometric fit of this very scan is checked by its residual.
    fn select_psi(&mut self, e: &mut Estimate, truth: Option<f32>) {
        let disagree = wrap_pi(e.psi_cnn_rad - e.psi_geometric_rad).abs() > self.disagree_rad;
        let fall_back =
            self.fallback.update(disagree) && self.cross_check && e.psi_geometric_rad.is_finite();
        let (psi, source) = match self.estimator {
            Estimator::Cnn if fall_back => (e.psi_geometric_rad, PsiSource::Geometric),
            Estimator::Cnn => (e.psi_cnn_rad, PsiSource::Cnn),
            Estimator::Geometric => (e.psi_geometric_rad, PsiSource::Geometric),
            Estimator::Truth => (truth.unwrap_or(f32::NAN), PsiSource::Truth),
        };
        e.psi_d_rad = psi;
        e.psi_source = if psi.is_finite() {
            source
        } else {
            PsiSource::None
        };
        if !psi.is_finite() {
            e.valid = false;
        }
    }
}
