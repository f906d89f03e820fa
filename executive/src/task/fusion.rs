//! The fusion task: both scans → stabilized 3D points
//! (`tunnel_tasks::fusion`), and the first envelope check: the worst
//! sector's share of returns of either LiDAR ([`crate::envelope`]). With
//! `lidar.strict` (the default), a scan declaring other geometry than the
//! configuration's — beams, angles, tilt, mounting or range limits — is
//! refused (the estimate is invalid, reason IMPLAUSIBLE_SCAN) instead of
//! being fused with rebuilt tables.

use super::{Build, FrameTask, Step};
use crate::envelope::{mean_wall_distance_m, min_sector_returns};
use crate::frame_error::FrameError;
use tunnel_ipc::{LidarGeometry, LidarScan, ScanSample, Zeroed};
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
            e.implausible_scan = true;
            d.cloud.clear();
            return;
        }
        e.min_sector_returns = min_sector_returns(&scan.top).min(min_sector_returns(&scan.bottom));
        let a = e.attitude;
        match self
            .fusion
            .step(scan, a.roll_rad, a.pitch_rad, &mut d.cloud)
        {
            Ok(r) => {
                e.valid_points = r.points as u32;
                e.wall_distance_m = mean_wall_distance_m(d.cloud.points());
            }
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

/// An empty scan (no ranges) declaring `geometry`.
pub fn lidar_scan_of(geometry: LidarGeometry) -> LidarScan {
    let mut s = LidarScan::zeroed();
    s.geometry = geometry;
    s
}

/// Whether a scan declares the expected beams, angles, mount and range
/// limits (within 1e-4 rad or m, in the frame path's `f32`): a scan cannot
/// widen its own valid range.
pub(crate) fn geometry_matches(expected: &LidarGeometry, s: &LidarScan) -> bool {
    let close = |a: f64, b: f64| ((a as f32) - (b as f32)).abs() <= 1e-4;
    let g = &s.geometry;
    g.beam_count == expected.beam_count
        && close(g.angle_min_rad, expected.angle_min_rad)
        && close(g.angle_increment_rad, expected.angle_increment_rad)
        && close(g.tilt_rad, expected.tilt_rad)
        && close(g.range_min_m, expected.range_min_m)
        && close(g.range_max_m, expected.range_max_m)
        && (0..3).all(|k| close(g.mount_offset_m[k], expected.mount_offset_m[k]))
}
