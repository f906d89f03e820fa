//! Fitting the CNN's output calibration ([`tunnel_models::calibration`]) on
//! poses of the training generator: the samples `tunnel dataset` would write
//! for a seed ([`crate::generate::dataset_tunnel_samples`]), never the paper
//! scenarios the evaluation flies through.
//!
//! The fit is of the forward model: the raw output `x` against the true ψd,
//! `x ≈ g(ψd)` with `g` odd and piecewise linear over knots in ψd, by least
//! squares on (|ψd|, sign(ψd)·x). Its inverse is the calibration, so the
//! calibrated estimate has slope 1 against ψd. (Fitting ψd against `x`
//! would give the conditional mean of ψd, whose slope against ψd is the
//! squared correlation, below 1 again.)
//!
//! ```
//! use tunnel_training::calibrate_yaw::fit_calibration;
//!
//! // An estimator that answers 0.6 ψd below 0.1 rad and follows ψd beyond.
//! let g = |t: f64| if t.abs() < 0.1 { 0.6 * t } else { t - 0.04 * t.signum() };
//! let pairs: Vec<(f64, f64)> = (-300..=300).map(|i| i as f64 * 0.002).map(|t| (t, g(t))).collect();
//! let cal = fit_calibration(&pairs, &[0.0, 0.1, 0.3, 0.6])?;
//! assert!((cal.apply(0.06) - 0.1).abs() < 1e-6);
//! # Ok::<(), tunnel_training::calibrate_yaw::FitError>(())
//! ```

use std::ops::RangeInclusive;

use rayon::prelude::*;
use tunnel_models::YawNet;
use tunnel_models::calibration::{Calibration, CalibrationError};
use tunnel_models::weights::{LoadedWeights, WeightsError};

use crate::generate::{DatasetSpec, GenerateDatasetError, dataset_tunnel_samples};

/// Knots of the forward fit in ψd, degrees: dense where flight keeps ψd
/// (|ψd| < 0.11 rad = 6.3°), to the ±30° of the evaluation. Poses beyond the
/// last knot are left out of the fit: toward the ±40° edge of the training
/// labels the network shrinks its answer because it never saw larger ones,
/// which no calibration should stretch (the last segment's slope continues
/// there).
pub const DEFAULT_KNOTS_DEG: [f64; 8] = [0.0, 2.0, 4.0, 6.3, 10.0, 15.0, 22.0, 30.0];

/// Roughness of the calibration poses' tunnels (peak wall displacement over
/// radius): the walls on which the network's slope near zero is its own. Up
/// to 0.2 it is flat at about 0.91; on rougher walls the wall errors outgrow
/// small ψd and raise it (1.03 at 0.35–0.4), so fitting over the training
/// set's whole 0–0.4 would average the two and leave smooth tunnels short
/// (docs/notebook/2026-12-24-cnn-slope.md).
pub const CALIBRATION_ROUGHNESS: RangeInclusive<f64> = 0.0..=0.2;

/// Errors of fitting a calibration.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The knots do not start at 0 and increase strictly, or are too few or many.
    #[error(
        "knots must start at 0° and increase strictly, 2 to {} of them",
        tunnel_models::calibration::MAX_KNOTS
    )]
    Knots,
    /// Too few poses between two knots to fit them.
    #[error("too few poses between the knots at {0:.2}° and {1:.2}° to fit the calibration")]
    Underdetermined(f64, f64),
    /// The fitted map is not a calibration the loader accepts (not monotone, ...).
    #[error("the fitted map is refused: {0}")]
    Refused(#[from] CalibrationError),
    /// A calibration pose could not be made.
    #[error(transparent)]
    Samples(#[from] GenerateDatasetError),
    /// The network could not be built.
    #[error(transparent)]
    Weights(#[from] WeightsError),
    /// The network could not be built on a worker thread (it could on the caller's).
    #[error("the network could not be built on a worker thread")]
    Worker,
}

/// Poses per knot segment below which the fit is refused.
const MIN_PER_SEGMENT: usize = 20;

/// Fits the calibration to (true ψd, raw output) pairs in radians, over the
/// knots `knots_rad` in ψd (0 first), with the pairs whose |ψd| is within the
/// last knot: the knots of the result are (g(k), k) for each knot k of the
/// forward fit `g` (see the module docs). Only the knot lists are set.
pub fn fit_calibration(pairs: &[(f64, f64)], knots_rad: &[f64]) -> Result<Calibration, FitError> {
    let n = knots_rad.len();
    if !(2..=tunnel_models::calibration::MAX_KNOTS).contains(&n)
        || knots_rad[0] != 0.0
        || knots_rad
            .windows(2)
            .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(FitError::Knots);
    }
    // Unknowns h[1..n] (h[0] = 0): g(u) = (1 − τ) h[i] + τ h[i+1] on segment
    // i, τ = (u − k[i]) / (k[i+1] − k[i]).
    let m = n - 1;
    let mut ata = vec![vec![0.0f64; m]; m];
    let mut atb = vec![0.0f64; m];
    let mut per_segment = vec![0usize; m];
    let within = |t: f64| t.abs() <= knots_rad[m];
    for &(t, x) in pairs
        .iter()
        .filter(|(t, x)| t.is_finite() && x.is_finite() && within(*t))
    {
        let u = t.abs();
        let v = if t < 0.0 { -x } else { x };
        let i = (0..m).find(|&i| u <= knots_rad[i + 1]).unwrap_or(m - 1);
        per_segment[i] += 1;
        let tau = (u - knots_rad[i]) / (knots_rad[i + 1] - knots_rad[i]);
        // Basis values on unknowns i (h[i], absent for i = 0) and i + 1.
        let terms = [(i.checked_sub(1), 1.0 - tau), (Some(i), tau)];
        for &(a, wa) in &terms {
            let Some(a) = a else { continue };
            atb[a] += wa * v;
            for &(b, wb) in &terms {
                if let Some(b) = b {
                    ata[a][b] += wa * wb;
                }
            }
        }
    }
    if let Some(i) = per_segment.iter().position(|&c| c < MIN_PER_SEGMENT) {
        return Err(FitError::Underdetermined(
            knots_rad[i].to_degrees(),
            knots_rad[i + 1].to_degrees(),
        ));
    }
    let h = solve(ata, atb).ok_or(FitError::Underdetermined(0.0, knots_rad[m].to_degrees()))?;
    let cal = Calibration {
        raw_rad: std::iter::once(0.0).chain(h).collect(),
        psi_rad: knots_rad.to_vec(),
        ..Default::default()
    };
    cal.check()?;
    Ok(cal)
}

/// Solves `a·x = b` (small, symmetric positive definite) by LU with partial
/// pivoting; None if singular.
fn solve(a: Vec<Vec<f64>>, b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    let m = nalgebra::DMatrix::from_fn(n, n, |i, j| a[i][j]);
    let x = m.lu().solve(&nalgebra::DVector::from_vec(b))?;
    x.iter()
        .all(|v| v.is_finite())
        .then(|| x.iter().copied().collect())
}

/// One calibration pose: the true ψd, the network's raw output (rad) and
/// the scan's tunnel radius as the executive measures it (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationPose {
    /// The true ψd, rad.
    pub psi_d_rad: f64,
    /// The raw network output, rad.
    pub raw_rad: f64,
    /// [`crate::yaw_samples::YawSample::wall_distance_m`], m.
    pub wall_distance_m: f64,
}

impl CalibrationPose {
    /// (true ψd, raw output), as [`fit_calibration`] takes them.
    pub fn pair(&self) -> (f64, f64) {
        (self.psi_d_rad, self.raw_rad)
    }
}

/// Every sample that `tunnel dataset` would write for `spec` as a
/// calibration pose of the network `weights`, tunnels in parallel;
/// `progress` is called with the samples each tunnel added.
pub fn calibration_poses(
    weights: &LoadedWeights,
    spec: &DatasetSpec,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<CalibrationPose>, FitError> {
    if spec.samples == 0 || spec.per_tunnel == 0 {
        return Err(GenerateDatasetError::Empty.into());
    }
    // Refused here with its reason rather than on a worker thread.
    drop(YawNet::new(weights)?);
    let tunnels = spec.samples.div_ceil(spec.per_tunnel);
    let per_tunnel: Vec<Result<Vec<CalibrationPose>, FitError>> = (0..tunnels)
        .into_par_iter()
        .map_init(
            || YawNet::new(weights).ok(),
            |net, t| {
                let net = net.as_mut().ok_or(FitError::Worker)?;
                let samples = dataset_tunnel_samples(spec, t)?;
                progress(samples.len() as u64);
                Ok(samples
                    .iter()
                    .map(|s| CalibrationPose {
                        psi_d_rad: f64::from(s.meta.psi_d_rad),
                        raw_rad: f64::from(net.infer_raw(&s.image)),
                        wall_distance_m: f64::from(s.wall_distance_m),
                    })
                    .collect())
            },
        )
        .collect();
    let mut pairs = Vec::with_capacity(spec.samples);
    for p in per_tunnel {
        pairs.extend(p?);
    }
    Ok(pairs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval_yaw::slope;

    /// A shrinking estimator with noise: 0.65 ψd near zero, ψd − 2° beyond
    /// 0.2 rad, joined linearly.
    fn shrunk(t: f64) -> f64 {
        let a = t.abs();
        let g = if a < 0.11 {
            0.65 * a
        } else if a < 0.2 {
            0.0715 + (a - 0.11) * (0.2 - 0.0349 - 0.0715) / 0.09
        } else {
            a - 0.0349
        };
        g.copysign(t)
    }

    fn noisy_pairs() -> Vec<(f64, f64)> {
        (0..20_000)
            .map(|i| {
                let t = -0.69 + 1.38 * (i as f64 * 0.618_033_988_7).fract();
                // Deterministic noise, independent of t, σ ≈ 1.5°.
                let n = 0.026 * ((i as f64 * 12.9898).sin() * 43_758.545).rem_euclid(1.0) - 0.013;
                (t, shrunk(t) + 2.0 * n)
            })
            .collect()
    }

    #[test]
    fn the_fit_restores_slope_one_near_zero_and_overall() {
        let pairs = noisy_pairs();
        let small = |p: &[(f64, f64)]| slope(p.iter().copied().filter(|(t, _)| t.abs() < 0.11));
        assert!((small(&pairs) - 0.65).abs() < 0.03, "raw {}", small(&pairs));
        let knots: Vec<f64> = DEFAULT_KNOTS_DEG.iter().map(|d| d.to_radians()).collect();
        let cal = fit_calibration(&pairs, &knots).unwrap();
        let fixed: Vec<(f64, f64)> = pairs.iter().map(|&(t, x)| (t, cal.apply(x))).collect();
        assert!(
            (small(&fixed) - 1.0).abs() < 0.05,
            "calibrated {}",
            small(&fixed)
        );
        assert!((slope(fixed.iter().copied()) - 1.0).abs() < 0.05);
        assert!(
            (cal.slope_at_zero() - 1.0 / 0.65).abs() < 0.1,
            "{}",
            cal.slope_at_zero()
        );
    }

    #[test]
    fn poses_beyond_the_last_knot_do_not_move_the_fit() {
        let pairs = noisy_pairs();
        let knots: Vec<f64> = DEFAULT_KNOTS_DEG.iter().map(|d| d.to_radians()).collect();
        let cal = fit_calibration(&pairs, &knots).unwrap();
        // The label's edge: answers far short of ψd beyond 30°.
        let edge = pairs.iter().map(|&(t, x)| {
            if t.abs() > knots[7] {
                (t, 0.5 * x)
            } else {
                (t, x)
            }
        });
        let with_edge = fit_calibration(&edge.collect::<Vec<_>>(), &knots).unwrap();
        assert_eq!(cal, with_edge);
    }

    #[test]
    fn bad_knots_and_empty_segments_are_refused() {
        let pairs = noisy_pairs();
        for knots in [
            vec![0.0],
            vec![0.1, 0.3],
            vec![0.0, 0.3, 0.2],
            vec![0.0, f64::NAN],
        ] {
            assert!(
                matches!(fit_calibration(&pairs, &knots), Err(FitError::Knots)),
                "{knots:?}"
            );
        }
        // No pose beyond 0.69 rad: a segment up to 1.2 rad is empty.
        let e = fit_calibration(&pairs, &[0.0, 0.3, 0.69, 1.2]).unwrap_err();
        assert!(matches!(e, FitError::Underdetermined(..)), "{e}");
        assert!(e.to_string().contains("39.53°"), "{e}");
    }

    #[test]
    fn a_fit_that_is_not_monotone_is_refused() {
        // The raw output falls where ψd grows: no calibration can invert it.
        let pairs: Vec<(f64, f64)> = (-300..=300)
            .map(|i| i as f64 * 0.002)
            .map(|t| {
                (
                    t,
                    if t.abs() < 0.3 {
                        t
                    } else {
                        (0.6 - t.abs()).copysign(t)
                    },
                )
            })
            .collect();
        let e = fit_calibration(&pairs, &[0.0, 0.3, 0.6]).unwrap_err();
        assert!(matches!(e, FitError::Refused(_)), "{e}");
    }
}
