//! Section: the stabilized point cloud → the tunnel's cross-section as a
//! star-shaped polygon around the UAV, in the tunnel frame (paper, "Safe
//! navigation": "rotating the LiDAR point cloud around the yaw").
//!
//! The body's heading is ψd left of the tunnel axis, so the frame is turned
//! by −ψd about z: a stabilized point p goes to Rz(ψd)·p in the tunnel frame
//! (y_t = sin ψd·x + cos ψd·y, z_t = z), is projected on y–z, and put in one
//! of [`SECTION_BINS`] angular bins by its angle atan2(z, y) — bin 0 starts at
//! −π, angles grow counter-clockwise (from +y toward +z). Each bin keeps its
//! **nearest** point: the polygon is the nearest obstacle in every direction.
//!
//! # Empty bins (no return in that direction)
//!
//! An empty bin between the filled bins p (before it) and q (after it, going
//! round) gets a vertex on its centre ray at distance
//! min(|p|, |q|, distance to the chord p–q along that ray). That vertex lies
//! inside the triangle (UAV, p, q), so filling never makes the section wider
//! than the polygon of the observed points alone. (If p and q are π or more
//! apart the chord misses the ray and min(|p|, |q|) is used; such a gap is
//! reported.) The longest run of empty bins is reported, and the step fails
//! with [`SectionError::TooFewPoints`] below [`SectionConfig::min_filled_bins`].
//!
//! ```
//! use tunnel_tasks::{fusion::Fusion, section::*, synthetic::SyntheticTunnel, PointCloud};
//! let scan = SyntheticTunnel::circle(2.0).with_offset(0.5, 0.0).scan();
//! let mut cloud = PointCloud::new();
//! Fusion::new(&scan).step(&scan, 0.0, 0.0, &mut cloud).unwrap();
//! let mut section = SectionExtractor::new(SectionConfig::default());
//! let mut polygon = SectionPolygon::new();
//! let report = section.step(cloud.points(), 0.0, &mut polygon).unwrap();
//! assert_eq!(polygon.len(), SECTION_BINS);
//! assert!(!report.sparse);
//! // The wall is a circle of radius 2 around (−0.5, 0) as seen from the UAV.
//! assert!(polygon.iter().all(|v| ((v[0] + 0.5).hypot(v[1]) - 2.0).abs() < 0.02));
//! ```

use crate::key_error::KeyError;
use core::f32::consts::{PI, TAU};
use thiserror::Error;

/// Number of angular bins, and so the vertex count of a section polygon.
pub const SECTION_BINS: usize = 360;

/// A polygon in the y–z plane (y, z in m), vertices in counter-clockwise
/// angle order around the UAV.
pub type SectionPolygon = heapless::Vec<[f32; 2], SECTION_BINS>;

/// Squared distance below which a point is taken as the UAV itself and
/// ignored, m².
const MIN_RANGE2_M2: f32 = 1e-6;

/// Tuning of the [`SectionExtractor`] task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SectionConfig {
    /// Fewer filled bins than this is an error (not enough evidence).
    pub min_filled_bins: usize,
    /// A run of more empty bins than this marks the section as sparse.
    pub max_gap_bins: usize,
}

impl Default for SectionConfig {
    fn default() -> Self {
        Self {
            min_filled_bins: SECTION_BINS / 4,
            max_gap_bins: SECTION_BINS / 12,
        }
    }
}

impl SectionConfig {
    /// Checks both keys are in range: at least a twelfth of the bins (30°)
    /// must hold a point for a section to be judged at all, and a gap of
    /// more than a quarter of them (90°) can never be "not sparse" — beyond
    /// that the sparse flag would never be raised.
    pub fn validate(&self) -> Result<(), KeyError> {
        if !(SECTION_BINS / 12..=SECTION_BINS).contains(&self.min_filled_bins) {
            return Err(KeyError::new(
                "section",
                "min_filled_bins",
                "must be within 30..=360 bins (a twelfth of the section to all of it)",
            ));
        }
        if !(1..=SECTION_BINS / 4).contains(&self.max_gap_bins) {
            return Err(KeyError::new(
                "section",
                "max_gap_bins",
                "must be within 1..=90 bins (at most a quarter of the section)",
            ));
        }
        Ok(())
    }
}

/// Errors of [`SectionExtractor::step`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum SectionError {
    /// ψd is NaN or infinite.
    #[error("psi_d is not finite")]
    NonFinitePsi,
    /// Too few bins hold a point to outline the section.
    #[error("only {filled} of {SECTION_BINS} bins hold a point")]
    TooFewPoints {
        /// Bins holding a point.
        filled: usize,
    },
}

/// What one section step found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SectionReport {
    /// Bins that hold a measured point.
    pub filled_bins: usize,
    /// Longest run of consecutive empty bins (cyclic).
    pub longest_gap_bins: usize,
    /// True when `longest_gap_bins` exceeds the configured maximum.
    pub sparse: bool,
}

/// The section task: per-bin nearest point, preallocated.
#[derive(Debug, Clone)]
pub struct SectionExtractor {
    config: SectionConfig,
    range2: [f32; SECTION_BINS],
    nearest: [[f32; 2]; SECTION_BINS],
    /// Unit vector (cos, sin) of each bin's centre angle.
    centre_dir: [[f32; 2]; SECTION_BINS],
}

impl SectionExtractor {
    /// A section task with the given tuning.
    pub fn new(config: SectionConfig) -> Self {
        Self {
            config,
            range2: [f32::INFINITY; SECTION_BINS],
            nearest: [[0.0; 2]; SECTION_BINS],
            centre_dir: core::array::from_fn(|e| {
                let angle = -core::f64::consts::PI
                    + (e as f64 + 0.5) * core::f64::consts::TAU / SECTION_BINS as f64;
                [angle.cos() as f32, angle.sin() as f32]
            }),
        }
    }

    /// Builds the section polygon of stabilized `points` for heading error
    /// `psi_d_rad` into `out` (cleared first; [`SECTION_BINS`] vertices on
    /// success, empty on error).
    pub fn step(
        &mut self,
        points: &[[f32; 3]],
        psi_d_rad: f32,
        out: &mut SectionPolygon,
    ) -> Result<SectionReport, SectionError> {
        out.clear();
        if !psi_d_rad.is_finite() {
            return Err(SectionError::NonFinitePsi);
        }
        let (s, c) = psi_d_rad.sin_cos();
        self.range2.fill(f32::INFINITY);
        let scale = SECTION_BINS as f32 / TAU;
        for &[x, y, z] in points {
            let yt = s * x + c * y;
            let r2 = yt * yt + z * z;
            // NaN fails the comparison.
            if !(r2 >= MIN_RANGE2_M2 && r2.is_finite()) {
                continue;
            }
            // The angle is finite here, so the i32 cast is exact truncation.
            let bin =
                (((atan2(z, yt) + PI) * scale) as i32).clamp(0, SECTION_BINS as i32 - 1) as usize;
            // Branch-free keep-the-nearest (the comparison is unpredictable).
            let better = r2 < self.range2[bin];
            let old = self.nearest[bin];
            self.range2[bin] = if better { r2 } else { self.range2[bin] };
            self.nearest[bin] = if better { [yt, z] } else { old };
        }

        let filled = self.range2.iter().filter(|r| r.is_finite()).count();
        if filled < self.config.min_filled_bins.max(3) {
            return Err(SectionError::TooFewPoints { filled });
        }
        let mut longest_gap = 0;
        let mut prev = self.last_filled_before(0);
        let mut b = 0;
        while b < SECTION_BINS {
            if self.range2[b].is_finite() {
                // Capacity is SECTION_BINS and at most one vertex per bin.
                let _ = out.push(self.nearest[b]);
                prev = b;
                b += 1;
                continue;
            }
            let next = self.first_filled_from(b);
            let run_end = if next > b { next } else { SECTION_BINS };
            let gap = (next + SECTION_BINS - prev - 1) % SECTION_BINS;
            longest_gap = longest_gap.max(gap);
            for e in b..run_end {
                let _ = out.push(self.fill(prev, next, e));
            }
            b = run_end;
        }
        Ok(SectionReport {
            filled_bins: filled,
            longest_gap_bins: longest_gap,
            sparse: longest_gap > self.config.max_gap_bins,
        })
    }

    /// The vertex of empty bin `e` between filled bins `p` and `q` (module doc).
    fn fill(&self, p: usize, q: usize, e: usize) -> [f32; 2] {
        let [uy, uz] = self.centre_dir[e];
        let (pp, qq) = (self.nearest[p], self.nearest[q]);
        let mut r = self.range2[p].min(self.range2[q]).sqrt();
        let d = [qq[0] - pp[0], qq[1] - pp[1]];
        let cross_ud = uy * d[1] - uz * d[0];
        let span = (q + SECTION_BINS - p) % SECTION_BINS;
        if span < SECTION_BINS / 2 && cross_ud.abs() > 1e-9 {
            let t = (pp[0] * d[1] - pp[1] * d[0]) / cross_ud;
            if t > 0.0 && t.is_finite() {
                r = r.min(t);
            }
        }
        [r * uy, r * uz]
    }

    /// Index of the first filled bin at or after `from`, going round
    /// (callers ensure at least one bin is filled).
    fn first_filled_from(&self, from: usize) -> usize {
        (0..SECTION_BINS)
            .map(|k| (from + k) % SECTION_BINS)
            .find(|&i| self.range2[i].is_finite())
            .unwrap_or(from)
    }

    /// Index of the last filled bin strictly before `before`, going round.
    fn last_filled_before(&self, before: usize) -> usize {
        (1..=SECTION_BINS)
            .map(|k| (before + SECTION_BINS - k) % SECTION_BINS)
            .find(|&i| self.range2[i].is_finite())
            .unwrap_or(before)
    }
}

/// atan2(y, x) in (−π, π], rad, without a libm call: octant reduction to
/// t = min/max ∈ [0, 1] and the degree-17 odd polynomial of Abramowitz &
/// Stegun 4.4.49 (|error| ≤ 2·10⁻⁸ in exact arithmetic; below 1e-6 rad in
/// f32, tested) — far below the 1° bin width. atan2(0, 0) = 0; NaN → NaN.
fn atan2(y: f32, x: f32) -> f32 {
    use core::f32::consts::FRAC_PI_2;
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = if ay > ax { (ax, ay) } else { (ay, ax) };
    if hi == 0.0 {
        return 0.0;
    }
    let t = lo / hi;
    let z = t * t;
    // Plain Horner (mul_add would be a libm call without target FMA).
    let mut poly = 0.002_866_226_f32;
    for c in [
        -0.016_165_737,
        0.042_909_614,
        -0.075_289_64,
        0.106_562_64,
        -0.142_089,
        0.199_935_51,
        -0.333_331_45,
        1.0,
    ] {
        poly = poly * z + c;
    }
    let mut r = poly * t;
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 { -r } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_atan2_matches_std() {
        let mut worst = 0.0f32;
        for i in 0..20_000 {
            let a = -PI + (i as f32 + 0.37) * TAU / 20_000.0;
            for r in [1e-3f32, 0.7, 3.0, 40.0] {
                let (y, x) = (r * a.sin(), r * a.cos());
                worst = worst.max((atan2(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 1e-6, "max error {worst}");
        assert_eq!(atan2(0.0, 0.0), 0.0);
        assert!((atan2(0.0, -1.0) - PI).abs() < 1e-6);
        assert!(atan2(f32::NAN, 1.0).is_nan());
    }

    fn ring(radius: f32, n: usize, skip: impl Fn(usize) -> bool) -> heapless::Vec<[f32; 3], 2048> {
        let mut v = heapless::Vec::new();
        for i in 0..n {
            if skip(i) {
                continue;
            }
            let a = -PI + (i as f32 + 0.5) * TAU / n as f32;
            let _ = v.push([0.3, radius * a.cos(), radius * a.sin()]);
        }
        v
    }

    #[test]
    fn keeps_nearest_point_per_bin_in_angle_order() {
        let mut pts = ring(2.0, 360, |_| false);
        let _ = pts.push([
            0.0,
            1.0 * (-PI + 0.5f32.to_radians()).cos(),
            1.0 * (-PI + 0.5f32.to_radians()).sin(),
        ]);
        let mut s = SectionExtractor::new(SectionConfig::default());
        let mut out = SectionPolygon::new();
        let rep = s.step(&pts, 0.0, &mut out).unwrap();
        assert_eq!((rep.filled_bins, rep.longest_gap_bins), (360, 0));
        assert!((out[0][0].hypot(out[0][1]) - 1.0).abs() < 1e-5);
        let angles: heapless::Vec<f32, 360> = out.iter().map(|v| v[1].atan2(v[0])).collect();
        assert!(angles.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn filled_gaps_never_widen_the_section() {
        // A 60° hole in the ceiling: no returns between 60° and 120°.
        let pts = ring(2.0, 360, |i| (240..300).contains(&i));
        let mut s = SectionExtractor::new(SectionConfig::default());
        let mut out = SectionPolygon::new();
        let rep = s.step(&pts, 0.0, &mut out).unwrap();
        assert_eq!(rep.longest_gap_bins, 60);
        assert!(rep.sparse);
        // Every filled vertex is inside the chord between the hole's edges.
        let chord_z = 2.0 * (60.0f32.to_radians() - 0.5f32.to_radians()).sin();
        for v in &out[240..300] {
            assert!(v[1] <= chord_z + 1e-4, "{v:?} above the chord {chord_z}");
            assert!(v[0].hypot(v[1]) <= 2.0 + 1e-5);
        }
    }

    #[test]
    fn psi_rotation_and_errors() {
        let mut s = SectionExtractor::new(SectionConfig::default());
        let mut out = SectionPolygon::new();
        assert_eq!(
            s.step(&[], f32::NAN, &mut out),
            Err(SectionError::NonFinitePsi)
        );
        assert_eq!(
            s.step(&[[1.0, 1.0, 1.0]; 3], 0.0, &mut out),
            Err(SectionError::TooFewPoints { filled: 1 })
        );
        assert!(out.is_empty());
        // Nose ψd left of the axis: a point straight ahead lies at +y·sin ψd
        // in the tunnel frame.
        let mut pts = ring(2.0, 360, |_| false);
        pts[0] = [1.0, 0.0, 0.0];
        s.step(&pts, 0.3, &mut out).unwrap();
        let y = 0.3f32.sin();
        assert!(
            out.iter()
                .any(|v| (v[0] - y).abs() < 1e-5 && v[1].abs() < 1e-5)
        );
    }
}
