//! Analytic test scans, not a simulator: the exact ranges both tilted LiDARs
//! would return inside an infinitely long straight tunnel of circular or
//! horseshoe section, by ray–cylinder (and ray–floor) intersection.
//!
//! Used by the tests and benches of this crate and by the root `tunnel` demo.
//! The tunnel axis is the x axis of the tunnel frame, z up; the UAV sits at
//! (0, `offset_y_m`, `offset_z_m`) with attitude R = Rz(yaw)·Ry(pitch)·Rx(roll)
//! relative to that frame, so `yaw_rad` is ψd of docs/DESIGN.md. The centre of the
//! section, seen from the UAV after stabilization and section, is therefore
//! at (−offset_y, −offset_z).
//!
//! ```
//! use tunnel_tasks::synthetic::SyntheticTunnel;
//! let scan = SyntheticTunnel::horseshoe(2.0, 1.2).with_offset(0.3, -0.2).scan();
//! assert_eq!(scan.top.geometry.beam_count, 360);
//! assert!(scan.top.ranges().iter().all(|r| r.is_finite() && *r < 4.0));
//! ```

use nalgebra::{Rotation3, Vector3};
use tunnel_ipc::{LidarGeometry, LidarScan, MAX_BEAMS, ScanSample};

/// Cross-section of the synthetic tunnel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TunnelShape {
    /// Circle of this radius, m, centred on the axis.
    Circle {
        /// Radius, m.
        radius_m: f64,
    },
    /// Circle of `radius_m` cut by a flat floor `floor_depth_m` below the axis
    /// (0 < depth < radius).
    Horseshoe {
        /// Radius of the arch, m.
        radius_m: f64,
        /// Distance from the axis down to the floor, m.
        floor_depth_m: f64,
    },
}

/// Default beam count per LiDAR (1° over the full turn).
pub const DEFAULT_BEAMS: u32 = 360;
/// Default tilt of the top LiDAR (the bottom one has the opposite), rad.
pub const DEFAULT_TILT_RAD: f32 = core::f32::consts::FRAC_PI_4;
/// Default height of the top LiDAR above the body origin (bottom: below), m.
pub const DEFAULT_MOUNT_Z_M: f32 = 0.1;
/// Default range limits, m.
pub const DEFAULT_RANGE_M: (f32, f32) = (0.1, 30.0);

/// Where the UAV is in a synthetic tunnel, and how the scans are taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticTunnel {
    /// Section shape.
    pub shape: TunnelShape,
    /// Lateral offset of the UAV from the axis (tunnel y, left), m.
    pub offset_y_m: f64,
    /// Vertical offset of the UAV from the axis (tunnel z, up), m.
    pub offset_z_m: f64,
    /// Yaw of the body relative to the tunnel axis (ψd), rad.
    pub yaw_rad: f64,
    /// Roll φ, rad.
    pub roll_rad: f64,
    /// Pitch θ, rad.
    pub pitch_rad: f64,
    /// Half-width of a uniform, deterministic range noise, m (0: exact).
    pub noise_m: f64,
    /// Seed of that noise.
    pub seed: u64,
    /// Beams per LiDAR over the full turn (≤ [`MAX_BEAMS`]).
    pub beams: u32,
}

impl SyntheticTunnel {
    /// A circular tunnel, UAV on the axis, level and aligned, no noise.
    pub fn circle(radius_m: f64) -> Self {
        Self::with_shape(TunnelShape::Circle { radius_m })
    }

    /// A horseshoe tunnel, UAV on the axis, level and aligned, no noise.
    pub fn horseshoe(radius_m: f64, floor_depth_m: f64) -> Self {
        Self::with_shape(TunnelShape::Horseshoe {
            radius_m,
            floor_depth_m,
        })
    }

    fn with_shape(shape: TunnelShape) -> Self {
        Self {
            shape,
            offset_y_m: 0.0,
            offset_z_m: 0.0,
            yaw_rad: 0.0,
            roll_rad: 0.0,
            pitch_rad: 0.0,
            noise_m: 0.0,
            seed: 1,
            beams: DEFAULT_BEAMS,
        }
    }

    /// Moves the UAV off the axis, m.
    pub fn with_offset(mut self, y_m: f64, z_m: f64) -> Self {
        self.offset_y_m = y_m;
        self.offset_z_m = z_m;
        self
    }

    /// Sets yaw (ψd), roll and pitch, rad.
    pub fn with_attitude(mut self, yaw_rad: f64, roll_rad: f64, pitch_rad: f64) -> Self {
        self.yaw_rad = yaw_rad;
        self.roll_rad = roll_rad;
        self.pitch_rad = pitch_rad;
        self
    }

    /// Adds uniform range noise in ±`noise_m` from a seeded generator.
    pub fn with_noise(mut self, noise_m: f64, seed: u64) -> Self {
        self.noise_m = noise_m;
        self.seed = seed;
        self
    }

    /// The scan pair (seq 0, stamp 0). Beams that never meet the wall
    /// (parallel to the axis) read +∞; if the UAV is outside the section
    /// every range is NaN.
    pub fn scan(&self) -> ScanSample {
        let mut noise = SplitMix(self.seed);
        let top = self.lidar(DEFAULT_TILT_RAD, DEFAULT_MOUNT_Z_M, &mut noise);
        let bottom = self.lidar(-DEFAULT_TILT_RAD, -DEFAULT_MOUNT_Z_M, &mut noise);
        ScanSample {
            seq: 0,
            stamp_ns: 0,
            top,
            bottom,
        }
    }

    fn lidar(&self, tilt_rad: f32, mount_z_m: f32, noise: &mut SplitMix) -> LidarScan {
        let beams = (self.beams as usize).min(MAX_BEAMS);
        let increment = core::f64::consts::TAU / beams.max(1) as f64;
        let angle_min = -core::f64::consts::PI;
        // The f32 values a driver would declare, widened exactly.
        let geometry = LidarGeometry {
            beam_count: beams as u32,
            angle_min_rad: f64::from(angle_min as f32),
            angle_increment_rad: f64::from(increment as f32),
            tilt_rad: f64::from(tilt_rad),
            mount_offset_m: [0.0, 0.0, f64::from(mount_z_m)],
            range_min_m: f64::from(DEFAULT_RANGE_M.0),
            range_max_m: f64::from(DEFAULT_RANGE_M.1),
            ..LidarGeometry::ZERO
        };
        let mut scan = LidarScan {
            stamp_ns: 0,
            geometry,
            ranges_m: [f32::NAN; MAX_BEAMS],
        };
        let rot = Rotation3::from_euler_angles(self.roll_rad, self.pitch_rad, self.yaw_rad);
        let origin = Vector3::new(0.0, self.offset_y_m, self.offset_z_m)
            + rot * Vector3::new(0.0, 0.0, mount_z_m as f64);
        let (sin_t, cos_t) = (tilt_rad as f64).sin_cos();
        for (i, r) in scan.ranges_m.iter_mut().take(beams).enumerate() {
            // Same f32 angles as the driver declares, evaluated in f64.
            let beta = geometry.beam_angle_rad(i);
            let (sin_b, cos_b) = beta.sin_cos();
            let dir = rot * Vector3::new(cos_b * cos_t, sin_b, cos_b * sin_t);
            let range = self.exit_distance(&origin, &dir);
            let jitter = if self.noise_m > 0.0 {
                noise.uniform_pm1() * self.noise_m
            } else {
                0.0
            };
            *r = (range + jitter) as f32;
        }
        scan
    }

    /// Distance along the unit ray `dir` from `origin` (inside the section)
    /// to the wall; +∞ if it never meets it, NaN if `origin` is outside.
    fn exit_distance(&self, origin: &Vector3<f64>, dir: &Vector3<f64>) -> f64 {
        let (radius, floor) = match self.shape {
            TunnelShape::Circle { radius_m } => (radius_m, None),
            TunnelShape::Horseshoe {
                radius_m,
                floor_depth_m,
            } => (radius_m, Some(-floor_depth_m)),
        };
        let c = origin.y * origin.y + origin.z * origin.z - radius * radius;
        if c >= 0.0 || floor.is_some_and(|f| origin.z <= f) {
            return f64::NAN;
        }
        let a = dir.y * dir.y + dir.z * dir.z;
        let mut t = f64::INFINITY;
        if a > 1e-15 {
            let b = 2.0 * (origin.y * dir.y + origin.z * dir.z);
            t = (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
        }
        if let Some(f) = floor
            && dir.z < 0.0
        {
            t = t.min((f - origin.z) / dir.z);
        }
        t
    }
}

/// SplitMix64: a tiny deterministic generator for the optional noise.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [−1, 1).
    fn uniform_pm1(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_scan_on_axis_reads_the_radius_over_the_tilt() {
        // On the axis, level: a beam at β hits where its y–z part has length r.
        let scan = SyntheticTunnel::circle(2.0).scan();
        let top = &scan.top;
        let i = (top.geometry.beam_count / 2) as usize; // β = 0: direction (cos τ, 0, sin τ)
        let expected = (2.0 - DEFAULT_MOUNT_Z_M as f64) / (DEFAULT_TILT_RAD as f64).sin();
        assert!((top.ranges_m[i] as f64 - expected).abs() < 1e-5);
    }

    #[test]
    fn horseshoe_floor_is_hit_by_downward_beams() {
        let scan = SyntheticTunnel::horseshoe(2.0, 1.0).scan();
        let b = &scan.bottom;
        let i = (b.geometry.beam_count / 2) as usize; // β = 0 of the bottom LiDAR looks down-forward
        let expected = (1.0 - DEFAULT_MOUNT_Z_M as f64) / (DEFAULT_TILT_RAD as f64).sin();
        assert!((b.ranges_m[i] as f64 - expected).abs() < 1e-5);
    }

    #[test]
    fn outside_the_section_every_range_is_nan_and_noise_is_bounded() {
        let scan = SyntheticTunnel::circle(1.0).with_offset(2.0, 0.0).scan();
        assert!(scan.top.ranges().iter().all(|r| r.is_nan()));
        let exact = SyntheticTunnel::circle(2.0).scan();
        let noisy = SyntheticTunnel::circle(2.0).with_noise(0.01, 7).scan();
        let diffs = exact
            .top
            .ranges()
            .iter()
            .zip(noisy.top.ranges())
            .map(|(a, b)| (a - b).abs());
        let max = diffs.fold(0.0f32, f32::max);
        assert!(max <= 0.0100001 && max > 0.005);
    }
}
