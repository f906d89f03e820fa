//! The multi-scan ψd estimate: a Kalman filter over scans that propagates ψd
//! with the gyro between them and fuses each scan's CNN and geometric ψd with
//! their uncertainties. The paper steers on each scan's ψd alone; this step is
//! the executive's own addition.
//!
//! The filter keeps the tunnel axis' heading in the gyro's yaw frame,
//! h = ψgyro − ψd (ψd is the nose left of the axis, as in [`crate::forward`]),
//! and its rate ḣ (a bend flown at speed v with radius R turns it at v/R):
//!
//! - **Predict** over the time between scans: h += ḣ·Δt, with white noise of
//!   density `heading_noise` on h (the gyro's drift) and `turn_rate_noise` on
//!   ḣ (the tunnel's curvature changing).
//! - **Update** with each scan's measurements, z = ψgyro − ψd(estimator), each
//!   with its own standard deviation (the geometric one's grows with its fit's
//!   residual). An innovation beyond `gate_sigmas`
//!   standard deviations of its prediction is refused (a scan that sees a
//!   gallery mouth, a CNN off its training set).
//! - **Restart** from the scan's measurements when every measurement offered
//!   has been refused for `restart_after_scans` scans in a row: the tunnel
//!   itself went elsewhere (a branch taken).
//!
//! ψd = ψgyro − h follows the gyro between scans and through scans without a
//! measurement; the estimate is given while its standard deviation is at most
//! `max_sigma_rad`.
//!
//! ```
//! use tunnel_tasks::multi_scan::{GeometricPsi, MultiScanConfig, MultiScanPsi};
//! let mut f = MultiScanPsi::new(MultiScanConfig::default());
//! // Noisy scans of ψd = 0.1 rad, gyro yaw 0.
//! for k in 0..200 {
//!     let noise = if k % 2 == 0 { 0.03 } else { -0.03 };
//!     let geometric = GeometricPsi { psi_d_rad: 0.1 - noise, residual_m: 0.02 };
//!     f.step(0.025, 0.0, Some(0.1 + noise), Some(geometric));
//! }
//! let e = f.estimate(0.0).unwrap();
//! assert!((e.psi_d_rad - 0.1).abs() < 0.005);
//! // The UAV yaws 0.2 rad left before the next scan: ψd follows the gyro.
//! assert!((f.estimate(0.2).unwrap().psi_d_rad - 0.3).abs() < 0.005);
//! ```

use crate::angle::{wrap_pi, wrap_pi_f64};
use crate::key_error::{KeyError, within};

/// Uncertainties and bounds of [`MultiScanPsi`] (`[multi_scan]`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MultiScanConfig {
    /// Standard deviation of one scan's CNN ψd, rad.
    pub cnn_sigma_rad: f32,
    /// Standard deviation of one scan's geometric ψd on a close fit, rad.
    pub geometric_sigma_rad: f32,
    /// Growth of that standard deviation with the fit's RMS residual, rad
    /// per m: σ² = `geometric_sigma_rad`² + (this · residual)² (rough walls
    /// that the circle does not fit tilt it).
    pub geometric_sigma_per_residual: f32,
    /// Noise density on the axis heading h, rad/√s (the gyro's drift).
    pub heading_noise: f32,
    /// Noise density on its rate ḣ, rad/s/√s (the tunnel's curvature
    /// changing as it is flown).
    pub turn_rate_noise: f32,
    /// A measurement farther than this many standard deviations of the
    /// innovation from its prediction is refused.
    pub gate_sigmas: f32,
    /// Scans in a row whose every measurement was refused after which the
    /// filter starts again from the scan's measurements.
    pub restart_after_scans: u32,
    /// The estimate is given while its standard deviation is at most this, rad.
    pub max_sigma_rad: f32,
}

impl Default for MultiScanConfig {
    fn default() -> Self {
        Self {
            cnn_sigma_rad: 0.035,
            geometric_sigma_rad: 0.025,
            geometric_sigma_per_residual: 0.35,
            heading_noise: 0.005,
            turn_rate_noise: 0.3,
            gate_sigmas: 4.0,
            restart_after_scans: 12,
            max_sigma_rad: 0.1,
        }
    }
}

impl MultiScanConfig {
    /// Checks the bounds: the sigmas within [0.001, 0.5] rad,
    /// `geometric_sigma_per_residual` within [0, 100] rad/m, the noise
    /// densities within [0, 10], `gate_sigmas` within [1, 20],
    /// `restart_after_scans` within [1, 1000].
    pub fn validate(&self) -> Result<(), KeyError> {
        let err = |key, why| Err(KeyError::new("multi_scan", key, why));
        for (key, v) in [
            ("cnn_sigma_rad", self.cnn_sigma_rad),
            ("geometric_sigma_rad", self.geometric_sigma_rad),
            ("max_sigma_rad", self.max_sigma_rad),
        ] {
            if !within(v, 1e-3, 0.5) {
                return err(key, "must be within [0.001, 0.5] rad");
            }
        }
        if !within(self.geometric_sigma_per_residual, 0.0, 100.0) {
            return err(
                "geometric_sigma_per_residual",
                "must be within [0, 100] rad/m",
            );
        }
        if !within(self.heading_noise, 0.0, 10.0) {
            return err("heading_noise", "must be within [0, 10] rad/√s");
        }
        if !within(self.turn_rate_noise, 0.0, 10.0) {
            return err("turn_rate_noise", "must be within [0, 10] rad/s/√s");
        }
        if !within(self.gate_sigmas, 1.0, 20.0) {
            return err("gate_sigmas", "must be within [1, 20]");
        }
        if !(1..=1000).contains(&self.restart_after_scans) {
            return err("restart_after_scans", "must be within [1, 1000]");
        }
        Ok(())
    }
}

/// The multi-scan ψd of one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MultiScanEstimate {
    /// ψd, rad.
    pub psi_d_rad: f32,
    /// Its standard deviation, rad.
    pub sigma_rad: f32,
}

/// One scan's geometric ψd and how closely its circle fitted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometricPsi {
    /// ψd, rad.
    pub psi_d_rad: f32,
    /// RMS residual of the fit, m.
    pub residual_m: f32,
}

/// What one scan's measurements did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ScanUse {
    /// Measurements taken into the estimate.
    pub taken: u8,
    /// Measurements refused by the gate.
    pub refused: u8,
    /// The filter started again from this scan.
    pub restarted: bool,
}

/// The filter: the axis heading h and its rate ḣ in the gyro's yaw frame,
/// with their covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MultiScanPsi {
    config: MultiScanConfig,
    /// (h rad, ḣ rad/s), None before the first measurement.
    state: Option<(f64, f64)>,
    /// Covariance of (h, ḣ).
    p: [[f64; 2]; 2],
    /// Scans in a row whose every measurement was refused.
    refused_scans: u32,
}

/// Standard deviation of ḣ when the filter starts, rad/s.
const START_TURN_RATE_SIGMA_RADPS: f64 = 0.3;

impl MultiScanPsi {
    /// A filter with no estimate yet.
    pub fn new(config: MultiScanConfig) -> Self {
        Self {
            config,
            state: None,
            p: [[0.0; 2]; 2],
            refused_scans: 0,
        }
    }

    /// Forgets the estimate (the gyro's yaw frame started again).
    pub fn reset(&mut self) {
        *self = Self::new(self.config);
    }

    /// One scan `dt_s` after the previous one, at gyro yaw `gyro_yaw_rad`,
    /// with the scan's CNN ψd and geometric fit where they are valid.
    pub fn step(
        &mut self,
        dt_s: f32,
        gyro_yaw_rad: f32,
        cnn_rad: Option<f32>,
        geometric: Option<GeometricPsi>,
    ) -> ScanUse {
        if !gyro_yaw_rad.is_finite() {
            return ScanUse::default();
        }
        self.predict(dt_s);
        let c = &self.config;
        let z = [
            cnn_rad.map(|v| (v, c.cnn_sigma_rad)),
            geometric.map(|g| (g.psi_d_rad, self.geometric_sigma_rad(g.residual_m))),
        ]
        .map(|m| {
            m.filter(|(v, s)| v.is_finite() && s.is_finite())
                .map(|(v, s)| (f64::from(wrap_pi(gyro_yaw_rad - v)), f64::from(s)))
        });
        let mut used = ScanUse::default();
        for (z_rad, sigma_rad) in z.iter().flatten().copied() {
            if self.update(z_rad, sigma_rad) {
                used.taken += 1;
            } else {
                used.refused += 1;
            }
        }
        if used.taken > 0 || used.refused == 0 {
            self.refused_scans = 0;
        } else {
            self.refused_scans = self.refused_scans.saturating_add(1);
            if self.refused_scans >= self.config.restart_after_scans {
                self.reset();
                for (z_rad, sigma_rad) in z.iter().flatten().copied() {
                    self.update(z_rad, sigma_rad);
                }
                used.restarted = true;
            }
        }
        used
    }

    /// ψd at gyro yaw `gyro_yaw_rad`, while the estimate is close enough.
    pub fn estimate(&self, gyro_yaw_rad: f32) -> Option<MultiScanEstimate> {
        let (h, _) = self.state?;
        let sigma_rad = self.p[0][0].sqrt() as f32;
        (gyro_yaw_rad.is_finite() && sigma_rad <= self.config.max_sigma_rad).then(|| {
            MultiScanEstimate {
                psi_d_rad: wrap_pi(gyro_yaw_rad - h as f32),
                sigma_rad,
            }
        })
    }

    /// The standard deviation of a geometric ψd whose fit left an RMS
    /// residual of `residual_m`, rad.
    pub fn geometric_sigma_rad(&self, residual_m: f32) -> f32 {
        let c = &self.config;
        c.geometric_sigma_rad
            .hypot(c.geometric_sigma_per_residual * residual_m.max(0.0))
    }

    /// Moves (h, ḣ) and their covariance `dt_s` on (a non-finite or negative
    /// time counts as none).
    fn predict(&mut self, dt_s: f32) {
        let Some((h, rate)) = self.state else {
            return;
        };
        let dt = if dt_s.is_finite() {
            f64::from(dt_s.max(0.0))
        } else {
            0.0
        };
        let qh = f64::from(self.config.heading_noise).powi(2);
        let qr = f64::from(self.config.turn_rate_noise).powi(2);
        let [[p00, p01], [_, p11]] = self.p;
        // P ← F P Fᵀ + Q with F = [[1, Δt], [0, 1]] and Q of white noise on h
        // and on ḣ.
        let n00 = p00 + 2.0 * dt * p01 + dt * dt * p11 + qh * dt + qr * dt.powi(3) / 3.0;
        let n01 = p01 + dt * p11 + qr * dt * dt / 2.0;
        let n11 = p11 + qr * dt;
        self.p = [[n00, n01], [n01, n11]];
        self.state = Some((wrap_pi_f64(h + rate * dt), rate));
    }

    /// Takes the measurement `z_rad` of h with standard deviation
    /// `sigma_rad`, or refuses it at the gate (false). The first one starts
    /// the filter.
    fn update(&mut self, z_rad: f64, sigma_rad: f64) -> bool {
        let r = sigma_rad * sigma_rad;
        let Some((h, rate)) = self.state else {
            self.state = Some((z_rad, 0.0));
            self.p = [[r, 0.0], [0.0, START_TURN_RATE_SIGMA_RADPS.powi(2)]];
            return true;
        };
        let [[p00, p01], [_, p11]] = self.p;
        let s = p00 + r;
        let nu = wrap_pi_f64(z_rad - h);
        if nu * nu > f64::from(self.config.gate_sigmas).powi(2) * s {
            return false;
        }
        let (k0, k1) = (p00 / s, p01 / s);
        self.state = Some((wrap_pi_f64(h + k0 * nu), rate + k1 * nu));
        let n00 = (1.0 - k0) * p00;
        let n01 = (1.0 - k0) * p01;
        let n11 = p11 - k1 * p01;
        self.p = [[n00, n01], [n01, n11]];
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT_S: f32 = 0.025;

    fn filter() -> MultiScanPsi {
        MultiScanPsi::new(MultiScanConfig::default())
    }

    /// A geometric ψd of a close fit (2 cm residual).
    fn geo(psi_d_rad: f32) -> Option<GeometricPsi> {
        Some(GeometricPsi {
            psi_d_rad,
            residual_m: 0.02,
        })
    }

    /// A deterministic spread of ±`amp_rad` (no RNG in the frame crate).
    fn noise(k: u32, amp_rad: f32) -> f32 {
        amp_rad * (((k * 7919) % 101) as f32 / 50.0 - 1.0)
    }

    #[test]
    fn no_estimate_before_a_measurement_nor_without_a_gyro_yaw() {
        let mut f = filter();
        assert_eq!(f.estimate(0.0), None);
        assert_eq!(f.step(DT_S, 0.0, None, None), ScanUse::default());
        assert_eq!(f.estimate(0.0), None);
        assert_eq!(f.step(DT_S, f32::NAN, Some(0.1), None).taken, 0);
        assert_eq!(f.estimate(0.0), None);
        f.step(DT_S, 0.0, Some(f32::NAN), geo(0.1));
        assert!((f.estimate(0.0).unwrap().psi_d_rad - 0.1).abs() < 1e-6);
        assert_eq!(f.estimate(f32::NAN), None);
    }

    #[test]
    fn fusing_scans_beats_either_estimator_alone() {
        let mut f = filter();
        let (mut sq, mut sq_cnn) = (0.0f32, 0.0f32);
        for k in 0..400 {
            let cnn = 0.05 + noise(k, 0.05);
            f.step(DT_S, 0.0, Some(cnn), geo(0.05 + noise(k + 13, 0.03)));
            if k >= 100 {
                sq += (f.estimate(0.0).unwrap().psi_d_rad - 0.05).powi(2);
                sq_cnn += (cnn - 0.05).powi(2);
            }
        }
        assert!(sq < 0.1 * sq_cnn, "filter {sq} against the CNN's {sq_cnn}");
    }

    #[test]
    fn a_bend_is_followed_without_lag_and_the_gyro_carries_psi_through_a_gap() {
        // The axis turns at 0.3 rad/s (3 m/s in a 10 m bend); the UAV turns
        // with it and holds ψd = 0.05.
        let mut f = filter();
        let axis = |k: u32| 0.3 * DT_S * k as f32;
        let mut worst = 0.0f32;
        for k in 0..400 {
            let y = axis(k) + 0.05;
            let m = 0.05 + noise(k, 0.02);
            f.step(DT_S, y, Some(m), geo(m));
            if k >= 150 {
                worst = worst.max((f.estimate(y).unwrap().psi_d_rad - 0.05).abs());
            }
        }
        assert!(worst < 0.01, "lag {worst} rad");
        // 10 scans without a measurement while the UAV yaws 0.1 rad off the
        // bend: ψd follows the gyro and the turn rate.
        let mut y = 0.0;
        for k in 400..410 {
            y = axis(k) + 0.05 + 0.01 * (k - 399) as f32;
            f.step(DT_S, y, None, None);
        }
        // (Steering on the last measurement instead would be 0.1 rad off.)
        let e = f.estimate(y).unwrap();
        let off = (e.psi_d_rad - 0.15).abs();
        assert!(off < 0.03 && off < 2.0 * e.sigma_rad, "{e:?}");
    }

    #[test]
    fn a_gallery_mouth_s_outlier_is_refused_and_a_persisting_turn_restarts() {
        let mut f = filter();
        for k in 0..100 {
            f.step(DT_S, 0.0, Some(noise(k, 0.02)), geo(noise(k + 5, 0.01)));
        }
        // One scan whose geometric ψd points 0.6 rad off: refused.
        let u = f.step(DT_S, 0.0, Some(0.0), geo(0.6));
        assert_eq!((u.taken, u.refused, u.restarted), (1, 1, false));
        assert!(f.estimate(0.0).unwrap().psi_d_rad.abs() < 0.01);
        // Both say 0.8 rad from now on (a branch taken): refused until the
        // restart, then taken.
        let n = MultiScanConfig::default().restart_after_scans;
        for _ in 1..n {
            assert!(!f.step(DT_S, 0.0, Some(0.8), geo(0.8)).restarted);
        }
        assert!(f.estimate(0.0).unwrap().psi_d_rad.abs() < 0.01);
        assert!(f.step(DT_S, 0.0, Some(0.8), geo(0.8)).restarted);
        assert!((f.estimate(0.0).unwrap().psi_d_rad - 0.8).abs() < 0.01);
    }

    #[test]
    fn without_measurements_the_estimate_expires() {
        let mut f = filter();
        f.step(DT_S, 0.0, Some(0.0), geo(0.0));
        let mut scans = 0;
        while f.estimate(0.0).is_some() && scans < 10_000 {
            f.step(DT_S, 0.0, None, None);
            scans += 1;
        }
        // σ grows past max_sigma_rad within seconds, not at once.
        assert!((10..400).contains(&scans), "{scans} scans");
        f.reset();
        assert_eq!(f.estimate(0.0), None);
    }

    #[test]
    fn the_heading_wraps_at_pi() {
        let mut f = filter();
        for k in 0..200 {
            let y = if k % 2 == 0 { 3.1 } else { -3.1 };
            f.step(DT_S, y, Some(0.0), None);
        }
        let e = f.estimate(3.1).unwrap();
        assert!(e.psi_d_rad.abs() < 0.1, "{e:?}");
    }

    #[test]
    fn a_rough_fit_counts_for_less() {
        let f = filter();
        let c = MultiScanConfig::default();
        assert!((f.geometric_sigma_rad(0.0) - c.geometric_sigma_rad).abs() < 1e-7);
        assert!(f.geometric_sigma_rad(0.25) > 3.0 * c.geometric_sigma_rad);
        // The same wrong geometric ψd moves the estimate less from a rough fit.
        let moved = |residual_m| {
            let mut f = filter();
            for _ in 0..100 {
                f.step(DT_S, 0.0, Some(0.0), geo(0.0));
            }
            let g = GeometricPsi {
                psi_d_rad: 0.05,
                residual_m,
            };
            f.step(DT_S, 0.0, Some(0.0), Some(g));
            f.estimate(0.0).unwrap().psi_d_rad
        };
        assert!(
            moved(0.25) < 0.3 * moved(0.02),
            "{} {}",
            moved(0.25),
            moved(0.02)
        );
    }

    #[test]
    fn bad_bounds_are_named() {
        let bad = MultiScanConfig {
            gate_sigmas: 0.5,
            ..MultiScanConfig::default()
        };
        assert_eq!(bad.validate().unwrap_err().key, "gate_sigmas");
        let bad = MultiScanConfig {
            cnn_sigma_rad: f32::NAN,
            ..MultiScanConfig::default()
        };
        assert_eq!(bad.validate().unwrap_err().key, "cnn_sigma_rad");
        assert!(MultiScanConfig::default().validate().is_ok());
    }
}
