//! The control task: ψd and circle C → velocity command
//! (`tunnel_tasks::control`), every frame with a valid estimate, its forward
//! speed never above the sight speed of the ahead task. Its slew limits
//! continue from what was really commanded when the watchdog or the sight
//! speed overrides it. Past a junction the UAV is held at C's centre, the
//! deadband off: centred, the rings see as far ahead as the passage lets them.

use super::{Build, FrameTask, Step};
use crate::frame_error::FrameError;
use tunnel_tasks::control::Controller;

/// Estimate → command, every frame.
pub struct ControlTask {
    controller: Controller,
}

impl FrameTask for ControlTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        // No special case for vmin = vmax: Eq. (1) with its vmin floor is
        // then a constant speed by itself (`tunnel_tasks::control`).
        let controller = Controller::new(b.config.control)?;
        Ok(Self { controller })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        let d = &mut *step.data;
        let e = &d.estimate;
        self.controller.set_centring(e.after_junction);
        if let (true, Some(c)) = (e.valid, e.circle.as_ref())
            && let Ok(v) = self.controller.step(e.psi_d_rad, c, step.dt_s)
        {
            d.command = [v.vx_mps, v.vy_mps, v.vz_mps, v.yaw_rate_radps];
            if v.vx_mps > e.speed_limit_mps {
                // Slower at once, not by the slew limit: the wall is that near.
                d.command[0] = e.speed_limit_mps.max(0.0);
                self.controller.reset(d.command);
            }
            if e.wall_beside_passage {
                // Centring only: a turn would start the rings' reach history
                // again and end the stop with the wall still there.
                d.command[3] = 0.0;
                self.controller.reset(d.command);
            }
            d.control_ok = d.command.iter().all(|x| x.is_finite());
        }
    }

    fn commanded_instead(&mut self, sent_mps: [f32; 4]) {
        self.controller.reset(sent_mps);
    }
}
