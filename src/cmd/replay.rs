//! `tunnel replay`: re-runs a recorded flight's frames on its inputs
//! ([`tunnel_recorder::replay`]). With the recorded configuration and
//! weights every command and telemetry field must come out the same, bit
//! for bit: the first difference is an error naming the frame, the field and
//! both values. With `--config` or `--weights` it reports how the decisions
//! differ instead.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use tunnel_executive::{Config, Frame};
use tunnel_recorder::Recording;
use tunnel_recorder::replay::{ReplayReport, replay};

/// Arguments of `tunnel replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The recording (MCAP, from `--record`).
    pub recording: PathBuf,
    /// Replay with this configuration instead of the recorded one, and
    /// report how the decisions differ.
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
    let mut config = match &args.config {
        Some(p) => Config::from_file(p)?,
        None => recorded.clone(),
    };
    let compare = args.config.is_some() || args.weights.is_some();
    match &args.weights {
        Some(w) => config.estimator.weights = w.clone(),
        None if config.estimator.uses_cnn() => {
            config.estimator.weights = recorded_weights(&rec, &config.estimator.weights)?;
        }
        None => {}
    }
    let mut frame = Frame::new(&config).context("building the frame")?;
    let report = replay(&rec, &config, &mut frame, !compare)?;
    println!("{}", summary(&args.recording, &rec, &report));
    if let Some(path) = &args.report {
        std::fs::write(path, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("writing {}", path.display()))?;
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
        "no weights with the recorded SHA-256 {want} (recorded at {}); pass --weights to replay with others",
        rec.info.weights_path
    )
}

/// The replay's outcome in a few lines.
fn summary(path: &Path, rec: &Recording, r: &ReplayReport) -> String {
    let d = &r.decisions;
    let mut s = format!(
        "{}: {} steps, {} frames replayed{}",
        path.display(),
        r.steps,
        r.frames,
        if rec.truncated {
            " (the file was cut short: read to its last whole chunk)"
        } else {
            ""
        }
    );
    if r.identical {
        s += "\nidentical: every command and telemetry field, bit for bit";
        return s;
    }
    s += &format!(
        "\ncommands differing: {} (first at frame {}); modes differing: {}\nmodes (nominal, degraded, hover): recorded {:?}, replayed {:?}",
        d.differing_commands,
        d.first_frame.map_or("-".into(), |f| f.to_string()),
        d.differing_modes,
        d.recorded_modes,
        d.replayed_modes
    );
    for (name, l) in [
        ("vx_mps", d.vx_mps),
        ("vy_mps", d.vy_mps),
        ("vz_mps", d.vz_mps),
        ("yaw_rate_radps", d.yaw_rate_radps),
        ("psi_d_rad", d.psi_d_rad),
    ] {
        s += &format!(
            "\nlargest {name} difference {} at frame {} (recorded {}, replayed {})",
            l.difference, l.frame, l.recorded, l.replayed
        );
    }
    if let Some(f) = &r.first_difference {
        s += &format!(
            "\nfirst field differing: frame {}: {}: recorded {}, replayed {}",
            f.frame, f.field.field, f.field.recorded, f.field.replayed
        );
    }
    s
}
