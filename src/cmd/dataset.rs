//! `tunnel dataset`: the CNN's training set, made in the simulator
//! (`tunnel_training::generate`), written compactly as `*.tyaw` files with a
//! `dataset.json` beside them.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use tunnel_training::generate::{
    DatasetInfo, DatasetKind, DatasetSpec, generate_dataset, roughness_range,
};
use tunnel_training::yaw_samples::{PAPER_ROUGHNESS, YawLabel};

/// Arguments of `tunnel dataset`.
#[derive(Debug, clap::Args)]
pub struct DatasetArgs {
    /// Number of samples.
    #[arg(long)]
    pub samples: usize,
    /// Seed of tunnels, poses and noise (the same seed gives the same files).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Poses per tunnel (paper: several hundred).
    #[arg(long, default_value_t = 200)]
    pub per_tunnel: usize,
    /// Smallest tunnel roughness (peak wall displacement over radius).
    #[arg(long, default_value_t = *PAPER_ROUGHNESS.start())]
    pub roughness_min: f64,
    /// Largest tunnel roughness (the generator allows at most 0.5).
    #[arg(long, default_value_t = *PAPER_ROUGHNESS.end())]
    pub roughness_max: f64,
    /// What the ψd label is measured against.
    #[arg(long, value_enum, default_value_t = YawLabel::Axis)]
    pub label: YawLabel,
    /// Where the poses are taken: random tunnels, or random networks (galleries,
    /// crossings, forks, chambers with pockets, dead ends; `--per-tunnel` poses each).
    #[arg(long, value_enum, default_value_t = DatasetKind::Tunnels)]
    pub kind: DatasetKind,
    /// Output folder (created; existing `*.tyaw` files in it are replaced).
    #[arg(long)]
    pub out: PathBuf,
}

/// Generates the dataset.
pub fn run(args: &DatasetArgs) -> Result<()> {
    if args.samples == 0 || args.per_tunnel == 0 {
        anyhow::bail!("--samples and --per-tunnel must be positive");
    }
    let spec = DatasetSpec {
        samples: args.samples,
        seed: args.seed,
        per_tunnel: args.per_tunnel,
        roughness: roughness_range(args.roughness_min, args.roughness_max)?,
        label: args.label,
        kind: args.kind,
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let bar = ProgressBar::new(args.samples as u64).with_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} samples ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let written = generate_dataset(&spec, &args.out, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    let info = DatasetInfo {
        seed: args.seed,
        samples: written.samples,
        per_tunnel: args.per_tunnel,
        roughness: [args.roughness_min, args.roughness_max],
        label: args.label,
        kind: args.kind,
    };
    info.write(&args.out)?;
    println!(
        "wrote {} samples from {} {} to {} ({:.1} MB, {:.0} B per sample)",
        written.samples,
        written.tunnels,
        args.kind.name(),
        args.out.display(),
        written.bytes as f64 / 1e6,
        written.bytes as f64 / written.samples.max(1) as f64
    );
    Ok(())
}
