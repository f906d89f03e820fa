//! `tunnel eval-yaw`: the paper's CNN evaluation (`tunnel_training::eval_yaw`)
//! on a scenario's tunnel or an imported mesh, with its report, chart and CSV.

use super::r#gen::RouteArg;
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use tunnel_models::YawNet;
use tunnel_sim::network::{PRESET_RADIUS_M, Preset, build_mesh};
use tunnel_sim::scenario::Scenario;
use tunnel_sim::tunnel::Passage;
use tunnel_sim::world::World;
use tunnel_training::eval_yaw::{
    Errors, EvalSettings, EvalTunnel, NEAR_JUNCTION_M, SMALL_PSI_RAD, evaluate, plot, write_csv,
};
use tunnel_training::yaw_samples::YawLabel;

/// Why `--label passage` is refused on a mesh or a network.
const PASSAGE_NEEDS_SCENARIO: &str =
    "--label passage needs --scenario (the ring structure of a generated tunnel)";

/// Arguments of `tunnel eval-yaw`.
#[derive(Debug, clap::Args)]
pub struct EvalYawArgs {
    /// Scenario whose tunnel is used (default `bent`).
    #[arg(long, conflicts_with_all = ["mesh", "network"])]
    pub scenario: Option<String>,
    /// The scenario's tunnel generated at this wall roughness instead of its
    /// own (0–0.5; the same shape, radius and seed): `scripts/roughness-sweep.sh`.
    #[arg(long, conflicts_with_all = ["mesh", "network"])]
    pub roughness: Option<f64>,
    /// A tunnel network preset instead (t, y, x, gallery-45, gallery-90,
    /// chamber, chamber-ahead, dead-end), along `--route`: the report splits
    /// the poses near its junctions from the rest.
    #[arg(long, conflicts_with = "mesh")]
    pub network: Option<String>,
    /// The network's route (default: straight, or the preset's first).
    #[arg(long, value_enum, requires = "network")]
    pub route: Option<RouteArg>,
    /// An imported tunnel mesh instead (needs `--axis`).
    #[arg(long, requires = "axis")]
    pub mesh: Option<PathBuf>,
    /// Axis CSV of the imported mesh.
    #[arg(long, requires = "mesh")]
    pub axis: Option<PathBuf>,
    /// What the ground truth ψd is measured against (`passage` needs `--scenario`).
    #[arg(long, value_enum, default_value_t = YawLabel::Axis)]
    pub label: YawLabel,
    /// CNN weights (safetensors; manifest beside it): by default the installed shipped
    /// weights, else the source tree's, as the executive's.
    #[arg(long, default_value_os_t = tunnel_models::shipped::weights_path())]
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
    /// The CNN's image of a tunnel wider than this radius (m, 1–7.5) is drawn shrunk to
    /// it, as the executive's `[envelope] cnn_shrink_above_m` does.
    #[arg(long, default_value_t = tunnel_tasks::raster::CNN_SHRINK_ABOVE_M, value_parser = shrink_radius)]
    pub cnn_shrink_above: f32,
    /// Plot ground truth and estimates against time (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write every pose as a CSV row: `s_m` (distance along the axis),
    /// `truth_rad`, `roll_rad`, `pitch_rad`, `lateral_m`, `cnn_rad`,
    /// `geometric_rad` (empty where the geometric estimator gave none),
    /// `cnn_raw_rad`, `multi_scan_rad` (empty where it gave none),
    /// `wall_distance_m` (the scan's tunnel radius as the executive measures it),
    /// `geometric_residual_m` and `gyro_yaw_rad` (the yaw the multi-scan
    /// estimate was given).
    #[arg(long)]
    pub csv: Option<PathBuf>,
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
    let tunnel = eval_tunnel(args)?;
    let mut net = YawNet::load(&args.weights)?;
    let settings = EvalSettings {
        label: args.label,
        samples: args.samples,
        seed: args.seed,
        shrink_above_m: args.cnn_shrink_above,
    };
    let eval = evaluate(&tunnel, &settings, &mut net)?;
    let report = &eval.report;
    let label = match args.label {
        YawLabel::Axis => "the smooth axis",
        YawLabel::Passage => "the passage",
    };
    println!(
        "{}: {} poses, seed {}, against {label}, shrunk above {} m; weights {}",
        tunnel.name,
        args.samples,
        args.seed,
        args.cnn_shrink_above,
        args.weights.display()
    );
    for (n, e) in [
        ("cnn", &report.cnn),
        ("cnn raw", &report.cnn_raw),
        ("geometric", &report.geometric),
        ("multi-scan", &report.multi_scan),
        ("cnn−geo", &report.cnn_vs_geometric),
    ] {
        print_errors(n, e);
    }
    for (share, e) in [
        (
            format!("near junctions (within {NEAR_JUNCTION_M} m)"),
            &report.near_junctions,
        ),
        (
            "away from junctions".to_string(),
            &report.away_from_junctions,
        ),
    ] {
        let Some(e) = e else { continue };
        println!("{share}, {} poses:", e.poses);
        for (n, e) in [
            ("  cnn", &e.cnn),
            ("  geometric", &e.geometric),
            ("  multi-scan", &e.multi_scan),
        ] {
            print_errors(n, e);
        }
    }
    if let Some(p) = &args.report {
        let file = ReportFile {
            weights: &args.weights,
            weights_sha256: weights_sha256(&args.weights)?,
            report,
        };
        std::fs::write(p, serde_json::to_string_pretty(&file)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(p) = &args.plot {
        plot(p, &eval.rows, report)?;
    }
    if let Some(p) = &args.csv {
        write_csv(p, &eval.rows).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

/// The `--report` file: the figures and the weights they are of.
#[derive(serde::Serialize)]
struct ReportFile<'a> {
    /// The weights evaluated.
    weights: &'a Path,
    /// Their SHA-256 (the manifest's, checked when they were loaded).
    weights_sha256: String,
    #[serde(flatten)]
    report: &'a tunnel_training::eval_yaw::EvalReport,
}

/// The SHA-256 of the weights file (loading them checked it is the manifest's).
fn weights_sha256(weights: &Path) -> Result<String> {
    let bytes = std::fs::read(weights).with_context(|| format!("reading {}", weights.display()))?;
    Ok(tunnel_models::weights::sha256_hex(&bytes))
}

/// `--cnn-shrink-above`: a radius the executive would accept.
fn shrink_radius(s: &str) -> Result<f32, String> {
    let m: f32 = s.parse().map_err(|e| format!("{e}"))?;
    let range = tunnel_tasks::raster::CNN_SHRINK_RANGE_M;
    range
        .contains(&m)
        .then_some(m)
        .ok_or_else(|| format!("{m} m is outside {}–{} m", range.start(), range.end()))
}

/// One estimator's line of figures.
fn print_errors(name: &str, e: &Errors) {
    println!(
        "{name:<12} rmse {:.2}°  max {:.2}°  bias {:+.2}°  failures {}  slope {:.3}  slope |ψd|<{SMALL_PSI_RAD} {:.3} ({} poses)",
        e.rmse_deg, e.max_abs_deg, e.bias_deg, e.failures, e.slope, e.slope_small, e.samples_small
    );
}

/// The tunnel of `--scenario` (default `bent`), of `--network` along
/// `--route`, or of `--mesh` and `--axis`.
fn eval_tunnel(args: &EvalYawArgs) -> Result<EvalTunnel> {
    if let Some(name) = &args.network {
        return network_tunnel(args, name);
    }
    if let (Some(m), Some(a)) = (&args.mesh, &args.axis) {
        if args.label == YawLabel::Passage {
            bail!("{PASSAGE_NEEDS_SCENARIO}");
        }
        let mut mesh = tunnel_sim::mesh::read_mesh(m)?;
        let mut axis = Some(tunnel_sim::mesh::read_axis_csv_detect(a)?);
        if let Some(o) = tunnel_bench::local_frame::local_origin(&mesh) {
            axis = tunnel_bench::local_frame::shift(&mut mesh, axis, &o)?;
        }
        let world = World::new(&mesh, axis)?;
        tunnel_bench::flight::check_axis_inside(&world).with_context(|| {
            format!(
                "the axis {} does not run inside the mesh {}",
                a.display(),
                m.display()
            )
        })?;
        return Ok(EvalTunnel {
            name: m.display().to_string(),
            world,
            radius_m: None,
            passage: None,
            junctions_s_m: Vec::new(),
        });
    }
    let mut sc = Scenario::by_name(args.scenario.as_deref().unwrap_or("bent"))?;
    if let Some(r) = args.roughness {
        sc.spec.roughness = r;
    }
    let t = sc.generate()?;
    Ok(EvalTunnel {
        name: sc.name.to_string(),
        world: World::from_tunnel(&t)?,
        radius_m: Some(sc.spec.radius_m),
        passage: (args.label == YawLabel::Passage).then(|| Passage::new(&t, sc.spec.segments)),
        junctions_s_m: Vec::new(),
    })
}

/// The network preset `name` along `--route`, with its junctions.
fn network_tunnel(args: &EvalYawArgs, name: &str) -> Result<EvalTunnel> {
    if args.label == YawLabel::Passage {
        bail!("{PASSAGE_NEEDS_SCENARIO}");
    }
    let preset = Preset::by_name(name)?;
    let kind = args.route.map_or(preset.default_route(), RouteArg::kind);
    let route = preset.route(kind)?;
    let mesh = build_mesh(&preset.spec).context("cannot mesh the network")?;
    Ok(EvalTunnel {
        name: format!("{name} ({})", kind.name()),
        world: World::new(&mesh, Some(route.axis.clone()))?,
        radius_m: Some(PRESET_RADIUS_M),
        passage: None,
        junctions_s_m: route.junctions.iter().map(|j| j.s_m).collect(),
    })
}
