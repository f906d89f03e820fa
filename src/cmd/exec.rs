//! `tunnel exec`: the executive alone, for deployment on the companion board
//! or against an external hardware-in-the-loop plant.

use anyhow::{Context, Result};
use iceoryx2::prelude::*;
use std::path::{Path, PathBuf};
use tunnel_executive::config::{Config, Estimator, ReleaseMode};
use tunnel_executive::{Executive, RunSummary};
use tunnel_ipc::Bus;
use tunnel_recorder::truth::TruthSource;
use tunnel_recorder::writer::WriteCounts;
use tunnel_recorder::{RecordError, Recorder, RunInfo};
use tunnel_timing::RtReport;
use tunnel_timing::signals;

/// Arguments of `tunnel exec`.
#[derive(Debug, clap::Args)]
pub struct ExecArgs {
    /// Configuration file (TOML); defaults apply without it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override `ipc.prefix`.
    #[arg(long)]
    pub prefix: Option<String>,
    /// Override `frame.release`.
    #[arg(long, value_enum)]
    pub release: Option<ReleaseArg>,
    /// Fly on this estimator (overrides `[estimator]`; only the CNN is cross-checked).
    #[arg(long, value_enum)]
    pub estimator: Option<EstimatorArg>,
    /// Stop after this many frames.
    #[arg(long)]
    pub frames: Option<u64>,
    /// Write the run summary (counters, percentiles, budgets) as JSON here on exit.
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Record the run here (MCAP, zstd chunks): every input sample, command
    /// and telemetry, the configuration and the weights' hash; `tunnel replay`
    /// re-runs it.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// With `--record`, on the bench: also record the simulator's ground truth
    /// (`{prefix}/truth`: the true pose, ψd and offset), for Foxglove and the plots.
    #[arg(long, requires = "record")]
    pub record_truth: bool,
    /// Print the effective configuration (every key) as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
}

/// `--release`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ReleaseArg {
    /// Time-triggered at the configured rate.
    Time,
    /// Lock-step: a frame per scan.
    Data,
}

/// `--estimator`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EstimatorArg {
    /// The yaw CNN.
    Cnn,
    /// The geometric estimator.
    Geometric,
    /// Simulator ground truth (bench only).
    Truth,
    /// The CNN and the geometric estimator fused over scans with the gyro.
    #[value(name = "multi_scan")]
    MultiScan,
}

impl EstimatorArg {
    /// The configuration value.
    pub fn estimator(self) -> Estimator {
        match self {
            Self::Cnn => Estimator::Cnn,
            Self::Geometric => Estimator::Geometric,
            Self::Truth => Estimator::Truth,
            Self::MultiScan => Estimator::MultiScan,
        }
    }
}

/// The executive's configuration from `config` (the defaults without one),
/// with `prefix` in place of `ipc.prefix` when given; not yet validated.
/// What every process on the executive's bus reads its `[ipc]` from.
pub fn config_with_prefix(config: Option<&Path>, prefix: Option<&str>) -> Result<Config> {
    let mut cfg = match config {
        Some(p) => Config::from_file(p)?,
        None => Config::default(),
    };
    if let Some(p) = prefix {
        cfg.ipc.prefix = p.to_string();
    }
    Ok(cfg)
}

/// Loads the configuration and applies the command-line overrides.
pub fn load_config(args: &ExecArgs) -> Result<Config> {
    let mut cfg = config_with_prefix(args.config.as_deref(), args.prefix.as_deref())?;
    if let Some(r) = args.release {
        cfg.frame.release = match r {
            ReleaseArg::Time => ReleaseMode::Time,
            ReleaseArg::Data => ReleaseMode::Data,
        };
    }
    if let Some(e) = args.estimator {
        cfg.set_estimator(e.estimator());
    }
    cfg.validate()?;
    Ok(cfg)
}

/// The `--summary` file: the executive's run summary and the real-time setup it obtained,
/// written here and read back by `tunnel fly` as the same type.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SummaryFile {
    /// Counters, percentiles and per-task budgets of the run.
    pub summary: RunSummary,
    /// What the real-time setup obtained.
    pub rt: RtReport,
    /// The `--record` file's outcome (absent without `--record`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<RecordingOutcome>,
}

/// How the `--record` file ended: what it holds, or why it stopped.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RecordingOutcome {
    /// Steps written (before the failure, if one came).
    pub steps: u64,
    /// The write failure that ended the recording mid-run (`None`: closed whole).
    pub failure: Option<String>,
}

/// Runs the executive until SIGINT/SIGTERM (or `--frames`).
pub fn run(args: &ExecArgs) -> Result<()> {
    signals::install_termination_handler();
    let cfg = load_config(args)?;
    if args.print_config {
        print!("{}", cfg.to_toml_with_unset());
        return Ok(());
    }
    super::outputs::check_files(&[
        ("--summary", args.summary.as_deref()),
        ("--record", args.record.as_deref()),
    ])?;
    // A stop asked for while the ports open interrupts their opening: that is the
    // stop, not an error to report.
    let bus = match Bus::<ipc::Service>::open_at(
        "tunnel-exec",
        &cfg.ipc.prefix,
        cfg.ipc.root_path.as_deref(),
    ) {
        Err(_) if signals::termination_requested() => return Ok(()),
        bus => bus?,
    };
    let mut exec = match Executive::new(cfg.clone(), &bus) {
        Err(_) if signals::termination_requested() => return Ok(()),
        exec => exec.with_context(|| "building the executive".to_string())?,
    };
    // Started before the real-time setup: the recorder thread keeps the
    // process's ordinary scheduling.
    let recorder = match &args.record {
        Some(path) => Some(start_recorder(&mut exec, &cfg, path, args.record_truth)?),
        None => None,
    };
    let rt = tunnel_timing::rt::apply(&cfg.rt)?;
    for w in &rt.warnings {
        tracing::warn!("real-time setup: {w}");
    }
    // A late release means starvation only on SCHED_FIFO.
    exec.judge_release_lateness(rt.policy == "SCHED_FIFO");
    tracing::info!(
        prefix = %cfg.ipc.prefix,
        release = ?cfg.frame.release,
        estimator = cfg.estimator.primary.name(),
        epoch = exec.epoch(),
        "executive running"
    );
    let summary = exec.run(args.frames)?;
    tracing::info!(
        frames = summary.frames,
        hover = summary.hover_frames,
        overruns = summary.overruns,
        stalls = summary.stalls,
        scan_writer_changes = summary.scan_writer_changes,
        "executive stopped (last command: Hover, stopped)"
    );
    let finished = recorder.map(Recorder::finish);
    let recording = finished.as_ref().map(|r| recording_outcome(r, &summary));
    if let Some(path) = &args.summary {
        let file = SummaryFile {
            summary,
            rt,
            recording,
        };
        std::fs::write(path, serde_json::to_string_pretty(&file)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    // The summary is written first: a failed recording does not lose it.
    if let Some(Err(e)) = finished {
        return Err(e).context("the recording");
    }
    Ok(())
}

/// The recording's outcome for the summary (and the log when it closed whole).
fn recording_outcome(
    finished: &Result<WriteCounts, RecordError>,
    summary: &RunSummary,
) -> RecordingOutcome {
    match finished {
        Ok(counts) => {
            tracing::info!(
                steps = counts.steps,
                messages = counts.messages,
                dropped_frames = summary.record_dropped_frames,
                "recording closed"
            );
            RecordingOutcome {
                steps: counts.steps,
                failure: None,
            }
        }
        Err(e) => RecordingOutcome {
            steps: match e {
                RecordError::WriteFailed { steps_written, .. } => *steps_written,
                _ => 0,
            },
            failure: Some(e.to_string()),
        },
    }
}

/// Lock-step: how long a frame waits for the recorder to make room, well under the
/// plant's 1 s wait for each command; a lock-step flight runs many times faster than real
/// time, and its recorder, on an ordinary thread, can fall behind on a loaded machine.
const LOCK_STEP_RECORDER_WAIT: std::time::Duration = std::time::Duration::from_millis(250);

/// Taps the executive and starts the recorder thread writing `path` (in lock-step, a
/// frame waits for the recorder rather than drop a step).
fn start_recorder(
    exec: &mut Executive<ipc::Service>,
    cfg: &Config,
    path: &Path,
    truth: bool,
) -> Result<Recorder> {
    let info = RunInfo::of(cfg, env!("CARGO_PKG_VERSION"))?;
    let reader = exec.tap(tunnel_executive::tap::DEFAULT_CAPACITY);
    if cfg.frame.release == ReleaseMode::Data {
        exec.wait_for_recorder_in_lock_step(LOCK_STEP_RECORDER_WAIT);
    }
    let truth = truth.then(|| TruthSource {
        prefix: cfg.ipc.prefix.clone(),
        root: cfg.ipc.root_path.clone(),
    });
    Recorder::start(reader, path, &info, truth)
        .with_context(|| format!("recording to {}", path.display()))
}
