//! The geometric task: points → ψd by the geometric estimator
//! (`tunnel_models::geometric`), then the choice of the ψd the frame steers
//! on (CNN, geometric, the multi-scan estimate of the two or truth, with the
//! CNN's fallback).
//!
//! The geometric ψd is valid only inside its envelope ([`crate::envelope`]):
//! both rings whole, a tunnel no wider than `max_geometric_radius_m`, a fit
//! that keeps at least `min_inlier_fraction` of the points and an RMS
//! residual of those of at most `max_residual_m`.

use super::{Build, FrameTask, Step};
use crate::angle::wrap_pi;
use crate::config::Estimator;
use crate::envelope::EnvelopeConfig;
use crate::fallback::Fallback;
use crate::frame_error::FrameError;
use crate::task::Estimate;
use tunnel_ipc::PsiSource;
use tunnel_models::GeometricYaw;
use tunnel_models::geometric::GeometricConfig;
use tunnel_tasks::multi_scan::{GeometricPsi, MultiScanPsi};

/// Points → ψd(geometric) and the ψd to steer on, in frames with a new scan.
pub struct GeometricTask {
    geometric: GeometricYaw,
    wanted: bool,
    estimator: Estimator,
    cross_check: bool,
    disagree_rad: f32,
    envelope: EnvelopeConfig,
    fallback: Fallback,
    multi_scan: MultiScanPsi,
}

impl FrameTask for GeometricTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        let c = b.config;
        Ok(Self {
            geometric: GeometricYaw::new(GeometricConfig::default()),
            wanted: c.estimator.uses_geometric(),
            estimator: c.estimator.primary,
            cross_check: c.estimator.cross_check,
            disagree_rad: c.health.disagree_rad,
            envelope: c.envelope,
            fallback: Fallback::new(c.health.recovery_frames),
            multi_scan: MultiScanPsi::new(c.multi_scan),
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        let d = &mut *step.data;
        if self.wanted {
            let e = &mut d.estimate;
            match self.geometric.estimate(d.cloud.top(), d.cloud.bottom()) {
                Ok(g) => {
                    e.psi_geometric_rad = wrap_pi(g.psi_d_rad);
                    e.geometric_residual_m = g.residual_m;
                    e.geometric_inlier_fraction = g.inlier_fraction;
                }
                Err(_) => {
                    e.psi_geometric_rad = f32::NAN;
                    e.geometric_residual_m = f32::NAN;
                    e.geometric_inlier_fraction = f32::NAN;
                }
            }
            self.judge(e);
        }
        if self.estimator == Estimator::MultiScan {
            if d.gyro_yaw_restarted {
                self.multi_scan.reset();
            }
            self.fuse(&d.estimate, d.scan_gap_s);
        }
        self.select_psi(&mut d.estimate, step.input.truth_psi_rad);
    }
}

impl GeometricTask {
    /// Marks the geometric ψd valid inside its envelope.
    fn judge(&self, e: &mut Estimate) {
        let v = &self.envelope;
        e.geometric_valid = e.psi_geometric_rad.is_finite()
            && e.geometric_residual_m <= v.max_residual_m
            && e.geometric_inlier_fraction >= v.min_inlier_fraction
            && v.rings_whole(e.min_sector_returns)
            && e.wall_distance_m <= v.max_geometric_radius_m;
    }

    /// Takes this scan's valid estimates into the multi-scan estimate.
    fn fuse(&mut self, e: &Estimate, scan_gap_s: f32) {
        let cnn = e.cnn_valid.then_some(e.psi_cnn_rad);
        let geometric = e.geometric_valid.then_some(GeometricPsi {
            psi_d_rad: e.psi_geometric_rad,
            residual_m: e.geometric_residual_m,
        });
        self.multi_scan
            .step(scan_gap_s, e.attitude.gyro_yaw_rad, cnn, geometric);
    }

    /// Chooses the ψd this frame steers on, from the valid estimates only.
    /// The CNN, cross-checked, gives way to the geometric estimate while the
    /// two disagree by more than the watchdog's `disagree_rad` and for
    /// `recovery_frames` perception frames after (the watchdog flies Degraded
    /// meanwhile): a CNN can be confidently wrong (weights that do not fit, a
    /// tunnel unlike its training set), where the geometric fit of this very
    /// scan is checked by its residual. When only one of the two is valid the
    /// frame steers on it and is outside the envelope (Degraded); when none
    /// is, ψd is NaN (Hover). The multi-scan estimate steers while it is close
    /// enough and the scan's rings are whole, and is outside the envelope in a
    /// scan that lacks either estimate, as the cross-checked CNN is.
    fn select_psi(&mut self, e: &mut Estimate, truth: Option<f32>) {
        let (cnn, geo) = (e.cnn_valid, e.geometric_valid && self.cross_check);
        e.disagreement_rad = if cnn && geo {
            wrap_pi(e.psi_cnn_rad - e.psi_geometric_rad).abs()
        } else {
            f32::NAN
        };
        // NaN (nothing to compare) is no disagreement.
        let disagree = e.disagreement_rad > self.disagree_rad;
        let fall_back = self.fallback.update(disagree) && geo;
        let (psi, source) = match self.estimator {
            Estimator::Cnn if cnn && !fall_back => {
                e.outside_envelope |= self.cross_check && !geo;
                (e.psi_cnn_rad, PsiSource::Cnn)
            }
            Estimator::Cnn if geo => {
                e.outside_envelope |= !cnn;
                (e.psi_geometric_rad, PsiSource::Geometric)
            }
            Estimator::Cnn => {
                e.outside_envelope = true;
                (f32::NAN, PsiSource::None)
            }
            Estimator::Geometric if e.geometric_valid => {
                (e.psi_geometric_rad, PsiSource::Geometric)
            }
            Estimator::Geometric => {
                e.outside_envelope = true;
                (f32::NAN, PsiSource::None)
            }
            Estimator::Truth => (truth.unwrap_or(f32::NAN), PsiSource::Truth),
            Estimator::MultiScan => {
                // As the cross-checked CNN: a scan that lacks either
                // estimate is outside the envelope (with neither, the
                // estimate runs on the gyro alone, but only through a scan of
                // both whole, plausible rings: a blind LiDAR hovers).
                e.outside_envelope |= !(e.cnn_valid && e.geometric_valid);
                let whole = self.envelope.rings_whole(e.min_sector_returns);
                self.multi_scan
                    .estimate(e.attitude.gyro_yaw_rad)
                    .filter(|_| whole)
                    .map_or((f32::NAN, PsiSource::None), |m| {
                        (m.psi_d_rad, PsiSource::MultiScan)
                    })
            }
        };
        e.psi_d_rad = psi;
        e.psi_source = if psi.is_finite() {
            source
        } else {
            PsiSource::None
        };
        if !psi.is_finite() {
            e.psi_missing = e.valid;
            e.valid = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::task::{Build, FrameData};

    fn task(estimator: Estimator, cross_check: bool) -> GeometricTask {
        let mut config = Config::default();
        config.set_estimator(estimator);
        config.estimator.cross_check = cross_check;
        GeometricTask::new(&mut Build::new(&config, None)).expect("geometric task")
    }

    /// A perception result with ψd(CNN) = 0.1 and ψd(geometric) = 0.12.
    fn estimate(cnn_valid: bool, geometric_valid: bool) -> Estimate {
        let mut data = FrameData::new(&Config::default());
        data.start_perception(0);
        let mut e = data.estimate;
        e.psi_cnn_rad = if cnn_valid { 0.1 } else { f32::NAN };
        e.psi_geometric_rad = 0.12;
        e.cnn_valid = cnn_valid;
        e.geometric_valid = geometric_valid;
        e
    }

    #[test]
    fn the_frame_steers_on_a_valid_estimate_and_says_when_one_is_missing() {
        use PsiSource::{Cnn, Geometric, None};
        // (primary, cross-check, CNN valid, geometric valid) →
        // (source, outside the envelope, estimate valid).
        let cases = [
            (Estimator::Cnn, true, true, true, Cnn, false, true),
            (Estimator::Cnn, true, true, false, Cnn, true, true),
            (Estimator::Cnn, true, false, true, Geometric, true, true),
            (Estimator::Cnn, true, false, false, None, true, false),
            (Estimator::Cnn, false, true, false, Cnn, false, true),
            (Estimator::Cnn, false, false, true, None, true, false),
            (
                Estimator::Geometric,
                false,
                false,
                true,
                Geometric,
                false,
                true,
            ),
            (Estimator::Geometric, false, false, false, None, true, false),
        ];
        for (primary, cross, cnn, geo, source, outside, valid) in cases {
            let mut t = task(primary, cross);
            let mut e = estimate(cnn, geo);
            t.select_psi(&mut e, Option::None);
            let case = format!("{primary:?} cross={cross} cnn={cnn} geo={geo}");
            assert_eq!(e.psi_source, source, "{case}");
            assert_eq!(e.outside_envelope, outside, "{case}");
            assert_eq!(e.valid, valid, "{case}");
            assert_eq!(e.psi_d_rad.is_finite(), valid, "{case}");
        }
    }

    #[test]
    fn an_invalid_fit_is_never_taken_as_the_cnn_s_fallback() {
        let mut t = task(Estimator::Cnn, true);
        // Disagreeing by 0.9 rad, but the geometric fit is out of its
        // envelope: the CNN flies, Degraded (outside the envelope).
        let mut e = estimate(true, false);
        e.psi_geometric_rad = 1.0;
        t.select_psi(&mut e, None);
        assert_eq!((e.psi_source, e.outside_envelope), (PsiSource::Cnn, true));
        // Valid and disagreeing: the geometric estimate takes over.
        let mut e = estimate(true, true);
        e.psi_geometric_rad = 1.0;
        t.select_psi(&mut e, None);
        assert_eq!(
            (e.psi_source, e.outside_envelope),
            (PsiSource::Geometric, false)
        );
    }

    #[test]
    fn the_multi_scan_estimate_steers_and_carries_through_scans_without_an_estimate() {
        let mut t = task(Estimator::MultiScan, false);
        let mut e = estimate(true, true);
        e.geometric_residual_m = 0.02;
        e.min_sector_returns = 1.0;
        for _ in 0..40 {
            t.fuse(&e, 0.025);
        }
        t.select_psi(&mut e, None);
        assert_eq!(e.psi_source, PsiSource::MultiScan);
        assert!((e.psi_d_rad - 0.11).abs() < 0.015, "{e:?}");
        assert!(!e.outside_envelope && e.valid);
        // A scan of whole rings with neither estimate valid: ψd from the
        // gyro, Degraded.
        let mut e = estimate(false, false);
        e.min_sector_returns = 1.0;
        t.fuse(&e, 0.025);
        t.select_psi(&mut e, None);
        assert_eq!(e.psi_source, PsiSource::MultiScan);
        assert!(e.outside_envelope && e.valid);
        // The same with a blind LiDAR: Hover.
        let mut blind = estimate(false, false);
        t.select_psi(&mut blind, None);
        assert_eq!(blind.psi_source, PsiSource::None);
        assert!(!blind.valid);
        // Long without any: the estimate expires, Hover.
        for _ in 0..400 {
            t.fuse(&e, 0.025);
        }
        t.select_psi(&mut e, None);
        assert_eq!(e.psi_source, PsiSource::None);
        assert!(!e.valid && e.psi_missing);
    }

    #[test]
    fn the_fit_is_judged_by_residual_rings_and_tunnel_size() {
        let t = task(Estimator::Geometric, false);
        let v = EnvelopeConfig::default();
        let good = || {
            let mut e = estimate(false, false);
            e.geometric_residual_m = 0.01;
            e.geometric_inlier_fraction = 0.9;
            e.min_sector_returns = 1.0;
            e.wall_distance_m = 2.0;
            e
        };
        let mut e = good();
        t.judge(&mut e);
        assert!(e.geometric_valid);
        for bad in [
            Estimate {
                geometric_residual_m: v.max_residual_m * 1.01,
                ..good()
            },
            Estimate {
                geometric_residual_m: f32::NAN,
                ..good()
            },
            Estimate {
                geometric_inlier_fraction: v.min_inlier_fraction * 0.99,
                ..good()
            },
            Estimate {
                geometric_inlier_fraction: f32::NAN,
                ..good()
            },
            Estimate {
                min_sector_returns: v.min_sector_returns * 0.99,
                ..good()
            },
            Estimate {
                wall_distance_m: v.max_geometric_radius_m * 1.01,
                ..good()
            },
            Estimate {
                psi_geometric_rad: f32::NAN,
                ..good()
            },
        ] {
            let mut e = bad;
            t.judge(&mut e);
            assert!(!e.geometric_valid, "{e:?}");
        }
    }
}
