//! The simplify task: Ramer–Douglas–Peucker with tolerance ε
//! (`tunnel_tasks::rdp`) over the section polygon.

use super::{Build, FrameTask, Step};
use crate::frame_error::FrameError;
use tunnel_tasks::rdp::Rdp;

/// Section polygon → simplified polygon, in frames with a new scan.
pub struct SimplifyTask {
    rdp: Rdp,
    epsilon_m: f32,
}

impl FrameTask for SimplifyTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        Ok(Self {
            rdp: Rdp::new(),
            epsilon_m: b.config.geometry.epsilon_m,
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        let d = &mut *step.data;
        let e = &mut d.estimate;
        if e.valid {
            match self.rdp.step(&d.polygon, self.epsilon_m, &mut d.simplified) {
                Ok(_) => e.vertices_after = d.simplified.len() as u32,
                Err(_) => e.valid = false,
            }
        }
    }
}
