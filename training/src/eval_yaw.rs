//! The paper's CNN evaluation: the UAV is moved along a tunnel never used in
//! training with ψd, roll, pitch and lateral offset varied sinusoidally
//! ([`profile`]), each starting at a different time; the CNN and the
//! geometric estimator are compared with the ground truth, and so is the
//! multi-scan estimate that fuses the two over the poses taken as the scans of
//! a flight at [`EVAL_SPEED_MPS`] (`tunnel_tasks::multi_scan`, the gyro being
//! the pose's yaw with a drift of [`GYRO_DRIFT_RADPS`]).
//!
//! ```no_run
//! use tunnel_models::YawNet;
//! use tunnel_sim::scenario::Scenario;
//! use tunnel_sim::world::World;
//! use tunnel_training::eval_yaw::{EvalSettings, EvalTunnel, evaluate};
//!
//! let sc = Scenario::by_name("bent")?;
//! let tunnel = EvalTunnel {
//!     name: sc.name.to_string(),
//!     world: World::from_tunnel(&sc.generate()?)?,
//!     radius_m: Some(sc.spec.radius_m),
//!     passage: None,
//!     junctions_s_m: Vec::new(),
//! };
//! let mut net = YawNet::load("models/weights/yaw_cnn.safetensors")?;
//! let eval = evaluate(&tunnel, &EvalSettings::default(), &mut net)?;
//! println!("CNN RMSE {:.2}°", eval.report.cnn.rmse_deg);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod plot;

use std::f64::consts::TAU;
use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tunnel_models::geometric::{GeometricConfig, GeometricYaw};
use tunnel_models::{YawEstimate, YawNet};
use tunnel_sim::tunnel::Passage;
use tunnel_sim::world::{AxisUnavailable, World};
use tunnel_tasks::multi_scan::{GeometricPsi, MultiScanConfig, MultiScanPsi};
use tunnel_tasks::raster::{CNN_SHRINK_ABOVE_M, IMAGE_LEN, Image};

pub use plot::{PlotError, plot};

use crate::yaw_samples::{Imager, PASSAGE_WINDOW_M, YawLabel, YawSamplesError, pose_in_tunnel};

/// The tunnel the evaluation flies through.
pub struct EvalTunnel {
    /// Its name in the report (scenario name or mesh path).
    pub name: String,
    /// The world to cast the LiDARs into; it must have an axis.
    pub world: World,
    /// Radius of a generated tunnel, m, where the axis does not say it.
    pub radius_m: Option<f64>,
    /// The passage as built, for [`YawLabel::Passage`] (generated tunnels).
    pub passage: Option<Passage>,
    /// Arc lengths of the junctions along the axis, m (a network's route;
    /// empty for one tube): the report splits the poses within
    /// [`NEAR_JUNCTION_M`] of one from the rest.
    pub junctions_s_m: Vec<f64>,
}

/// A pose within this distance along the axis of a junction is near it, m.
pub const NEAR_JUNCTION_M: f64 = 10.0;

/// Error figures of one estimator.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Errors {
    /// Root mean square error, degrees.
    pub rmse_deg: f64,
    /// Largest absolute error, degrees.
    pub max_abs_deg: f64,
    /// Mean error (estimate − truth), degrees.
    pub bias_deg: f64,
    /// Poses where the estimator gave no estimate.
    pub failures: usize,
    /// Least-squares slope of the estimate against the truth (with an
    /// intercept; 1 for an estimator that neither shrinks nor stretches ψd).
    pub slope: f64,
    /// The same over the poses with |truth| < [`SMALL_PSI_RAD`] (where flight
    /// keeps ψd); NaN when fewer than 10 poses are there.
    pub slope_small: f64,
    /// Poses with |truth| < [`SMALL_PSI_RAD`] and an estimate.
    pub samples_small: usize,
}

/// The |ψd| below which [`Errors::slope_small`] is taken, rad: the range
/// flight keeps ψd in.
pub const SMALL_PSI_RAD: f64 = 0.11;

pub use tunnel_models::calibration::slope;

/// The speed at which the poses are taken as the scans of a flight, m/s: the
/// multi-scan estimate sees two poses Δs / this apart.
pub const EVAL_SPEED_MPS: f64 = 3.0;

/// Drift of the gyro's integrated yaw the multi-scan estimate is given, rad/s.
pub const GYRO_DRIFT_RADPS: f64 = 0.002;

/// The JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    /// Tunnel used.
    pub tunnel: String,
    /// What ψd was measured against: `axis` or `passage`.
    pub label: YawLabel,
    /// Poses evaluated.
    pub samples: usize,
    /// The CNN, as the executive reads it (through the manifest's output
    /// calibration).
    pub cnn: Errors,
    /// The CNN's raw output, without the calibration.
    pub cnn_raw: Errors,
    /// The geometric estimator.
    pub geometric: Errors,
    /// The multi-scan estimate of the CNN and the geometric estimator with
    /// the gyro (`tunnel_tasks::multi_scan`, default settings).
    pub multi_scan: Errors,
    /// The CNN measured against the geometric estimate instead of the label
    /// (poses where both gave one): how far the two independent estimators
    /// disagree. Much smaller than either one's error means both read the
    /// walls alike and the label (the generator's smooth axis) is what they
    /// miss.
    pub cnn_vs_geometric: Errors,
    /// The poses within [`NEAR_JUNCTION_M`] of a junction (None without
    /// junctions).
    pub near_junctions: Option<Estimators>,
    /// The other poses (None without junctions).
    pub away_from_junctions: Option<Estimators>,
}

/// The error figures of each estimator over a share of the poses.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Estimators {
    /// Poses in the share.
    pub poses: usize,
    /// The CNN (calibrated).
    pub cnn: Errors,
    /// The geometric estimator.
    pub geometric: Errors,
    /// The multi-scan estimate.
    pub multi_scan: Errors,
}

/// One evaluated pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalRow {
    /// Time as a fraction of the run, 0..=1.
    pub u: f64,
    /// Distance along the axis, m.
    pub s_m: f64,
    /// Ground truth ψd, rad.
    pub truth_rad: f64,
    /// Roll, rad.
    pub roll_rad: f64,
    /// Pitch, rad.
    pub pitch_rad: f64,
    /// Lateral offset from the axis, m.
    pub lateral_m: f64,
    /// The CNN's ψd, rad (calibrated, as the executive reads it).
    pub cnn_rad: f64,
    /// The CNN's raw ψd, rad (without the calibration).
    pub cnn_raw_rad: f64,
    /// The geometric ψd, rad (NaN where it gave none).
    pub geometric_rad: f64,
    /// The multi-scan ψd, rad (NaN where it gave none).
    pub multi_scan_rad: f64,
    /// RMS residual of the geometric fit, m (NaN where it gave none).
    pub geometric_residual_m: f64,
    /// The gyro's integrated yaw the multi-scan estimate was given, rad.
    pub gyro_yaw_rad: f64,
    /// The scan's tunnel radius as the executive measures it, m.
    pub wall_distance_m: f64,
    /// Within [`NEAR_JUNCTION_M`] of a junction along the axis.
    pub near_junction: bool,
}

/// The evaluation: every pose and the report.
pub struct Evaluation {
    /// One row per pose, in time order.
    pub rows: Vec<EvalRow>,
    /// The error figures.
    pub report: EvalReport,
}

/// Errors of [`evaluate`].
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// Fewer than 10 poses asked for.
    #[error("--samples must be at least 10")]
    TooFewSamples,
    /// The world has no axis to move along.
    #[error("eval-yaw needs the tunnel's axis")]
    NoAxis(#[source] AxisUnavailable),
    /// An image could not be made.
    #[error(transparent)]
    Samples(#[from] YawSamplesError),
}

/// Errors of the estimates against the truth, from (truth, estimate) pairs
/// in radians; non-finite estimates count as failures.
fn errors(pairs: &[(f64, f64)]) -> Errors {
    let ok: Vec<f64> = pairs
        .iter()
        .filter(|(_, e)| e.is_finite())
        .map(|(t, e)| (e - t).to_degrees())
        .collect();
    let n = ok.len().max(1) as f64;
    let small = || {
        pairs
            .iter()
            .copied()
            .filter(|(t, e)| t.abs() < SMALL_PSI_RAD && e.is_finite())
    };
    Errors {
        rmse_deg: (ok.iter().map(|d| d * d).sum::<f64>() / n).sqrt(),
        max_abs_deg: ok.iter().fold(0.0, |m, d| m.max(d.abs())),
        bias_deg: ok.iter().sum::<f64>() / n,
        failures: pairs.len() - ok.len(),
        slope: slope(pairs.iter().copied()),
        slope_small: slope(small()),
        samples_small: small().count(),
    }
}

/// One pose of the profile at `u` ∈ [0, 1]: (ψd, roll, pitch, lateral), each
/// starting at a different time as in the paper's figure.
pub fn profile(u: f64) -> (f64, f64, f64, f64) {
    let on = |start: f64, cycles: f64, amp: f64| {
        if u < start {
            0.0
        } else {
            amp * (TAU * cycles * (u - start)).sin()
        }
    };
    (
        on(0.0, 4.0, 30f64.to_radians()),
        on(0.25, 3.0, 15f64.to_radians()),
        on(0.5, 2.5, 15f64.to_radians()),
        on(0.7, 2.0, 0.8),
    )
}

/// How an evaluation is flown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalSettings {
    /// What ψd is measured against.
    pub label: YawLabel,
    /// Poses (at least 10).
    pub samples: usize,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// The CNN's image of a tunnel wider than this is drawn shrunk to it, m
    /// (the executive's `[envelope] cnn_shrink_above_m`).
    pub shrink_above_m: f32,
}

impl Default for EvalSettings {
    /// The paper's evaluation: the smooth axis, 1500 poses, seed 11, the
    /// executive's default shrink.
    fn default() -> Self {
        Self {
            label: YawLabel::Axis,
            samples: 1500,
            seed: 11,
            shrink_above_m: CNN_SHRINK_ABOVE_M,
        }
    }
}

/// Flies `settings.samples` poses of the [`profile`] along `tunnel` with
/// sensor noise seeded by `settings.seed`, and measures the CNN `net` and the
/// geometric estimator against the ground truth of `settings.label`.
pub fn evaluate(
    tunnel: &EvalTunnel,
    settings: &EvalSettings,
    net: &mut YawNet,
) -> Result<Evaluation, EvalError> {
    let EvalSettings {
        label,
        samples,
        seed,
        shrink_above_m,
    } = *settings;
    if samples < 10 {
        return Err(EvalError::TooFewSamples);
    }
    let axis = tunnel.world.require_axis().map_err(EvalError::NoAxis)?;
    let mut geo = GeometricYaw::new(GeometricConfig::default());
    let mut multi = MultiScanPsi::new(MultiScanConfig::default());
    let mut imager = Imager::new()?.with_shrink_above(shrink_above_m);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut image: Box<Image> = Box::new([0.0; IMAGE_LEN]);
    let margin = 6.0f64.min(axis.length_m() / 4.0);
    let mut rows = Vec::with_capacity(samples);
    let station = |u: f64| margin + u * (axis.length_m() - 2.0 * margin);
    let scan_dt_s = (station(1.0) - station(0.0)) / (samples - 1) as f64 / EVAL_SPEED_MPS;
    for k in 0..samples {
        let u = k as f64 / (samples - 1) as f64;
        let a = axis.at(station(u));
        let (psi, roll, pitch, lateral) = profile(u);
        let truth = tunnel
            .passage
            .as_ref()
            .map_or(psi, |p| p.psi_d_rad(psi, station(u), PASSAGE_WINDOW_M));
        let r = a.radius_m.or(tunnel.radius_m).unwrap_or(2.0);
        let lateral = lateral.clamp(-0.5 * r, 0.5 * r);
        let pose = pose_in_tunnel(&a, lateral, 0.0, psi, roll, pitch);
        let cloud = imager.view(
            &tunnel.world,
            &pose,
            roll as f32,
            pitch as f32,
            &mut rng,
            &mut image,
        )?;
        let fit = geo.estimate(cloud.top(), cloud.bottom()).ok();
        let g = fit.map_or(f64::NAN, |e| f64::from(e.psi_d_rad));
        let raw = net.infer_raw(&image);
        let c = f64::from(net.output_map().apply(raw));
        let heading = a.tangent.y.atan2(a.tangent.x);
        let gyro_yaw = heading + psi + GYRO_DRIFT_RADPS * k as f64 * scan_dt_s;
        let m = multi_scan_psi(&mut multi, scan_dt_s, gyro_yaw, c, fit);
        rows.push(EvalRow {
            u,
            s_m: station(u),
            truth_rad: truth,
            roll_rad: roll,
            pitch_rad: pitch,
            lateral_m: lateral,
            cnn_rad: c,
            cnn_raw_rad: f64::from(raw),
            geometric_rad: g,
            multi_scan_rad: m,
            geometric_residual_m: fit.map_or(f64::NAN, |e| f64::from(e.residual_m)),
            gyro_yaw_rad: gyro_yaw,
            wall_distance_m: f64::from(imager.wall_distance_m()),
            near_junction: tunnel
                .junctions_s_m
                .iter()
                .any(|j| (station(u) - j).abs() <= NEAR_JUNCTION_M),
        });
    }
    let report = report(tunnel, label, &rows);
    Ok(Evaluation { rows, report })
}

/// The multi-scan ψd after one more pose, rad (NaN where it gives none): the
/// CNN's `cnn_rad` and the geometric `fit` at gyro yaw `gyro_yaw_rad`, `dt_s`
/// after the previous pose.
fn multi_scan_psi(
    multi: &mut MultiScanPsi,
    dt_s: f64,
    gyro_yaw_rad: f64,
    cnn_rad: f64,
    fit: Option<YawEstimate>,
) -> f64 {
    let geometric = fit.map(|e| GeometricPsi {
        psi_d_rad: e.psi_d_rad,
        residual_m: e.residual_m,
    });
    let yaw = gyro_yaw_rad as f32;
    multi.step(dt_s as f32, yaw, Some(cnn_rad as f32), geometric);
    multi
        .estimate(yaw)
        .map_or(f64::NAN, |e| f64::from(e.psi_d_rad))
}

/// The error figures of `rows`.
fn report(tunnel: &EvalTunnel, label: YawLabel, rows: &[EvalRow]) -> EvalReport {
    let pairs = |f: fn(&EvalRow) -> (f64, f64)| rows.iter().map(f).collect::<Vec<_>>();
    let share = |near: bool| {
        let part: Vec<EvalRow> = rows
            .iter()
            .filter(|r| r.near_junction == near)
            .copied()
            .collect();
        (!tunnel.junctions_s_m.is_empty()).then(|| estimators(&part))
    };
    let all = estimators(rows);
    EvalReport {
        tunnel: tunnel.name.clone(),
        label,
        samples: rows.len(),
        cnn: all.cnn,
        cnn_raw: errors(&pairs(|r| (r.truth_rad, r.cnn_raw_rad))),
        geometric: all.geometric,
        multi_scan: all.multi_scan,
        near_junctions: share(true),
        away_from_junctions: share(false),
        cnn_vs_geometric: errors(
            &rows
                .iter()
                .filter(|r| r.geometric_rad.is_finite())
                .map(|r| (r.geometric_rad, r.cnn_rad))
                .collect::<Vec<_>>(),
        ),
    }
}

/// The figures of the three estimators over `rows`.
fn estimators(rows: &[EvalRow]) -> Estimators {
    let pairs =
        |f: fn(&EvalRow) -> f64| rows.iter().map(|r| (r.truth_rad, f(r))).collect::<Vec<_>>();
    Estimators {
        poses: rows.len(),
        cnn: errors(&pairs(|r| r.cnn_rad)),
        geometric: errors(&pairs(|r| r.geometric_rad)),
        multi_scan: errors(&pairs(|r| r.multi_scan_rad)),
    }
}

/// Writes every pose as a CSV row: `s_m` (distance along the axis),
/// `truth_rad`, `roll_rad`, `pitch_rad`, `lateral_m`, `cnn_rad`,
/// `geometric_rad` (empty where the geometric estimator gave none),
/// `cnn_raw_rad` (the CNN without its output calibration), `multi_scan_rad`
/// (empty where the multi-scan estimate gave none), `wall_distance_m` (the
/// scan's tunnel radius as the executive measures it), `geometric_residual_m`
/// (empty where the geometric estimator gave none) and `gyro_yaw_rad` (the
/// gyro's yaw the multi-scan estimate was given): enough to run a filter
/// over the scans offline.
pub fn write_csv(path: &Path, rows: &[EvalRow]) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let mut out = String::from(
        "s_m,truth_rad,roll_rad,pitch_rad,lateral_m,cnn_rad,geometric_rad,cnn_raw_rad,multi_scan_rad,wall_distance_m,geometric_residual_m,gyro_yaw_rad\n",
    );
    for r in rows {
        let or_empty = |v: f64| {
            if v.is_finite() {
                v.to_string()
            } else {
                String::new()
            }
        };
        let (geo, multi) = (or_empty(r.geometric_rad), or_empty(r.multi_scan_rad));
        let residual = or_empty(r.geometric_residual_m);
        let _ = writeln!(
            out,
            "{:.4},{},{},{},{},{},{geo},{},{multi},{},{residual},{}",
            r.s_m,
            r.truth_rad,
            r.roll_rad,
            r.pitch_rad,
            r.lateral_m,
            r.cnn_rad,
            r.cnn_raw_rad,
            r.wall_distance_m,
            r.gyro_yaw_rad
        );
    }
    std::fs::write(path, out)
}

#[cfg(test)]
mod tests {
    use super::{SMALL_PSI_RAD, errors, slope};

    #[test]
    fn slope_measures_shrinkage_not_offset_or_noise() {
        let truth: Vec<f64> = (0..400).map(|i| (i as f64 - 200.0) * 0.002).collect();
        let shrunk: Vec<(f64, f64)> = truth.iter().map(|&t| (t, 0.65 * t + 0.01)).collect();
        assert!((slope(shrunk.iter().copied()) - 0.65).abs() < 1e-9);
        // Noise that does not depend on the truth leaves the slope near 1.
        let noisy = truth
            .iter()
            .enumerate()
            .map(|(i, &t)| (t, t + 0.01 * if i % 2 == 0 { 1.0 } else { -1.0 }));
        assert!((slope(noisy) - 1.0).abs() < 0.01);
        assert!(slope([(0.1, 0.2); 20]).is_nan(), "no spread in the truth");
        assert!(slope(shrunk.iter().copied().take(9)).is_nan());
    }

    #[test]
    fn errors_report_the_slope_near_zero_apart() {
        // Shrunk by half near zero, exact beyond.
        let pairs: Vec<(f64, f64)> = (0..=600)
            .map(|i| {
                let t = (i as f64 - 300.0) * 0.002 + 0.0007;
                let e = if t.abs() < SMALL_PSI_RAD { 0.5 * t } else { t };
                (t, e)
            })
            .chain([(0.0, f64::NAN)])
            .collect();
        let e = errors(&pairs);
        assert!((e.slope_small - 0.5).abs() < 1e-9, "{}", e.slope_small);
        assert!(e.slope > 0.9 && e.slope < 1.0, "{}", e.slope);
        assert_eq!(e.samples_small, 110);
        assert_eq!(e.failures, 1);
    }
}
