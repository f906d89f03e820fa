//! `tunnel eval-yaw`: the paper's CNN evaluation. The UAV is moved along a
//! tunnel never used in training with ψd, roll, pitch and lateral offset
//! varied sinusoidally, each starting at a different time; the CNN and the
//! geometric estimator are compared with the ground truth.

use crate::bench::yaw_samples::{Imager, PASSAGE_WINDOW_M, YawLabel, pose_in_tunnel};
use anyhow::{Context, Result, bail};
use plotters::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::f64::consts::TAU;
use std::path::PathBuf;
use tunnel_models::YawNet;
use tunnel_models::geometric::{GeometricConfig, GeometricYaw};
use tunnel_sim::scenario::Scenario;
use tunnel_sim::tunnel::Passage;
use tunnel_sim::world::World;
use tunnel_tasks::raster::{IMAGE_LEN, Image};

/// Arguments of `tunnel eval-yaw`.
#[derive(Debug, clap::Args)]
pub struct EvalYawArgs {
    /// Scenario whose tunnel is used (default `bent`).
    #[arg(long, conflicts_with = "mesh")]
    pub scenario: Option<String>,
    /// An imported tunnel mesh instead (needs `--axis`).
    #[arg(long, requires = "axis")]
    pub mesh: Option<PathBuf>,
    /// Axis CSV of the imported mesh.
    #[arg(long, requires = "mesh")]
    pub axis: Option<PathBuf>,
    /// What the ground truth ψd is measured against (`passage` needs `--scenario`).
    #[arg(long, value_enum, default_value_t = YawLabel::Axis)]
    pub label: YawLabel,
    /// CNN weights (safetensors; manifest beside it).
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/models/weights/yaw_cnn.safetensors"))]
    pub weights: PathBuf,
    /// Number of poses along the tunnel.
    #[arg(long, default_value_t = 1500)]
    pub samples: usize,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 11)]
    pub seed: u64,
    /// Write the JSON report here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Plot ground truth and estimates against time (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write every pose as a CSV row: `s_m` (distance along the axis),
    /// `truth_rad`, `roll_rad`, `pitch_rad`, `lateral_m`, `cnn_rad`,
    /// `geometric_rad` (empty where the geometric estimator gave none).
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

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
}

/// The JSON report.
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    /// Tunnel used.
    pub tunnel: String,
    /// What ψd was measured against: `axis` or `passage`.
    pub label: YawLabel,
    /// Poses evaluated.
    pub samples: usize,
    /// The CNN.
    pub cnn: Errors,
    /// The geometric estimator.
    pub geometric: Errors,
    /// The CNN measured against the geometric estimate instead of the label
    /// (poses where both gave one): how far the two independent estimators
    /// disagree. Much smaller than either one's error means both read the
    /// walls alike and the label (the generator's smooth axis) is what they
    /// miss.
    pub cnn_vs_geometric: Errors,
}

fn errors(pairs: &[(f64, f64)]) -> Errors {
    let ok: Vec<f64> = pairs
        .iter()
        .filter(|(_, e)| e.is_finite())
        .map(|(t, e)| (e - t).to_degrees())
        .collect();
    let n = ok.len().max(1) as f64;
    Errors {
        rmse_deg: (ok.iter().map(|d| d * d).sum::<f64>() / n).sqrt(),
        max_abs_deg: ok.iter().fold(0.0, |m, d| m.max(d.abs())),
        bias_deg: ok.iter().sum::<f64>() / n,
        failures: pairs.len() - ok.len(),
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

/// Runs the evaluation.
pub fn run(args: &EvalYawArgs) -> Result<()> {
    if args.samples < 10 {
        bail!("--samples must be at least 10");
    }
    super::outputs::check_files(&[
        ("--report", args.report.as_deref()),
        ("--plot", args.plot.as_deref()),
        ("--csv", args.csv.as_deref()),
    ])?;
    let (name, world, radius, passage) = match (&args.mesh, &args.axis) {
        (Some(m), Some(a)) => {
            if args.label == YawLabel::Passage {
                bail!(
                    "--label passage needs --scenario (the ring structure of a generated tunnel)"
                );
            }
            let mut mesh = tunnel_sim::mesh::read_mesh(m)?;
            let mut axis = Some(tunnel_sim::mesh::read_axis_csv_detect(a)?);
            if let Some(o) = crate::bench::local_frame::local_origin(&mesh) {
                axis = crate::bench::local_frame::shift(&mut mesh, axis, &o)?;
            }
            let world = World::new(&mesh, axis)?;
            crate::bench::flight::check_axis_inside(&world).with_context(|| {
                format!(
                    "the axis {} does not run inside the mesh {}",
                    a.display(),
                    m.display()
                )
            })?;
            (m.display().to_string(), world, None, None)
        }
        _ => {
            let sc = Scenario::by_name(args.scenario.as_deref().unwrap_or("bent"))?;
            let t = sc.generate()?;
            let world = World::from_tunnel(&t)?;
            let passage =
                (args.label == YawLabel::Passage).then(|| Passage::new(&t, sc.spec.segments));
            (sc.name.to_string(), world, Some(sc.spec.radius_m), passage)
        }
    };
    let axis = world
        .require_axis()
        .context("eval-yaw needs the tunnel's axis")?;
    let mut net = YawNet::load(&args.weights)?;
    let mut geo = GeometricYaw::new(GeometricConfig::default());
    let mut imager = Imager::new()?;
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let mut image: Box<Image> = Box::new([0.0; IMAGE_LEN]);
    let margin = 6.0f64.min(axis.length_m() / 4.0);
    let mut rows = Vec::with_capacity(args.samples);
    let station = |u: f64| margin + u * (axis.length_m() - 2.0 * margin);
    for k in 0..args.samples {
        let u = k as f64 / (args.samples - 1) as f64;
        let a = axis.at(station(u));
        let (psi, roll, pitch, lateral) = profile(u);
        let truth = passage
            .as_ref()
            .map_or(psi, |p| p.psi_d_rad(psi, station(u), PASSAGE_WINDOW_M));
        let r = a.radius_m.or(radius).unwrap_or(2.0);
        let lateral = lateral.clamp(-0.5 * r, 0.5 * r);
        let pose = pose_in_tunnel(&a, lateral, 0.0, psi, roll, pitch);
        let cloud = imager.view(
            &world,
            &pose,
            roll as f32,
            pitch as f32,
            &mut rng,
            &mut image,
        )?;
        let g = geo
            .estimate(cloud.top(), cloud.bottom())
            .map_or(f64::NAN, |e| f64::from(e.psi_d_rad));
        let c = f64::from(net.infer(&image));
        rows.push((u, truth, roll, pitch, lateral, c, g));
    }
    let cnn = errors(&rows.iter().map(|r| (r.1, r.5)).collect::<Vec<_>>());
    let geometric = errors(&rows.iter().map(|r| (r.1, r.6)).collect::<Vec<_>>());
    let cnn_vs_geometric = errors(
        &rows
            .iter()
            .filter(|r| r.6.is_finite())
            .map(|r| (r.6, r.5))
            .collect::<Vec<_>>(),
    );
    let report = EvalReport {
        tunnel: name,
        label: args.label,
        samples: rows.len(),
        cnn,
        geometric,
        cnn_vs_geometric,
    };
    for (n, e) in [
        ("cnn", &report.cnn),
        ("geometric", &report.geometric),
        ("cnn−geo", &report.cnn_vs_geometric),
    ] {
        println!(
            "{n:<10} rmse {:.2}°  max {:.2}°  bias {:+.2}°  failures {}",
            e.rmse_deg, e.max_abs_deg, e.bias_deg, e.failures
        );
    }
    if let Some(p) = &args.report {
        std::fs::write(p, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(p) = &args.plot {
        plot(p, &rows, &report)?;
    }
    if let Some(p) = &args.csv {
        write_csv(p, &rows, station).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

fn write_csv(path: &PathBuf, rows: &[Row], station: impl Fn(f64) -> f64) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let mut out =
        String::from("s_m,truth_rad,roll_rad,pitch_rad,lateral_m,cnn_rad,geometric_rad\n");
    for &(u, psi, roll, pitch, lateral, cnn, geo) in rows {
        let geo = if geo.is_finite() {
            geo.to_string()
        } else {
            String::new()
        };
        let _ = writeln!(
            out,
            "{:.4},{psi},{roll},{pitch},{lateral},{cnn},{geo}",
            station(u)
        );
    }
    std::fs::write(path, out)
}

type Row = (f64, f64, f64, f64, f64, f64, f64);
/// A plotted series: label, colour and the value it takes from a row.
type Series = (&'static str, RGBColor, fn(&Row) -> f64);

fn plot(path: &PathBuf, rows: &[Row], report: &EvalReport) -> Result<()> {
    let root = SVGBackend::new(path, (1200, 500)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "yaw estimates along {} — CNN rmse {:.2}°, geometric rmse {:.2}°",
                report.tunnel, report.cnn.rmse_deg, report.geometric.rmse_deg
            ),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..1.0, -45.0..45.0)?;
    chart
        .configure_mesh()
        .x_desc("time (fraction of the run)")
        .y_desc("degrees (lateral: m × 10)")
        .draw()?;
    let series: [Series; 6] = [
        ("ψd truth", RED, |r| r.1.to_degrees()),
        ("roll", RGBColor(0, 150, 0), |r| r.2.to_degrees()),
        ("pitch", RGBColor(120, 200, 120), |r| r.3.to_degrees()),
        ("lateral y ×10", RGBColor(0, 180, 200), |r| r.4 * 10.0),
        ("CNN", BLUE, |r| r.5.to_degrees()),
        ("geometric", RGBColor(230, 140, 0), |r| r.6.to_degrees()),
    ];
    for (label, colour, f) in series {
        chart
            .draw_series(LineSeries::new(
                rows.iter()
                    .filter(|r| f(r).is_finite())
                    .map(|r| (r.0, f(r))),
                colour.stroke_width(1),
            ))?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour));
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()?;
    root.present()
        .with_context(|| format!("cannot write plot {}", path.display()))?;
    Ok(())
}
