//! `tunnel replay`: re-runs a recorded flight's frames on its inputs
//! ([`tunnel_recorder::replay`]). With the recorded configuration and
//! weights every command and telemetry field must come out the same, bit
//! for bit: the first difference is an error naming the frame, the field and
//! both values. With `--config` (laid over the recorded configuration key by
//! key) or `--weights` it reports how the decisions differ instead. A
//! recording with a damaged record ends non-zero as corrupt, never as a
//! replay difference, and so does one whose summary lists frames that were
//! not replayed. The report's `outcome` is the verdict the exit status gives:
//! `identical` and `cut_short` (a killed writer's file, every frame it holds
//! the same) exit 0, `corrupt` exits 1, and so does `differs` unless
//! `--config` or `--weights` asked for the comparison.

use super::replay_config::KeyChange;
use super::replay_summary::summary;
use anyhow::{Context, Result, bail};
use std::io::Write;
use std::path::{Path, PathBuf};
use tunnel_executive::{Config, Frame};
use tunnel_recorder::Recording;
use tunnel_recorder::replay::{Outcome, ReplayReport, replay};

/// Arguments of `tunnel replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The recording (MCAP, from `--record`).
    pub recording: PathBuf,
    /// Lay this configuration over the recorded one, key by key (a file
    /// holding one key changes that key only), and report the keys it changed
    /// and how the decisions differ.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Replay with these weights (a safetensors file with its manifest
    /// beside it), and report how the decisions differ.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Write the replay's report as JSON here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Draw the recording (a frame's section and circle C, ψd and the
    /// command against time) as SVG here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Runs `tunnel replay`.
pub fn run(args: &ReplayArgs) -> Result<()> {
    super::outputs::check_files(&[
        ("--report", args.report.as_deref()),
        ("--plot", args.plot.as_deref()),
    ])?;
    let rec = Recording::read(&args.recording)
        .with_context(|| format!("reading {}", args.recording.display()))?;
    if let Some(path) = &args.plot {
        tunnel_recorder::plot::write_recording_svg(path, &rec)
            .with_context(|| format!("drawing {}", path.display()))?;
    }
    let recorded =
        Config::from_toml_str(&rec.info.config_toml).context("the recording's configuration")?;
    let (mut config, config_changes) = match &args.config {
        Some(p) => super::replay_config::overlay(&rec.info.config_toml, p)?,
        None => (recorded, Vec::new()),
    };
    let compare = args.config.is_some() || args.weights.is_some();
    match &args.weights {
        Some(w) => config.estimator.weights = w.clone(),
        None if config.estimator.uses_cnn() => {
            config.estimator.weights = recorded_weights(&rec, &config.estimator.weights)
                .map_err(|e| corrupt_first(&rec, e))?;
        }
        None => {}
    }
    let mut frame = Frame::new(&config).context("building the frame")?;
    let report = replay(&rec, &config, &mut frame, !compare)?;
    let text = summary(
        &args.recording,
        &report,
        args.config.as_deref(),
        &config_changes,
    );
    // A closed stdout (`| head`) ends the printing, not the command: the outcome
    // still goes to --report and to the exit status.
    if let Err(e) = writeln!(std::io::stdout().lock(), "{text}")
        && e.kind() != std::io::ErrorKind::BrokenPipe
    {
        return Err(e).context("writing to stdout");
    }
    if let Some(path) = &args.report {
        let full = FullReport {
            report: &report,
            config_changes: &config_changes,
        };
        std::fs::write(path, serde_json::to_string_pretty(&full)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    outcome(&report, compare)
}

/// The recording's damage, then `e`, when it has some (a damaged record may
/// be why, e.g. an altered weights SHA-256 in the metadata); otherwise `e`
/// with the way round it.
fn corrupt_first(rec: &Recording, e: anyhow::Error) -> anyhow::Error {
    if rec.damage.is_empty() {
        return e.context("pass --weights to replay with others");
    }
    let list: Vec<String> = rec.damage.iter().map(ToString::to_string).collect();
    anyhow::anyhow!(
        "recording corrupt: {}; then: {e:#} (the damage may have altered what the recording names)",
        list.join("; ")
    )
}

/// The report file: the replay's and the keys `--config` changed.
#[derive(serde::Serialize)]
struct FullReport<'a> {
    #[serde(flatten)]
    report: &'a ReplayReport,
    config_changes: &'a [KeyChange],
}

/// The exit, as the report's outcome says: damage first (never a replay
/// difference), then frames the file lists that were not replayed, then the
/// first difference of a bit-for-bit replay.
fn outcome(report: &ReplayReport, compare: bool) -> Result<()> {
    if report.outcome == Outcome::Corrupt {
        if !report.damage.is_empty() {
            bail!(
                "recording corrupt: {} damaged record(s) (listed above); {} of its frames were not replayed",
                report.damage.len(),
                report.frames_not_replayed
            );
        }
        bail!(
            "{} frames the recording lists were not replayed",
            report.frames_not_replayed
        );
    }
    if let (false, Some(d)) = (compare, &report.first_difference) {
        bail!(
            "replay differs at frame {} (step {}): {}: recorded {}, replayed {}",
            d.frame,
            d.step,
            d.field.field,
            d.field.recorded,
            d.field.replayed
        );
    }
    Ok(())
}

/// The weights the recording ran: the recorded path if the file there still
/// has the recorded SHA-256, else the shipped weights if they do (a
/// recording made in another checkout); otherwise an error naming both.
fn recorded_weights(rec: &Recording, configured: &Path) -> Result<PathBuf> {
    let want = &rec.info.weights_sha256;
    let shipped = Config::default().estimator.weights;
    for candidate in [
        PathBuf::from(&rec.info.weights_path),
        configured.to_path_buf(),
        shipped,
    ] {
        if let Ok(bytes) = std::fs::read(&candidate)
            && tunnel_models::weights::sha256_hex(&bytes) == *want
        {
            return Ok(candidate);
        }
    }
    bail!(
        "no weights with the recorded SHA-256 {want} (recorded at {})",
        rec.info.weights_path
    )
}
