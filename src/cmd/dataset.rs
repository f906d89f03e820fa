//! `tunnel dataset`: the CNN's training set, made in the simulator
//! (random tunnels, random poses, both LiDARs with noise, the executive's own
//! fusion and raster), written compactly as `*.tyaw` files.

use crate::bench::yaw_samples::{PAPER_ROUGHNESS, YawLabel, random_tunnel_spec, tunnel_samples};
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use tunnel_models::dataset::{DatasetWriter, encode_record};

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
    /// Output folder (created; existing `*.tyaw` files in it are replaced).
    #[arg(long)]
    pub out: PathBuf,
}

/// How a dataset folder was made, written beside its `*.tyaw` files as
/// `dataset.json` (so `tunnel train` records the seed in the manifest).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DatasetInfo {
    /// `--seed`.
    pub seed: u64,
    /// Samples written.
    pub samples: usize,
    /// `--per-tunnel`.
    pub per_tunnel: usize,
    /// `--roughness-min` and `--roughness-max`.
    pub roughness: [f64; 2],
    /// `--label`.
    pub label: YawLabel,
}

impl DatasetInfo {
    /// Where the description of dataset folder `dir` lies.
    pub fn path(dir: &Path) -> PathBuf {
        dir.join("dataset.json")
    }

    /// The description of `dir`, if it has one (datasets from before it
    /// existed do not).
    pub fn read(dir: &Path) -> Result<Option<DatasetInfo>> {
        let path = Self::path(dir);
        match std::fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text)
                .map(Some)
                .with_context(|| format!("parsing {}", path.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
        }
    }
}

/// The roughness range of `--roughness-min`/`--roughness-max`, checked
/// against what the tunnel generator accepts (0 ≤ min ≤ max ≤ 0.5).
pub fn roughness_range(min: f64, max: f64) -> Result<RangeInclusive<f64>> {
    if !(0.0 <= min && min <= max && max <= 0.5) {
        bail!("--roughness-min {min} and --roughness-max {max} must satisfy 0 ≤ min ≤ max ≤ 0.5");
    }
    Ok(min..=max)
}

/// Generates the dataset.
pub fn run(args: &DatasetArgs) -> Result<()> {
    if args.samples == 0 || args.per_tunnel == 0 {
        bail!("--samples and --per-tunnel must be positive");
    }
    let roughness = roughness_range(args.roughness_min, args.roughness_max)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let tunnels = args.samples.div_ceil(args.per_tunnel);
    let bar = ProgressBar::new(args.samples as u64).with_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} samples ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    // One file per batch of tunnels, written in order, so the result does
    // not depend on thread scheduling.
    const TUNNELS_PER_FILE: usize = 50;
    let mut written = 0usize;
    let mut bytes = 0u64;
    for (file_index, first) in (0..tunnels).step_by(TUNNELS_PER_FILE).enumerate() {
        let last = (first + TUNNELS_PER_FILE).min(tunnels);
        let records: Vec<Result<(usize, Vec<u8>)>> = (first..last)
            .into_par_iter()
            .map(|t| {
                let seed = args.seed.wrapping_mul(1_000_003).wrapping_add(t as u64);
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let spec = random_tunnel_spec(&mut rng, seed, &roughness);
                let want = args.per_tunnel.min(args.samples - t * args.per_tunnel);
                let samples = tunnel_samples(&spec, want, seed ^ 0x5eed, args.label)?;
                let mut buf = Vec::with_capacity(samples.len() * 3000);
                for s in &samples {
                    encode_record(&s.meta, &s.image[..], &mut buf)?;
                }
                bar.inc(samples.len() as u64);
                Ok((samples.len(), buf))
            })
            .collect();
        let path = args.out.join(format!("part-{file_index:04}.tyaw"));
        let mut w = DatasetWriter::create(&path)?;
        for r in records {
            let (n, buf) = r?;
            // Records are self-delimiting: one write per tunnel, counted as n.
            w.write_record(&buf)?;
            written += n;
            bytes += buf.len() as u64;
        }
        w.finish()?;
    }
    bar.finish_and_clear();
    let info = DatasetInfo {
        seed: args.seed,
        samples: written,
        per_tunnel: args.per_tunnel,
        roughness: [args.roughness_min, args.roughness_max],
        label: args.label,
    };
    let info_path = DatasetInfo::path(&args.out);
    std::fs::write(&info_path, serde_json::to_string_pretty(&info)?)
        .with_context(|| format!("writing {}", info_path.display()))?;
    println!(
        "wrote {written} samples from {tunnels} tunnels to {} ({:.1} MB, {:.0} B per sample)",
        args.out.display(),
        bytes as f64 / 1e6,
        bytes as f64 / written.max(1) as f64
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::roughness_range;

    #[test]
    fn roughness_range_accepts_the_generator_range_only() {
        assert_eq!(roughness_range(0.0, 0.4).ok(), Some(0.0..=0.4));
        assert_eq!(roughness_range(0.3, 0.3).ok(), Some(0.3..=0.3));
        for (lo, hi) in [
            (0.3, 0.2),
            (-0.1, 0.2),
            (0.1, 0.6),
            (f64::NAN, 0.4),
            (0.0, f64::NAN),
        ] {
            let e = roughness_range(lo, hi).err().map(|e| e.to_string());
            assert!(
                e.as_deref().is_some_and(|m| m.contains("--roughness-min")),
                "{lo}..{hi}: {e:?}"
            );
        }
    }
}
