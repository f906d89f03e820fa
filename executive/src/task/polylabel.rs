//! The polylabel task: the pole of inaccessibility of the simplified section,
//! circle C (`tunnel_tasks::polylabel`).

use super::{Build, FrameTask, Step};
use crate::frame_error::FrameError;
use tunnel_tasks::polylabel::Polylabel;

/// Simplified polygon → circle C, in frames with a new scan.
pub struct PolylabelTask {
    polylabel: Polylabel,
    precision_m: f32,
}

impl FrameTask for PolylabelTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        let g = &b.config.geometry;
        Ok(Self {
            polylabel: Polylabel::with_probe_cap(g.max_cells),
            precision_m: g.precision_m,
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        let d = &mut *step.data;
        let e = &mut d.estimate;
        if e.valid {
            match self.polylabel.step(&d.simplified, self.precision_m) {
                Ok(c) => e.circle = Some(c),
                Err(_) => e.valid = false,
            }
        }
    }
}
