//! The CNN's training set made in the simulator: random tunnels
//! ([`crate::yaw_samples::random_tunnel_spec`]), random poses in each, both
//! LiDARs with noise, the executive's own fusion and raster, written as
//! `*.tyaw` files ([`crate::dataset`]) with a [`DatasetInfo`] beside them.
//!
//! ```no_run
//! use tunnel_training::generate::{DatasetKind, DatasetSpec, generate_dataset, roughness_range};
//! use tunnel_training::yaw_samples::YawLabel;
//!
//! let spec = DatasetSpec {
//!     samples: 1000,
//!     seed: 1,
//!     per_tunnel: 200,
//!     roughness: roughness_range(0.0, 0.4)?,
//!     label: YawLabel::Axis,
//!     kind: DatasetKind::Tunnels,
//! };
//! let written = generate_dataset(&spec, "ds".as_ref(), &|_| {})?;
//! assert_eq!(written.samples, 1000);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::dataset::{DatasetError, DatasetWriter, encode_record};
use crate::network_samples::{network_samples, random_network};
use crate::yaw_samples::{
    YawLabel, YawSample, YawSamplesError, random_tunnel_spec, tunnel_samples,
};

/// Tunnels per `*.tyaw` file: files are written in order, so the result does
/// not depend on thread scheduling.
const TUNNELS_PER_FILE: usize = 50;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetSpec {
    /// Number of samples.
    pub samples: usize,
    /// Seed of tunnels, poses and noise (the same seed gives the same files).
    pub seed: u64,
    /// Poses per tunnel.
    pub per_tunnel: usize,
    /// Tunnel roughness range ([`roughness_range`]).
    pub roughness: RangeInclusive<f64>,
    /// What the ψd label is measured against.
    pub label: YawLabel,
    /// Where the poses are taken.
    pub kind: DatasetKind,
}

/// Where a dataset's poses are taken.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum DatasetKind {
    /// Random swept tunnels (the paper's training set, `random_tunnel_spec`).
    #[default]
    Tunnels,
    /// Random networks: galleries, crossings, forks, chambers, dead ends
    /// (`random_network`; axis labels only).
    Networks,
}

impl DatasetKind {
    /// `tunnels` or `networks`, as `--kind` takes it.
    pub fn name(self) -> &'static str {
        match self {
            DatasetKind::Tunnels => "tunnels",
            DatasetKind::Networks => "networks",
        }
    }
}

/// What [`generate_dataset`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Written {
    /// Samples written.
    pub samples: usize,
    /// Tunnels they were taken in.
    pub tunnels: usize,
    /// Bytes of records.
    pub bytes: u64,
}

/// Errors of generating a dataset and of its description.
#[derive(Debug, thiserror::Error)]
pub enum GenerateDatasetError {
    /// The roughness range is not one the tunnel generator accepts.
    #[error("--roughness-min {min} and --roughness-max {max} must satisfy 0 ≤ min ≤ max ≤ 0.5")]
    Roughness {
        /// Smallest roughness asked for.
        min: f64,
        /// Largest roughness asked for.
        max: f64,
    },
    /// Samples or poses per tunnel is zero.
    #[error("--samples and --per-tunnel must be positive")]
    Empty,
    /// Networks are labelled against their routes' axes only.
    #[error("--kind networks takes --label axis only (a network has no passage label)")]
    NetworkLabel,
    /// A sample could not be made.
    #[error(transparent)]
    Samples(#[from] YawSamplesError),
    /// A record or file could not be written.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// `dataset.json` could not be read or written.
    #[error("{action} {}", path.display())]
    Io {
        /// `reading` or `writing`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// `dataset.json` is not a description of this form.
    #[error("parsing {}", path.display())]
    Info {
        /// The file.
        path: PathBuf,
        /// The parse error.
        #[source]
        source: serde_json::Error,
    },
}

/// The roughness range of `--roughness-min`/`--roughness-max`, checked
/// against what the tunnel generator accepts (0 ≤ min ≤ max ≤ 0.5).
pub fn roughness_range(min: f64, max: f64) -> Result<RangeInclusive<f64>, GenerateDatasetError> {
    if !(0.0 <= min && min <= max && max <= 0.5) {
        return Err(GenerateDatasetError::Roughness { min, max });
    }
    Ok(min..=max)
}

/// Writes `spec.samples` samples into the folder `out` (which must exist) as
/// `part-NNNN.tyaw` files; `progress` is called with the number of samples
/// each tunnel added (from the worker threads).
pub fn generate_dataset(
    spec: &DatasetSpec,
    out: &Path,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Written, GenerateDatasetError> {
    if spec.samples == 0 || spec.per_tunnel == 0 {
        return Err(GenerateDatasetError::Empty);
    }
    if spec.kind == DatasetKind::Networks && spec.label != YawLabel::Axis {
        return Err(GenerateDatasetError::NetworkLabel);
    }
    remove_parts(out)?;
    let tunnels = spec.samples.div_ceil(spec.per_tunnel);
    let mut written = Written {
        samples: 0,
        tunnels,
        bytes: 0,
    };
    for (file_index, first) in (0..tunnels).step_by(TUNNELS_PER_FILE).enumerate() {
        let last = (first + TUNNELS_PER_FILE).min(tunnels);
        let records: Vec<Result<(usize, Vec<u8>), GenerateDatasetError>> = (first..last)
            .into_par_iter()
            .map(|t| {
                let r = tunnel_records(spec, t);
                if let Ok((n, _)) = &r {
                    progress(*n as u64);
                }
                r
            })
            .collect();
        let path = out.join(format!("part-{file_index:04}.tyaw"));
        let mut w = DatasetWriter::create(&path)?;
        for r in records {
            let (n, buf) = r?;
            // Records are self-delimiting: one write per tunnel, counted as n.
            w.write_record(&buf)?;
            written.samples += n;
            written.bytes += buf.len() as u64;
        }
        w.finish()?;
    }
    Ok(written)
}

/// Removes the `*.tyaw` files an earlier dataset left in `out`: a smaller set
/// written over a larger one would otherwise keep the larger one's last parts,
/// which training reads as if they were this set's.
fn remove_parts(out: &Path) -> Result<(), GenerateDatasetError> {
    let parts = match crate::dataset::tyaw_files(out) {
        Ok(parts) => parts,
        Err(DatasetError::Empty(_)) => return Ok(()),
        Err(e) => return Err(e.into()),
    };
    for path in parts {
        std::fs::remove_file(&path).map_err(|source| DatasetError::Io { path, source })?;
    }
    Ok(())
}

/// The samples of tunnel `t` of `spec` (`t` < `spec.samples.div_ceil(spec.per_tunnel)`),
/// exactly those [`generate_dataset`] writes for it.
pub fn dataset_tunnel_samples(
    spec: &DatasetSpec,
    t: usize,
) -> Result<Vec<YawSample>, GenerateDatasetError> {
    let seed = spec.seed.wrapping_mul(1_000_003).wrapping_add(t as u64);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let want = spec
        .per_tunnel
        .min(spec.samples.saturating_sub(t * spec.per_tunnel));
    Ok(match spec.kind {
        DatasetKind::Tunnels => {
            let tunnel = random_tunnel_spec(&mut rng, seed, &spec.roughness);
            tunnel_samples(&tunnel, want, seed ^ 0x5eed, spec.label)?
        }
        DatasetKind::Networks => {
            let network = random_network(&mut rng, seed, &spec.roughness);
            network_samples(&network, want, seed ^ 0x5eed)?
        }
    })
}

/// The encoded records of tunnel `t` of `spec`, and how many they are.
fn tunnel_records(spec: &DatasetSpec, t: usize) -> Result<(usize, Vec<u8>), GenerateDatasetError> {
    let samples = dataset_tunnel_samples(spec, t)?;
    let mut buf = Vec::with_capacity(samples.len() * 3000);
    for s in &samples {
        encode_record(&s.meta, &s.image[..], &mut buf)?;
    }
    Ok((samples.len(), buf))
}

/// How a dataset folder was made, written beside its `*.tyaw` files as
/// `dataset.json` (so training records the seed in the manifest).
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
    /// `--kind` (`tunnels` for a folder written before it existed).
    #[serde(default)]
    pub kind: DatasetKind,
}

impl DatasetInfo {
    /// Where the description of dataset folder `dir` lies.
    pub fn path(dir: &Path) -> PathBuf {
        dir.join("dataset.json")
    }

    /// The description of `dir`, if it has one (datasets from before it
    /// existed do not).
    pub fn read(dir: &Path) -> Result<Option<DatasetInfo>, GenerateDatasetError> {
        let path = Self::path(dir);
        match std::fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text)
                .map(Some)
                .map_err(|source| GenerateDatasetError::Info { path, source }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(source) => Err(GenerateDatasetError::Io {
                action: "reading",
                path,
                source,
            }),
        }
    }

    /// Writes the description into `dir` and returns its path.
    pub fn write(&self, dir: &Path) -> Result<PathBuf, GenerateDatasetError> {
        let path = Self::path(dir);
        let json =
            serde_json::to_string_pretty(self).map_err(|source| GenerateDatasetError::Info {
                path: path.clone(),
                source,
            })?;
        std::fs::write(&path, json).map_err(|source| GenerateDatasetError::Io {
            action: "writing",
            path: path.clone(),
            source,
        })?;
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::{DatasetInfo, DatasetKind, roughness_range};

    #[test]
    fn a_description_from_before_the_kind_reads_as_tunnels() {
        let old = r#"{"seed":1,"samples":10,"per_tunnel":5,"roughness":[0.0,0.4],"label":"axis"}"#;
        let info: DatasetInfo = serde_json::from_str(old).expect("parses");
        assert_eq!(info.kind, DatasetKind::Tunnels);
        let new = old.replace("}", r#","kind":"networks"}"#);
        let info: DatasetInfo = serde_json::from_str(&new).expect("parses");
        assert_eq!(info.kind, DatasetKind::Networks);
    }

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
