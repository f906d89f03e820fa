//! The forward task: the ψd chosen for this scan is held against the heading
//! of travel (`tunnel_tasks::forward`), with the gyro's integrated yaw and the
//! distance flown since the previous scan ([`super::FrameData::scan_travelled_m`]).
//! A refused ψd is replaced by the one along that heading, and the frame flies
//! Degraded (`HEADING_HELD`). Openings beside the UAV are junctions
//! (`tunnel_tasks::junction`): while one is in view the speed is limited, and
//! the configured branch's opening turns the heading of travel once.

use super::{Build, FrameTask, Step};
use crate::frame_error::FrameError;
use tunnel_tasks::forward::ForwardGuard;
use tunnel_tasks::junction::{BranchArm, JunctionConfig, openings};

/// ψd → ψd kept forward, in frames with a new scan.
pub struct ForwardTask {
    guard: ForwardGuard,
    junction: JunctionConfig,
    arm: BranchArm,
}

impl FrameTask for ForwardTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        let junction = b.config.junction;
        Ok(Self {
            guard: ForwardGuard::new(b.config.forward),
            junction,
            arm: BranchArm::new(&junction),
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        if std::mem::take(&mut step.data.gyro_yaw_restarted) {
            self.guard.reset();
            self.arm = BranchArm::new(&self.junction);
        }
        let d = &mut *step.data;
        let e = &mut d.estimate;
        let view = openings(d.cloud.points(), e.wall_distance_m, &self.junction);
        e.junction = view.junction();
        if e.junction {
            e.speed_limit_mps = e.speed_limit_mps.min(self.junction.junction_speed_mps);
        }
        if self.arm.armed(d.scan_travelled_m)
            && let Some(opening) = view.of(self.junction.branch)
        {
            self.guard
                .turn_to(e.attitude.gyro_yaw_rad, opening.bearing_rad);
            self.arm.turned();
        }
        let kept = self
            .guard
            .step(e.attitude.gyro_yaw_rad, e.psi_d_rad, d.scan_travelled_m);
        e.psi_d_rad = kept.psi_d_rad;
        e.forward_deviation_rad = kept.deviation_rad;
        e.forward_held = kept.held;
    }
}
