//! The section task: points rotated by −ψd → the star-shaped section polygon
//! (`tunnel_tasks::section`).

use super::{Build, FrameTask, Step};
use crate::frame_error::FrameError;
use tunnel_tasks::section::SectionExtractor;

/// Points and ψd → section polygon, in frames with a new scan.
pub struct SectionTask {
    section: SectionExtractor,
}

impl FrameTask for SectionTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        Ok(Self {
            section: SectionExtractor::new(b.config.section),
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        let d = &mut *step.data;
        let e = &mut d.estimate;
        match self
            .section
            .step(d.cloud.points(), e.psi_d_rad, &mut d.polygon)
        {
            Ok(_) => e.vertices_before = d.polygon.len() as u32,
            Err(_) => e.valid = false,
        }
    }
}
