//! Fusion: ranges of both tilted LiDARs → 3D points in the stabilized frame
//! (z against gravity, x the horizontal heading of the body).
//!
//! Beam geometry (DESIGN.md, "LiDAR mounts"): the scan plane of a LiDAR with
//! tilt τ holds the body y axis and (cos τ, 0, sin τ); the beam at angle β
//! points along cos β·(cos τ, 0, sin τ) + sin β·(0, 1, 0). A return at range r
//! is the body point `mount_offset + r·dir(β)`, which the stabilization
//! rotates by Ry(θ)·Rx(φ) (R = Rz(ψ)·Ry(θ)·Rx(φ) with the unknown yaw left out).
//!
//! The per-beam direction table (the sin/cos products above) is built once per
//! geometry: [`Fusion::step`] compares the scan's geometry with the one the
//! table was built for and rebuilds it in place only when it changed.
//!
//! ```
//! use tunnel_tasks::{fusion::Fusion, synthetic::SyntheticTunnel, PointCloud};
//! let scan = SyntheticTunnel::circle(2.0).scan();
//! let mut fusion = Fusion::new(&scan);
//! let mut cloud = PointCloud::new();
//! let report = fusion.step(&scan, 0.0, 0.0, &mut cloud).unwrap();
//! assert_eq!(report.points, cloud.len());
//! assert!(cloud.points().iter().all(|p| (p[1].hypot(p[2]) - 2.0).abs() < 1e-3));
//! ```

use crate::points::PointCloud;
use nalgebra::{Matrix3, Rotation3, Vector3};
use thiserror::Error;
use tunnel_ipc::{LidarScan, MAX_BEAMS, ScanSample};

/// Mounting and sweep geometry of one LiDAR (the fields of [`LidarScan`]
/// that are not ranges).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LidarGeometry {
    /// Beams used (clamped to [`MAX_BEAMS`]).
    pub beam_count: usize,
    /// Angle β of beam 0, rad.
    pub angle_min_rad: f32,
    /// Angle between beams, rad.
    pub angle_increment_rad: f32,
    /// Tilt τ of the scan plane about body y, rad.
    pub tilt_rad: f32,
    /// Optical centre in the body frame, m.
    pub mount_offset_m: [f32; 3],
    /// Shortest valid range, m.
    pub range_min_m: f32,
    /// Longest valid range, m.
    pub range_max_m: f32,
}

impl LidarGeometry {
    /// The geometry a scan declares.
    pub fn of(scan: &LidarScan) -> Self {
        Self {
            beam_count: (scan.beam_count as usize).min(MAX_BEAMS),
            angle_min_rad: scan.angle_min_rad,
            angle_increment_rad: scan.angle_increment_rad,
            tilt_rad: scan.tilt_rad,
            mount_offset_m: scan.mount_offset_m,
            range_min_m: scan.range_min_m,
            range_max_m: scan.range_max_m,
        }
    }

    /// Bitwise equality (so a NaN field compares equal to itself and does not
    /// trigger a rebuild every frame).
    fn same_as(&self, other: &Self) -> bool {
        let a = self.floats();
        let b = other.floats();
        self.beam_count == other.beam_count
            && a.iter()
                .zip(b.iter())
                .all(|(x, y)| x.to_bits() == y.to_bits())
    }

    fn floats(&self) -> [f32; 8] {
        let [ox, oy, oz] = self.mount_offset_m;
        [
            self.angle_min_rad,
            self.angle_increment_rad,
            self.tilt_rad,
            ox,
            oy,
            oz,
            self.range_min_m,
            self.range_max_m,
        ]
    }

    /// Whether every field is finite and the range limits are ordered.
    pub fn is_valid(&self) -> bool {
        self.floats().iter().all(|v| v.is_finite())
            && self.range_min_m >= 0.0
            && self.range_min_m <= self.range_max_m
    }
}

/// Per-beam unit directions in the body frame for one LiDAR geometry.
#[derive(Clone)]
struct BeamTable {
    geometry: LidarGeometry,
    valid: bool,
    dirs: [[f32; 3]; MAX_BEAMS],
}

impl BeamTable {
    fn new(geometry: LidarGeometry) -> Self {
        let mut t = Self {
            geometry,
            valid: false,
            dirs: [[0.0; 3]; MAX_BEAMS],
        };
        t.rebuild(geometry);
        t
    }

    fn rebuild(&mut self, geometry: LidarGeometry) {
        self.geometry = geometry;
        self.valid = geometry.is_valid();
        if !self.valid {
            return;
        }
        let (sin_t, cos_t) = geometry.tilt_rad.sin_cos();
        for (i, d) in self.dirs.iter_mut().take(geometry.beam_count).enumerate() {
            // Angle in f64 so a 1081-beam table has no accumulated f32 error.
            let beta =
                geometry.angle_min_rad as f64 + i as f64 * geometry.angle_increment_rad as f64;
            let (sin_b, cos_b) = beta.sin_cos();
            let (sin_b, cos_b) = (sin_b as f32, cos_b as f32);
            *d = [cos_b * cos_t, sin_b, cos_b * sin_t];
        }
    }
}

/// Errors of [`Fusion::step`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum FusionError {
    /// Roll or pitch is NaN or infinite: the points cannot be stabilized.
    #[error("roll or pitch is not finite")]
    NonFiniteAttitude,
}

/// What one fusion step produced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FusionReport {
    /// Points written to the cloud (both rings).
    pub points: usize,
    /// Points of the top LiDAR.
    pub top_points: usize,
    /// Beams without a return (NaN, infinite, outside the range limits).
    pub dropped: usize,
    /// Direction tables rebuilt this step (0 in steady state).
    pub tables_rebuilt: usize,
    /// LiDARs whose declared geometry is unusable (non-finite fields): they
    /// contribute no point.
    pub invalid_geometry: usize,
}

/// The fusion task: owns the two direction tables (top, bottom).
#[derive(Clone)]
pub struct Fusion {
    tables: [BeamTable; 2],
}

impl Fusion {
    /// Builds the direction tables for the geometry `scan` declares.
    pub fn new(scan: &ScanSample) -> Self {
        Self {
            tables: [
                BeamTable::new(LidarGeometry::of(&scan.top)),
                BeamTable::new(LidarGeometry::of(&scan.bottom)),
            ],
        }
    }

    /// Builds the direction tables from configuration (top, bottom) instead
    /// of a first scan; a scan declaring another geometry still rebuilds them.
    pub fn from_geometry(geometry: [LidarGeometry; 2]) -> Self {
        Self {
            tables: [BeamTable::new(geometry[0]), BeamTable::new(geometry[1])],
        }
    }

    /// The geometry the tables currently hold, top then bottom.
    pub fn geometry(&self) -> [LidarGeometry; 2] {
        [self.tables[0].geometry, self.tables[1].geometry]
    }

    /// Converts both scans to points in the stabilized frame, top ring first.
    /// `cloud` is cleared first. On error the cloud is left empty.
    pub fn step(
        &mut self,
        scan: &ScanSample,
        roll_rad: f32,
        pitch_rad: f32,
        cloud: &mut PointCloud,
    ) -> Result<FusionReport, FusionError> {
        cloud.clear();
        if !(roll_rad.is_finite() && pitch_rad.is_finite()) {
            return Err(FusionError::NonFiniteAttitude);
        }
        let stab: Matrix3<f32> = *Rotation3::from_euler_angles(roll_rad, pitch_rad, 0.0).matrix();
        let mut report = FusionReport::default();
        for (k, lidar) in scan.lidars().into_iter().enumerate() {
            let table = &mut self.tables[k];
            let geometry = LidarGeometry::of(lidar);
            if !geometry.same_as(&table.geometry) {
                table.rebuild(geometry);
                report.tables_rebuilt += 1;
            }
            if !table.valid {
                report.invalid_geometry += 1;
                report.dropped += geometry.beam_count;
            } else {
                let offset = Vector3::from(geometry.mount_offset_m);
                for (&r, d) in lidar.ranges().iter().zip(table.dirs.iter()) {
                    if !(r.is_finite() && r >= geometry.range_min_m && r <= geometry.range_max_m) {
                        report.dropped += 1;
                        continue;
                    }
                    let p = stab * (offset + Vector3::from(*d) * r);
                    if cloud.push([p.x, p.y, p.z]) {
                        report.points += 1;
                    } else {
                        report.dropped += 1;
                    }
                }
            }
            if k == 0 {
                cloud.end_top_ring();
                report.top_points = report.points;
            }
        }
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::SyntheticTunnel;

    #[test]
    fn beam_directions_follow_design_md() {
        let scan = SyntheticTunnel::circle(2.0).scan();
        let f = Fusion::new(&scan);
        let g = f.geometry()[0];
        // Beam whose β is 0 points along (cos τ, 0, sin τ); β = +90° along +y.
        let i0 = ((0.0 - g.angle_min_rad) / g.angle_increment_rad).round() as usize;
        let i90 = ((core::f32::consts::FRAC_PI_2 - g.angle_min_rad) / g.angle_increment_rad).round()
            as usize;
        let d0 = f.tables[0].dirs[i0];
        let d90 = f.tables[0].dirs[i90];
        let (s, c) = g.tilt_rad.sin_cos();
        assert!((d0[0] - c).abs() < 1e-6 && d0[1].abs() < 1e-6 && (d0[2] - s).abs() < 1e-6);
        assert!(d90[0].abs() < 1e-6 && (d90[1] - 1.0).abs() < 1e-6 && d90[2].abs() < 1e-6);
    }

    #[test]
    fn invalid_returns_are_dropped_and_tables_rebuilt_only_on_change() {
        let mut scan = SyntheticTunnel::circle(2.0).scan();
        let mut f = Fusion::new(&scan);
        let mut cloud = PointCloud::new();
        let full = f.step(&scan, 0.0, 0.0, &mut cloud).unwrap();
        assert_eq!(full.tables_rebuilt, 0);
        assert_eq!(full.dropped, 0);
        scan.top.ranges_m[0] = f32::NAN;
        scan.top.ranges_m[1] = f32::INFINITY;
        scan.top.ranges_m[2] = scan.top.range_min_m * 0.5;
        scan.bottom.ranges_m[3] = scan.bottom.range_max_m * 1.5;
        let r = f.step(&scan, 0.0, 0.0, &mut cloud).unwrap();
        assert_eq!(r.dropped, 4);
        assert_eq!(r.points, full.points - 4);
        assert_eq!(r.top_points, full.top_points - 3);
        assert_eq!(cloud.top().len(), r.top_points);
        assert!(
            cloud
                .points()
                .iter()
                .all(|p| p.iter().all(|v| v.is_finite()))
        );
        scan.bottom.tilt_rad = -0.5;
        let r = f.step(&scan, 0.0, 0.0, &mut cloud).unwrap();
        assert_eq!(r.tables_rebuilt, 1);
        assert_eq!(f.geometry()[1].tilt_rad, -0.5);
        scan.top.angle_min_rad = f32::NAN;
        let r = f.step(&scan, 0.0, 0.0, &mut cloud).unwrap();
        assert_eq!((r.invalid_geometry, r.top_points), (1, 0));
        let r = f.step(&scan, 0.0, 0.0, &mut cloud).unwrap();
        assert_eq!(
            r.tables_rebuilt, 0,
            "NaN geometry must not rebuild every frame"
        );
        let mut g = Fusion::from_geometry(f.geometry());
        assert_eq!(
            g.step(&scan, 0.0, 0.0, &mut cloud).unwrap().tables_rebuilt,
            0
        );
        assert_eq!(
            f.step(&scan, f32::NAN, 0.0, &mut cloud),
            Err(FusionError::NonFiniteAttitude)
        );
        assert!(cloud.is_empty());
    }
}
