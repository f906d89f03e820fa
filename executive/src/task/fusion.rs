//! The fusion task: both scans → stabilized 3D points
//! (`tunnel_tasks::fusion`). With `lidar.strict`, a scan declaring other
//! geometry than the configuration's is refused (the estimate is invalid)
//! instead of being fused with rebuilt tables.

use super::{Build, FrameTask, Step};
use crate::frame::{FrameError, geometry_matches, lidar_scan_of};
use tunnel_ipc::{LidarGeometry, ScanSample, Zeroed};
use tunnel_tasks::fusion::Fusion;

/// Scans → points, in frames with a new scan.
pub struct FusionTask {
    fusion: Fusion,
    strict_lidar: bool,
    expected: [LidarGeometry; 2],
}

impl FrameTask for FusionTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        let lidar = &b.config.lidar;
        let mut scan = ScanSample::zeroed();
        scan.top = lidar_scan_of(lidar.top.geometry());
        scan.bottom = lidar_scan_of(lidar.bottom.geometry());
        Ok(Self {
            fusion: Fusion::new(&scan),
            strict_lidar: lidar.strict,
            expected: [lidar.top.geometry(), lidar.bottom.geometry()],
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        let Some(scan) = step.input.scan else {
            return;
        };
        let d = &mut *step.data;
        let e = &mut d.estimate;
        if self.strict_lidar && !self.declares_expected(scan) {
            e.valid = false;
            d.cloud.clear();
            return;
        }
        let a = e.attitude;
        match self
            .fusion
            .step(scan, a.roll_rad, a.pitch_rad, &mut d.cloud)
        {
            Ok(r) => e.valid_points = r.points as u32,
            Err(_) => {
                e.valid = false;
                e.valid_points = 0;
            }
        }
    }
}

impl FusionTask {
    fn declares_expected(&self, scan: &ScanSample) -> bool {
        geometry_matches(&self.expected[0], &scan.top)
            && geometry_matches(&self.expected[1], &scan.bottom)
    }
}
