//! `tunnel calibrate-yaw`: fits the CNN's output calibration
//! (`tunnel_training::calibrate_yaw`) on the samples `tunnel dataset` would
//! write for a seed, reports the slope of the estimate against ψd before and
//! after, and with `--write` stores the map in the weights' manifest (the
//! weights themselves are not touched; their SHA-256 stays the manifest's).

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use tunnel_models::weights::{load_weights, manifest_path, write_manifest};
use tunnel_training::calibrate_yaw::{
    CALIBRATION_ROUGHNESS, DEFAULT_KNOTS_DEG, calibration_poses, fit_calibration,
};
use tunnel_training::eval_yaw::{SMALL_PSI_RAD, slope};
use tunnel_training::generate::{DatasetKind, DatasetSpec, roughness_range};
use tunnel_training::yaw_samples::YawLabel;

/// Arguments of `tunnel calibrate-yaw`.
#[derive(Debug, clap::Args)]
pub struct CalibrateYawArgs {
    /// CNN weights (safetensors; manifest beside it).
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/models/weights/yaw_cnn.safetensors"))]
    pub weights: PathBuf,
    /// Calibration poses: the samples `tunnel dataset --samples N --seed S` writes.
    #[arg(long, default_value_t = 40_000)]
    pub samples: usize,
    /// Seed of the calibration poses (the shipped weights were trained on seed 1).
    #[arg(long, default_value_t = 2)]
    pub seed: u64,
    /// Poses per tunnel.
    #[arg(long, default_value_t = 200)]
    pub per_tunnel: usize,
    /// Smallest tunnel roughness of the poses' tunnels (as `tunnel dataset` takes it).
    #[arg(long, default_value_t = *CALIBRATION_ROUGHNESS.start())]
    pub roughness_min: f64,
    /// Largest tunnel roughness of the poses' tunnels: up to 0.2 the network's slope near zero is its own, beyond it the walls' errors raise it (the generator allows at most 0.5).
    #[arg(long, default_value_t = *CALIBRATION_ROUGHNESS.end())]
    pub roughness_max: f64,
    /// Knots of the fit in ψd, degrees, 0 first.
    #[arg(long, value_delimiter = ',', default_values_t = DEFAULT_KNOTS_DEG)]
    pub knots_deg: Vec<f64>,
    /// Store the calibration in the manifest beside `--weights`.
    #[arg(long)]
    pub write: bool,
    /// Date recorded with the calibration (default: today, UTC).
    #[arg(long)]
    pub date: Option<String>,
    /// Write every calibration pose as a CSV row: `truth_rad`, `raw_rad`, `wall_distance_m` (the scan's tunnel radius as the executive measures it).
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

/// Fits, reports and (with `--write`) stores the calibration.
pub fn run(args: &CalibrateYawArgs) -> Result<()> {
    if args.seed == 1 {
        bail!("--seed 1 is the training set of the shipped weights; calibrate on other poses");
    }
    super::outputs::check_files(&[("--csv", args.csv.as_deref())])?;
    let weights = load_weights(&args.weights)?;
    let spec = DatasetSpec {
        samples: args.samples,
        seed: args.seed,
        per_tunnel: args.per_tunnel,
        roughness: roughness_range(args.roughness_min, args.roughness_max)?,
        label: YawLabel::Axis,
        kind: DatasetKind::Tunnels,
    };
    let bar = ProgressBar::new(args.samples as u64).with_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} poses ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let poses = calibration_poses(&weights, &spec, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    if let Some(p) = &args.csv {
        use std::fmt::Write as _;
        let mut out = String::from("truth_rad,raw_rad,wall_distance_m\n");
        for c in &poses {
            let _ = writeln!(out, "{},{},{}", c.psi_d_rad, c.raw_rad, c.wall_distance_m);
        }
        std::fs::write(p, out).with_context(|| format!("writing {}", p.display()))?;
    }
    let pairs: Vec<(f64, f64)> = poses.iter().map(|c| c.pair()).collect();
    let knots: Vec<f64> = args.knots_deg.iter().map(|d| d.to_radians()).collect();
    let mut cal = fit_calibration(&pairs, &knots)?;
    let figures = |f: &dyn Fn(f64) -> f64| {
        let mapped: Vec<(f64, f64)> = pairs.iter().map(|&(t, x)| (t, f(x))).collect();
        let rmse = (mapped.iter().map(|(t, e)| (e - t).powi(2)).sum::<f64>()
            / mapped.len().max(1) as f64)
            .sqrt()
            .to_degrees();
        let small = slope(
            mapped
                .iter()
                .copied()
                .filter(|(t, _)| t.abs() < SMALL_PSI_RAD),
        );
        (slope(mapped.iter().copied()), small, rmse)
    };
    let before = figures(&|x| x);
    let after = figures(&|x| cal.apply(x));
    println!("{} poses, seed {}", pairs.len(), args.seed);
    for (n, (s, ss, r)) in [("raw", before), ("calibrated", after)] {
        println!("{n:<11} slope {s:.3}  slope |ψd|<{SMALL_PSI_RAD} rad {ss:.3}  rmse {r:.2}°");
    }
    println!("knots (raw → ψd, degrees):");
    for (r, p) in cal.raw_rad.iter().zip(&cal.psi_rad) {
        println!("  {:7.3} → {:7.3}", r.to_degrees(), p.to_degrees());
    }
    if args.write {
        let command = format!(
            "tunnel calibrate-yaw --samples {} --seed {} --per-tunnel {} --roughness-min {} --roughness-max {} --knots-deg {} --write",
            args.samples,
            args.seed,
            args.per_tunnel,
            args.roughness_min,
            args.roughness_max,
            args.knots_deg
                .iter()
                .map(f64::to_string)
                .collect::<Vec<_>>()
                .join(",")
        );
        cal.command = command;
        cal.seed = args.seed;
        cal.samples = pairs.len();
        cal.date = args.date.clone().unwrap_or_else(today_utc);
        cal.method = format!(
            "the raw output against the true ψd on the samples of `tunnel dataset --samples {} --seed {} \
             --roughness-min {} --roughness-max {}` (training generator, not the paper scenarios), fitted as an odd piecewise-linear forward \
             model over knots in ψd by least squares and inverted; slope of the estimate against ψd \
             on these poses {:.3} raw → {:.3} calibrated (|ψd| < {SMALL_PSI_RAD} rad: {:.3} → {:.3}), \
             rmse {:.2}° → {:.2}°",
            args.samples,
            args.seed,
            args.roughness_min,
            args.roughness_max,
            before.0,
            after.0,
            before.1,
            after.1,
            before.2,
            after.2
        );
        let mut manifest = weights.manifest.clone();
        manifest.calibration = Some(cal);
        write_manifest(&args.weights, &manifest)
            .with_context(|| format!("writing {}", manifest_path(&args.weights).display()))?;
        println!("wrote {}", manifest_path(&args.weights).display());
    }
    Ok(())
}

/// Today's date, UTC, as YYYY-MM-DD.
fn today_utc() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    // Civil date from days since 1970-01-01 (proleptic Gregorian).
    let z = (secs / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}")
}
