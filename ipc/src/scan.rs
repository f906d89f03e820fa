//! `ScanSample`: one sweep of both tilted LiDARs, with the geometry needed to
//! turn ranges into points (so a driver for another sensor fits the same code).

use iceoryx2::prelude::*;

/// Beam capacity per LiDAR: room for a Hokuyo UST-10LX (1081 beams over 270°
/// at 0.25°), rounded up to a multiple of 16.
pub const MAX_BEAMS: usize = 1088;

/// One LiDAR's sweep and its mounting geometry (DESIGN.md, "LiDAR mounts").
///
/// Beam `i` points at angle `angle_min_rad + i·angle_increment_rad` in the
/// LiDAR's tilted scan plane (β = 0 along the tilted forward direction,
/// β > 0 toward +y). A range that is NaN, infinite, below `range_min_m` or
/// above `range_max_m` is "no return".
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("tunnel::LidarScan/v1")]
pub struct LidarScan {
    /// Time of the sweep, CLOCK_MONOTONIC nanoseconds.
    pub stamp_ns: u64,
    /// Number of beams used in `ranges_m` (≤ [`MAX_BEAMS`]).
    pub beam_count: u32,
    /// Angle β of beam 0 in the scan plane, rad.
    pub angle_min_rad: f32,
    /// Angle between consecutive beams, rad.
    pub angle_increment_rad: f32,
    /// Tilt τ of the scan plane about the body y axis, rad (+ looks up ahead).
    pub tilt_rad: f32,
    /// Position of the LiDAR's optical centre in the body frame (FLU), m.
    pub mount_offset_m: [f32; 3],
    /// Shortest valid range, m.
    pub range_min_m: f32,
    /// Longest valid range, m.
    pub range_max_m: f32,
    /// Measured ranges, m; only the first `beam_count` are meaningful.
    pub ranges_m: [f32; MAX_BEAMS],
}

impl LidarScan {
    /// The used part of `ranges_m` (never longer than [`MAX_BEAMS`], even if
    /// `beam_count` is corrupt).
    pub fn ranges(&self) -> &[f32] {
        let n = (self.beam_count as usize).min(MAX_BEAMS);
        &self.ranges_m[..n]
    }

    /// Whether range `r` counts as a return under this LiDAR's limits.
    pub fn is_return(&self, r: f32) -> bool {
        r.is_finite() && r >= self.range_min_m && r <= self.range_max_m
    }
}

/// Both LiDARs of one frame, as published by the driver (or the plant).
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("tunnel::ScanSample/v1")]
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
