//! `tunnel faults`: the fault campaign. Flies a scenario once per fault, the fault injected
//! by the bench at a fixed simulated time, judges every flight against the safety case's
//! table (`tunnel_bench::fault_expect`), prints the table and writes it as JSON and
//! Markdown; fails when any fault fails.

use anyhow::{Context, Result, bail};
use std::path::PathBuf;
use tunnel_bench::campaign::{Campaign, write_biased_weights};
use tunnel_bench::child::{ScratchDir, unique_prefix};
use tunnel_bench::fault::Fault;
use tunnel_bench::fault_expect::Thresholds;
use tunnel_bench::fault_table::CampaignReport;
use tunnel_bench::flight::{Course, Flight};
use tunnel_executive::config::Config;
use tunnel_sim::vehicle::PlantTiming;
use tunnel_timing::signals;

/// The configuration the campaign flies with unless `--config` names another: SCHED_FIFO on
/// its own CPU, as deployed.
const DEFAULT_CONFIG: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/fly-rt.toml");

/// Arguments of `tunnel faults`.
#[derive(Debug, clap::Args)]
pub struct FaultsArgs {
    /// Scenario preset to fly (the wide-tunnel fault flies its own straight 12 m tunnel).
    #[arg(long, default_value = "double-s")]
    pub scenario: String,
    /// Only these faults, comma-separated (default: all of them).
    #[arg(long, value_parser = parse_faults)]
    pub only: Option<Faults>,
    /// Write the table as JSON here.
    #[arg(long)]
    pub report: PathBuf,
    /// Write the table as Markdown here.
    #[arg(long)]
    pub markdown: PathBuf,
    /// Executive configuration (TOML; default configs/fly-rt.toml). The bench sets its
    /// prefix, release mode and, for the CNN fault, its weights.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Simulated time of injection, s.
    #[arg(long, default_value_t = 2.0)]
    pub at: f64,
    /// Simulated time flown after the injection, s.
    #[arg(long, default_value_t = 3.0)]
    pub observe: f64,
    /// Seed of sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Time-triggered executive and real-time plant instead of lock-step.
    #[arg(long)]
    pub realtime: bool,
}

/// A list of faults (`--only`).
#[derive(Debug, Clone)]
pub struct Faults(pub Vec<Fault>);

fn parse_faults(text: &str) -> Result<Faults, String> {
    let v = Fault::parse_list(text).map_err(|e| e.to_string())?;
    if v.is_empty() {
        return Err("name at least one fault".into());
    }
    Ok(Faults(v))
}

/// Longest `--at` and `--observe`, s (an hour each: a fault's flight stays well
/// inside the day the plant flies at most).
const MAX_PHASE_S: f64 = 3600.0;

/// Runs the campaign.
pub fn run(args: &FaultsArgs) -> Result<()> {
    signals::install_termination_handler();
    super::outputs::check_files(&[
        ("--report", Some(args.report.as_path())),
        ("--markdown", Some(args.markdown.as_path())),
    ])?;
    for (flag, v, min) in [("--at", args.at, 0.5), ("--observe", args.observe, 0.5)] {
        if !(v.is_finite() && (min..=MAX_PHASE_S).contains(&v)) {
            bail!("{flag} must be within {min}..={MAX_PHASE_S} s");
        }
    }
    let faults = args.only.clone().map_or(Fault::ALL.to_vec(), |f| f.0);
    let flight = Flight::new(&Course::Scenario(args.scenario.clone()), None)?;
    let dir = ScratchDir::create(&unique_prefix("faults").replace('/', "-"))?;
    let config_path = args.config.clone().unwrap_or_else(|| DEFAULT_CONFIG.into());
    let mut cfg = Config::from_file(&config_path)?;
    let (vmax, vmin) = flight.speed_law;
    cfg.set_speed_law(vmax as f32, vmin as f32);
    cfg.validate()?;
    let exec_config = dir.path().join("exec.toml");
    std::fs::write(&exec_config, cfg.to_toml())?;
    let biased_weights = dir.path().join("yaw_cnn_biased.safetensors");
    write_biased_weights(&cfg.estimator.weights, &biased_weights)
        .context("writing the biased CNN weights")?;
    cfg.estimator.weights = biased_weights;
    let biased_config = dir.path().join("exec-biased.toml");
    std::fs::write(&biased_config, cfg.to_toml())?;
    let rate_hz = flight.lidars.0.rate_hz;
    let timeout_s = PlantTiming::default().command_timeout_s;
    let thresholds = Thresholds {
        stale_scan_frames: cfg.health.stale_scan_frames.into(),
        stale_imu_frames: cfg.health.stale_imu_frames.into(),
        overrun_frames: cfg.health.overrun_frames.into(),
        command_timeout_frames: (timeout_s * rate_hz).ceil() as u64,
    };
    let campaign = Campaign {
        exe: std::env::current_exe().context("locating the tunnel executable")?,
        course: vec!["--scenario".into(), args.scenario.clone()],
        exec_config,
        biased_config,
        at_s: args.at,
        observe_s: args.observe,
        seed: args.seed,
        realtime: args.realtime,
        hog_cpu: cfg.rt.cpu,
        hog_priority: cfg
            .rt
            .priority
            .map_or(1, |p| i32::from(p).saturating_add(1).min(99)),
        thresholds,
        scratch: dir.path().to_path_buf(),
    };
    let mut results = Vec::with_capacity(faults.len());
    for f in faults {
        if signals::termination_requested() {
            bail!("stopped by a signal");
        }
        eprintln!("fault {} ...", f.name());
        results.push(
            campaign
                .run(f)
                .with_context(|| format!("flying {}", f.name()))?,
        );
    }
    let release = if args.realtime {
        "time-triggered"
    } else {
        "lock-step"
    };
    let report = CampaignReport::new(
        &args.scenario,
        args.at,
        args.observe,
        release,
        thresholds,
        results,
    );
    print!("{}", report.text());
    std::fs::write(&args.report, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", args.report.display()))?;
    std::fs::write(&args.markdown, report.markdown())
        .with_context(|| format!("writing {}", args.markdown.display()))?;
    if report.failed > 0 {
        bail!("{} of {} faults failed", report.failed, report.faults.len());
    }
    Ok(())
}
