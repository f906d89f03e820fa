//! `ScanSample`: one sweep of both tilted LiDARs, with the geometry needed to
//! turn ranges into points (so a driver for another sensor fits the same code).

use iceoryx2::prelude::*;

use crate::LidarGeometry;

/// Beam capacity per LiDAR: room for a Hokuyo UST-10LX (1081 beams over 270°
/// at 0.25°), rounded up to a multiple of 16.
pub const MAX_BEAMS: usize = 1088;

/// One LiDAR's sweep and the geometry it was taken with (docs/DESIGN.md, "LiDAR
/// mounts").
///
/// Beam `i` of `ranges_m` points along [`LidarGeometry::beam_direction`]`(i)`.
/// A range that is NaN, infinite, below `range_min_m` or above `range_max_m`
/// is "no return".
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("tunnel::LidarScan/v2")]
pub struct LidarScan {
    /// Time of the sweep, CLOCK_MONOTONIC nanoseconds.
    pub stamp_ns: u64,
    /// Beams, mount and range limits of the LiDAR that took the sweep.
    pub geometry: LidarGeometry,
    /// Measured ranges, m; only the first `geometry.beam_count` are meaningful.
    pub ranges_m: [f32; MAX_BEAMS],
}

impl LidarScan {
    /// The used part of `ranges_m` (never longer than [`MAX_BEAMS`], even if
    /// `beam_count` is corrupt).
    pub fn ranges(&self) -> &[f32] {
        &self.ranges_m[..self.geometry.beams()]
    }

    /// Whether range `r` counts as a return under this LiDAR's limits
    /// ([`LidarGeometry::is_return`]).
    pub fn is_return(&self, r: f32) -> bool {
        self.geometry.is_return(r)
    }
}

/// Both LiDARs of one frame, as published by the driver (or the plant).
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("tunnel::ScanSample/v2")]
pub struct ScanSample {
    /// Sequence number, +1 per sample.
    pub seq: u64,
    /// Stamp of the newer of the two sweeps, CLOCK_MONOTONIC nanoseconds.
    pub stamp_ns: u64,
    /// The LiDAR above the body, tilted up (τ = +45° by default).
    pub top: LidarScan,
    /// The LiDAR below the body, tilted down (τ = −45° by default).
    pub bottom: LidarScan,
}

impl ScanSample {
    /// Both LiDARs in order top, bottom.
    pub fn lidars(&self) -> [&LidarScan; 2] {
        [&self.top, &self.bottom]
    }
}
