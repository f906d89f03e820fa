//! The forward task: the ψd chosen for this scan is held against the heading
//! of travel (`tunnel_tasks::forward`), with the gyro's integrated yaw and the
//! distance flown since the previous scan ([`super::FrameData::scan_travelled_m`]).
//! A refused ψd is replaced by the one along that heading, and the frame flies
//! Degraded (`HEADING_HELD`).

use super::{Build, FrameTask, Step};
use crate::frame_error::FrameError;
use tunnel_tasks::forward::ForwardGuard;

/// ψd → ψd kept forward, in frames with a new scan.
pub struct ForwardTask {
    guard: ForwardGuard,
}

impl FrameTask for ForwardTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        Ok(Self {
            guard: ForwardGuard::new(b.config.forward),
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        if std::mem::take(&mut step.data.gyro_yaw_restarted) {
            self.guard.reset();
        }
        let d = &mut *step.data;
        let e = &mut d.estimate;
        let kept = self
            .guard
            .step(e.attitude.gyro_yaw_rad, e.psi_d_rad, d.scan_travelled_m);
        e.psi_d_rad = kept.psi_d_rad;
        e.forward_deviation_rad = kept.deviation_rad;
        e.forward_held = kept.held;
    }
}
