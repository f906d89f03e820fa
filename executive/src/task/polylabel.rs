//! The polylabel task: the pole of inaccessibility of the simplified section,
//! circle C (`tunnel_tasks::polylabel`). A circle C wider than
//! `envelope.max_rc_fraction` of the shorter LiDAR range is outside the
//! envelope: the walls it rests on are near the limit of what the sensors see.

use super::{Build, FrameTask, Step};
use crate::frame_error::FrameError;
use tunnel_tasks::polylabel::Polylabel;

/// Simplified polygon → circle C, in frames with a new scan.
pub struct PolylabelTask {
    polylabel: Polylabel,
    precision_m: f32,
    max_rc_m: f32,
}

impl FrameTask for PolylabelTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        let g = &b.config.geometry;
        Ok(Self {
            polylabel: Polylabel::with_probe_cap(g.max_cells),
            precision_m: g.precision_m,
            max_rc_m: max_rc_m(b.config),
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        let d = &mut *step.data;
        let e = &mut d.estimate;
        if e.valid {
            match self.polylabel.step(&d.simplified, self.precision_m) {
                Ok(c) => {
                    let within = c.radius_m.is_finite() && c.radius_m <= self.max_rc_m;
                    e.outside_envelope |= !within;
                    e.circle = Some(c);
                }
                Err(_) => e.valid = false,
            }
        }
    }
}

/// The largest rc inside the envelope: a fraction of the shorter range limit.
fn max_rc_m(config: &crate::config::Config) -> f32 {
    let l = &config.lidar;
    config.envelope.max_rc_fraction * l.top.range_max_m.min(l.bottom.range_max_m)
}
