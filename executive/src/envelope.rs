//! The envelope: whether a scan lies inside what the executive was built and
//! trained for, judged from the scan itself (docs/DESIGN.md, "Envelope").
//!
//! Both estimators of ψd rest on the same premise: each tilted LiDAR sees a
//! whole ring of wall, ahead of the vehicle and behind it. The geometric
//! estimator needs the ceiling seen ahead and the one seen behind to slide
//! apart when ψ is wrong; the CNN was trained on such rings only, in tunnels
//! of radius 1–5 m (`tunnel_training::yaw_samples`), drawn in a fixed 20 m ×
//! 15 m image window. Near an open end, in a tunnel wider than the sensor's
//! reach, or with one LiDAR blind, part of a ring is missing and both
//! estimators can be confidently wrong (docs/notebook/envelope.md).
//!
//! So, per new scan:
//! - every [`SECTORS`]th of each LiDAR's declared field of view must hold at
//!   least [`EnvelopeConfig::min_sector_returns`] returns (the rings are
//!   whole), or neither estimator is valid;
//! - the tunnel's size as the scan sees it, the mean distance of the points
//!   from the body's forward axis ([`mean_wall_distance_m`]), is at most
//!   [`EnvelopeConfig::max_cnn_radius_m`] for the CNN and
//!   [`EnvelopeConfig::max_geometric_radius_m`] for the geometric estimator
//!   (which ignores points beyond 15 m: a 45° ring reaches r·√2);
//! - the geometric fit is valid when its RMS residual is at most
//!   [`EnvelopeConfig::max_residual_m`];
//! - the CNN is valid when at least [`EnvelopeConfig::min_in_window`] of the
//!   points fell inside its image window;
//! - circle C's radius rc is at most [`EnvelopeConfig::max_rc_fraction`] of
//!   the shorter LiDAR range.
//!
//! ```
//! use tunnel_executive::envelope::{min_sector_returns, SECTORS};
//! use tunnel_ipc::{LidarScan, Zeroed};
//! let mut scan = LidarScan::zeroed();
//! scan.geometry.beam_count = 16;
//! scan.geometry.range_max_m = 30.0;
//! scan.ranges_m[..16].fill(2.0);
//! assert_eq!(min_sector_returns(&scan), 1.0);
//! scan.ranges_m[..16 / SECTORS].fill(f32::NAN); // one sector blind
//! assert_eq!(min_sector_returns(&scan), 0.0);
//! ```

use tunnel_ipc::LidarScan;
use tunnel_tasks::key_error::KeyError;
pub use tunnel_tasks::raster::mean_wall_distance_m;

/// Sectors each LiDAR's field of view is divided into (45° of a 360° LiDAR).
pub const SECTORS: usize = 8;

/// `[envelope]`: the bounds of the scans the executive flies on.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvelopeConfig {
    /// Least fraction of returns in every sector of each LiDAR (0–1].
    pub min_sector_returns: f32,
    /// Largest RMS residual of the geometric fit, m.
    pub max_residual_m: f32,
    /// Least share of the usable points the geometric fit keeps (0–1]: the
    /// rest lie off the section's circle (an opening, an obstacle).
    pub min_inlier_fraction: f32,
    /// Least fraction of the points inside the CNN's image window (0–1].
    pub min_in_window: f32,
    /// Largest tunnel radius ([`mean_wall_distance_m`]) the CNN is trusted
    /// in, m: it was trained in tunnels of radius 1–5 m, and a wider one's
    /// scan is drawn shrunk to `cnn_shrink_above_m`.
    pub max_cnn_radius_m: f32,
    /// Tunnel radius ([`mean_wall_distance_m`]) above which the CNN's image
    /// is drawn shrunk to a tunnel of this radius, m
    /// ([`tunnel_tasks::raster::shrink_factor`]).
    pub cnn_shrink_above_m: f32,
    /// Largest tunnel radius ([`mean_wall_distance_m`]) the geometric
    /// estimator is trusted in, m: 15 m (its cut) / √2.
    pub max_geometric_radius_m: f32,
    /// Largest rc as a fraction of the shorter LiDAR's `range_max_m` (0–1].
    pub max_rc_fraction: f32,
}

impl Default for EnvelopeConfig {
    fn default() -> Self {
        Self {
            min_sector_returns: 0.5,
            max_residual_m: 0.5,
            min_inlier_fraction: 0.5,
            min_in_window: 0.9,
            max_cnn_radius_m: 10.0,
            cnn_shrink_above_m: tunnel_tasks::raster::CNN_SHRINK_ABOVE_M,
            max_geometric_radius_m: 10.0,
            max_rc_fraction: 0.5,
        }
    }
}

impl EnvelopeConfig {
    /// Both rings of a scan whose worst sector held `min_sector_returns` of
    /// its returns are whole (a blind or implausible LiDAR leaves 0).
    pub fn rings_whole(&self, min_sector_returns: f32) -> bool {
        min_sector_returns >= self.min_sector_returns
    }

    /// Checks every bound is in range.
    pub fn validate(&self) -> Result<(), KeyError> {
        let fraction = |v: f32| v > 0.0 && v <= 1.0;
        let checks = [
            (
                "min_sector_returns",
                fraction(self.min_sector_returns),
                "must be a fraction in (0, 1]",
            ),
            (
                "max_residual_m",
                self.max_residual_m > 0.0 && self.max_residual_m <= 1.0,
                "must be a length in (0, 1] m",
            ),
            (
                "min_inlier_fraction",
                fraction(self.min_inlier_fraction),
                "must be a fraction in (0, 1]",
            ),
            (
                "min_in_window",
                fraction(self.min_in_window),
                "must be a fraction in (0, 1]",
            ),
            (
                "max_cnn_radius_m",
                self.max_cnn_radius_m > 0.0 && self.max_cnn_radius_m <= 20.0,
                "must be a radius in (0, 20] m (a 45° ring reaches r·√2, a LiDAR about 30 m)",
            ),
            (
                "cnn_shrink_above_m",
                tunnel_tasks::raster::CNN_SHRINK_RANGE_M.contains(&self.cnn_shrink_above_m),
                "must be a radius in [1, 7.5] m (the CNN was trained from 1 m; the image \
                 window's half height is 7.5 m)",
            ),
            (
                "max_geometric_radius_m",
                self.max_geometric_radius_m > 0.0 && self.max_geometric_radius_m <= 10.6,
                "must be a radius in (0, 10.6] m (the estimator ignores points beyond 15 m)",
            ),
            (
                "max_rc_fraction",
                fraction(self.max_rc_fraction),
                "must be a fraction in (0, 1]",
            ),
        ];
        match checks.into_iter().find(|(_, ok, _)| !ok) {
            Some((key, _, why)) => Err(KeyError::new("envelope", key, why)),
            None => Ok(()),
        }
    }
}

/// The fraction of returns in the worst of the [`SECTORS`] sectors of the
/// scan's declared beams (0 for a scan with fewer beams than sectors).
pub fn min_sector_returns(scan: &LidarScan) -> f32 {
    let ranges = scan.ranges();
    let per_sector = ranges.len() / SECTORS;
    if per_sector == 0 {
        return 0.0;
    }
    ranges
        .chunks(per_sector)
        .take(SECTORS)
        .map(|sector| {
            let returns = sector.iter().filter(|&&r| scan.is_return(r)).count();
            returns as f32 / sector.len() as f32
        })
        .fold(1.0, f32::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tunnel_ipc::Zeroed;

    fn scan(beams: u32, range_m: f32) -> LidarScan {
        let mut s = LidarScan::zeroed();
        s.geometry.beam_count = beams;
        s.geometry.range_min_m = 0.1;
        s.geometry.range_max_m = 30.0;
        s.ranges_m[..beams as usize].fill(range_m);
        s
    }

    #[test]
    fn the_worst_sector_decides() {
        let mut s = scan(360, 3.0);
        assert_eq!(min_sector_returns(&s), 1.0);
        // Half of the rear sector (the last 45 beams) without a return.
        s.ranges_m[315..337].fill(f32::NAN);
        let f = min_sector_returns(&s);
        assert!((f - 23.0 / 45.0).abs() < 1e-6, "{f}");
        // A reading at range_max is no return.
        s.ranges_m[..45].fill(30.0);
        assert_eq!(min_sector_returns(&s), 0.0);
    }

    #[test]
    fn beams_that_do_not_divide_evenly_are_still_judged() {
        // 1081 beams: 8 sectors of 135, the last beam is left out.
        let mut s = scan(1081, 3.0);
        s.ranges_m[945..1080].fill(f32::NAN);
        assert_eq!(min_sector_returns(&s), 0.0);
        assert_eq!(
            min_sector_returns(&scan(4, 3.0)),
            0.0,
            "fewer beams than sectors"
        );
        assert_eq!(min_sector_returns(&scan(0, 3.0)), 0.0);
    }

    #[test]
    fn config_errors_name_the_key() {
        assert!(EnvelopeConfig::default().validate().is_ok());
        let bad = EnvelopeConfig {
            max_residual_m: f32::NAN,
            ..EnvelopeConfig::default()
        };
        assert_eq!(bad.validate().unwrap_err().key, "max_residual_m");
        let bad = EnvelopeConfig {
            min_sector_returns: 0.0,
            ..EnvelopeConfig::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .starts_with("envelope.min_sector_returns")
        );
    }
}
