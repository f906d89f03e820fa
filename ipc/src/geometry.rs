//! `LidarGeometry`: the beams, mount and range limits of one tilted 2D LiDAR,
//! declared once for every process that meets a LiDAR — the driver (or the
//! simulator) that publishes its scans, the executive's configuration that
//! expects it, and the fusion step that turns its ranges into points.
//!
//! Beam `i` points at angle β = `angle_min_rad + i·angle_increment_rad` in
//! the LiDAR's tilted scan plane, which holds the body y axis and the
//! direction (cos τ, 0, sin τ) (τ = `tilt_rad`): its direction in the body
//! frame (FLU) is cos β·(cos τ, 0, sin τ) + sin β·(0, 1, 0).
//!
//! Angles and lengths are `f64` so that a plant casting rays in `f64` and a
//! driver reporting `f32` angles both describe their sensor exactly; the
//! frame path computes in `f32` from the same fields.
//!
//! ```
//! use tunnel_ipc::LidarGeometry;
//! let g = LidarGeometry {
//!     beam_count: 360,
//!     angle_min_rad: -std::f64::consts::PI,
//!     angle_increment_rad: 1f64.to_radians(),
//!     tilt_rad: 45f64.to_radians(),
//!     mount_offset_m: [0.0, 0.0, 0.1],
//!     range_min_m: 0.1,
//!     range_max_m: 30.0,
//!     ..LidarGeometry::ZERO
//! };
//! assert_eq!(g.validate(), Ok(()));
//! let [x, y, z] = g.beam_direction(180); // β = 0: straight ahead, tilted up
//! assert!((x - z).abs() < 1e-12 && y.abs() < 1e-12);
//! ```

use iceoryx2::prelude::*;

use crate::MAX_BEAMS;

/// Beams, mount and range limits of one LiDAR (see the module doc for the
/// beam directions).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct LidarGeometry {
    /// Angle β of beam 0 in the scan plane, rad.
    pub angle_min_rad: f64,
    /// Angle between consecutive beams, rad.
    pub angle_increment_rad: f64,
    /// Tilt τ of the scan plane about the body y axis, rad (+ looks up ahead).
    pub tilt_rad: f64,
    /// Position of the LiDAR's optical centre in the body frame (FLU), m.
    pub mount_offset_m: [f64; 3],
    /// Shortest valid range, m.
    pub range_min_m: f64,
    /// Longest valid range, m.
    pub range_max_m: f64,
    /// Beams per sweep (≤ [`MAX_BEAMS`] for a usable geometry).
    pub beam_count: u32,
    /// Reserved, zero.
    pub _pad: u32,
}

/// Why a [`LidarGeometry`] is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LidarGeometryError {
    /// The beam count is zero or exceeds the sample capacity.
    #[error("beam count {0} outside 1..={MAX_BEAMS}")]
    BeamCount(u32),
    /// A field is NaN or infinite.
    #[error("lidar parameter {0} is not finite")]
    NonFinite(&'static str),
    /// The range limits are not 0 ≤ min < max.
    #[error("lidar range limits {min_m} .. {max_m} m are not 0 ≤ min < max")]
    RangeLimits {
        /// Configured minimum, m.
        min_m: f64,
        /// Configured maximum, m.
        max_m: f64,
    },
}

impl LidarGeometry {
    /// All fields zero (no beams): the base to fill, e.g. with `..ZERO`.
    pub const ZERO: LidarGeometry = LidarGeometry {
        angle_min_rad: 0.0,
        angle_increment_rad: 0.0,
        tilt_rad: 0.0,
        mount_offset_m: [0.0; 3],
        range_min_m: 0.0,
        range_max_m: 0.0,
        beam_count: 0,
        _pad: 0,
    };

    /// The beam count as an index bound, never above [`MAX_BEAMS`] (even if
    /// `beam_count` is corrupt).
    pub fn beams(&self) -> usize {
        (self.beam_count as usize).min(MAX_BEAMS)
    }

    /// Whether range `r` counts as a return under these limits (taken in
    /// `f32`, the precision of the ranges): finite, at least `range_min_m`
    /// and below `range_max_m`. A reading of `range_max_m` is "no return" —
    /// sensors report their maximum range for open space — so it never
    /// counts as a wall.
    pub fn is_return(&self, r: f32) -> bool {
        r.is_finite() && r >= self.range_min_m as f32 && r < self.range_max_m as f32
    }

    /// Beam angle β of beam `i`, rad.
    pub fn beam_angle_rad(&self, i: usize) -> f64 {
        self.angle_min_rad + i as f64 * self.angle_increment_rad
    }

    /// Unit direction of beam `i` in the body frame (FLU).
    pub fn beam_direction(&self, i: usize) -> [f64; 3] {
        let (sb, cb) = self.beam_angle_rad(i).sin_cos();
        let (st, ct) = self.tilt_rad.sin_cos();
        [cb * ct, sb, cb * st]
    }

    /// Checks the beam count, that every field is finite and that the range
    /// limits are ordered.
    pub fn validate(&self) -> Result<(), LidarGeometryError> {
        if self.beam_count == 0 || self.beam_count as usize > MAX_BEAMS {
            return Err(LidarGeometryError::BeamCount(self.beam_count));
        }
        let fields = [
            ("angle_min_rad", self.angle_min_rad),
            ("angle_increment_rad", self.angle_increment_rad),
            ("tilt_rad", self.tilt_rad),
            ("mount_offset_m", self.mount_offset_m.iter().sum::<f64>()),
            ("range_min_m", self.range_min_m),
            ("range_max_m", self.range_max_m),
        ];
        if let Some((name, _)) = fields.iter().find(|(_, v)| !v.is_finite()) {
            return Err(LidarGeometryError::NonFinite(name));
        }
        if !(self.range_min_m >= 0.0 && self.range_min_m < self.range_max_m) {
            return Err(LidarGeometryError::RangeLimits {
                min_m: self.range_min_m,
                max_m: self.range_max_m,
            });
        }
        Ok(())
    }

    /// Bitwise equality of every field (so a NaN field equals itself).
    pub fn same_bits(&self, other: &Self) -> bool {
        let a = self.floats();
        let b = other.floats();
        self.beam_count == other.beam_count
            && a.iter()
                .zip(b.iter())
                .all(|(x, y)| x.to_bits() == y.to_bits())
    }

    fn floats(&self) -> [f64; 8] {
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
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> LidarGeometry {
        LidarGeometry {
            beam_count: 360,
            angle_min_rad: -core::f64::consts::PI,
            angle_increment_rad: 1f64.to_radians(),
            range_min_m: 0.1,
            range_max_m: 30.0,
            ..LidarGeometry::ZERO
        }
    }

    #[test]
    fn validation_names_the_problem() {
        assert_eq!(paper().validate(), Ok(()));
        let mut g = paper();
        g.beam_count = 0;
        assert_eq!(g.validate(), Err(LidarGeometryError::BeamCount(0)));
        g = paper();
        g.tilt_rad = f64::NAN;
        assert_eq!(g.validate(), Err(LidarGeometryError::NonFinite("tilt_rad")));
        g = paper();
        g.range_min_m = 40.0;
        assert!(matches!(
            g.validate(),
            Err(LidarGeometryError::RangeLimits { .. })
        ));
    }

    #[test]
    fn nan_fields_compare_equal_bitwise() {
        let mut g = paper();
        g.tilt_rad = f64::NAN;
        assert!(g.same_bits(&g));
        assert_ne!(g, g, "PartialEq follows IEEE");
        assert!(!g.same_bits(&paper()));
    }
}
