//! Weights on disk: `NAME.safetensors` (the 16 variables of
//! [`crate::arch::var_shapes`], f32) with a JSON manifest `NAME.json` beside
//! it ([`Manifest`]: architecture version, normalisation, how it was trained,
//! and the SHA-256 of the safetensors file).
//!
//! Loading checks both files exist, the manifest's architecture version and
//! output calibration ([`crate::calibration`]), that
//! the safetensors file's SHA-256 is the manifest's, and that every tensor is
//! present with its expected shape; each failure is a [`WeightsError`] naming
//! the file. A manifest is written with [`write_manifest`], which hashes the
//! weights file beside it. The values are read as they are stored
//! (little-endian f32), bit for bit.
//!
//! ```
//! use tunnel_models::weights::load_weights;
//!
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/weights/yaw_cnn.safetensors");
//! let w = load_weights(path)?;
//! assert_eq!(w.tensors["c1.weight"].shape, [8, 3, 3, 3]);
//! assert_eq!(w.values("l4.bias")?.len(), 1);
//! # Ok::<(), tunnel_models::weights::WeightsError>(())
//! ```

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use safetensors::{Dtype, SafeTensors};
use serde::{Deserialize, Serialize};

use crate::arch::{ARCH_VERSION, Normalisation, PARAM_COUNT, var_shapes};
use crate::calibration::{Calibration, CalibrationError};

/// How a set of weights was produced (all informational).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingInfo {
    /// Seed of the generated training set, when known.
    pub dataset_seed: Option<u64>,
    /// Samples in the whole dataset (training + validation).
    pub dataset_samples: u64,
    /// Samples used for training.
    pub train_samples: u64,
    /// Samples used for validation.
    pub val_samples: u64,
    /// Seed of the weight initialisation and shuffling.
    pub init_seed: u64,
    /// Epochs run.
    pub epochs_run: u32,
    /// Epoch (1-based) whose weights were kept; 0 = untrained.
    pub best_epoch: u32,
    /// Validation RMSE of ψd at the kept epoch, degrees (NaN/None if untrained).
    pub val_rmse_deg: Option<f32>,
    /// Free text: optimizer, learning rate, batch size, command line, ...
    pub method: String,
}

/// The manifest stored beside the safetensors file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Must equal [`ARCH_VERSION`] to load.
    pub arch_version: u32,
    /// Number of parameters (informational, checked against the tensors).
    pub param_count: usize,
    /// Input and output scaling the weights were trained with.
    pub normalisation: Normalisation,
    /// How the weights were produced.
    pub training: TrainingInfo,
    /// The map from the network's raw ψd to the ψd it reports
    /// ([`crate::calibration`]); none is the identity. Checked on load.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Calibration>,
    /// SHA-256 of the safetensors file, lower-case hex (set by
    /// [`write_manifest`]); weights that do not match are refused.
    #[serde(default)]
    pub sha256: String,
}

impl Manifest {
    /// A manifest for the current architecture.
    pub fn new(normalisation: Normalisation, training: TrainingInfo) -> Self {
        Self {
            arch_version: ARCH_VERSION,
            param_count: PARAM_COUNT,
            normalisation,
            training,
            calibration: None,
            sha256: String::new(),
        }
    }
}

/// SHA-256 of `bytes`, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Writes `manifest` beside the safetensors file `weights` (`x.json`), with
/// the SHA-256 of that file as it is on disk now.
pub fn write_manifest(weights: &Path, manifest: &Manifest) -> Result<(), WeightsError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| WeightsError::Io { path, source }
    };
    let bytes = std::fs::read(weights).map_err(io(weights))?;
    let manifest = Manifest {
        sha256: sha256_hex(&bytes),
        ..manifest.clone()
    };
    let mpath = manifest_path(weights);
    let json =
        serde_json::to_string_pretty(&manifest).map_err(|source| WeightsError::Manifest {
            path: mpath.clone(),
            source,
        })?;
    std::fs::write(&mpath, json + "\n").map_err(io(&mpath))
}

/// Errors of loading weights.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    /// The weights file does not exist.
    #[error("weights file {0} is missing")]
    Missing(PathBuf),
    /// The weights' manifest does not exist beside them.
    #[error(
        "weights file {path}: its manifest {manifest} is missing (a safetensors file's JSON \
         manifest lies beside it, named after it)"
    )]
    MissingManifest {
        /// The weights file.
        path: PathBuf,
        /// The manifest it needs.
        manifest: PathBuf,
    },
    /// A file could not be read.
    #[error("weights file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The manifest is not valid JSON of the expected form.
    #[error("manifest {path}: {source}")]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// The parse error.
        source: serde_json::Error,
    },
    /// The manifest's architecture version is not [`ARCH_VERSION`].
    #[error("{path}: architecture version {found}, this build needs {ARCH_VERSION}")]
    Version {
        /// The manifest file.
        path: PathBuf,
        /// Version in the manifest.
        found: u32,
    },
    /// The manifest's output calibration is absurd (non-finite, not
    /// monotone, ...).
    #[error("{path}: {source}")]
    Calibration {
        /// The manifest file.
        path: PathBuf,
        /// What is wrong with it.
        source: CalibrationError,
    },
    /// The safetensors file cannot be parsed.
    #[error("safetensors {path}: {source}")]
    Safetensors {
        /// The safetensors file.
        path: PathBuf,
        /// The parser's error.
        source: safetensors::SafeTensorError,
    },
    /// The manifest names no SHA-256 of the weights.
    #[error("{path}: the manifest has no sha256 of the weights (write it with write_manifest)")]
    NoHash {
        /// The manifest file.
        path: PathBuf,
    },
    /// The weights file is not the one the manifest describes.
    #[error("{path}: SHA-256 {found} is not the manifest's {expected}")]
    HashMismatch {
        /// The safetensors file.
        path: PathBuf,
        /// SHA-256 in the manifest.
        expected: String,
        /// SHA-256 of the file.
        found: String,
    },
    /// A variable of the network is not in the file.
    #[error("{path}: tensor `{name}` is missing")]
    MissingTensor {
        /// The safetensors file.
        path: PathBuf,
        /// Variable name.
        name: String,
    },
    /// A variable holds NaN or infinite values (training that diverged): a
    /// network that cannot give a number is no estimator.
    #[error("{path}: tensor `{name}` holds {count} non-finite values (NaN or infinite)")]
    NonFinite {
        /// The safetensors file.
        path: PathBuf,
        /// Variable name.
        name: String,
        /// How many of its values are not finite.
        count: usize,
    },
    /// A variable has the wrong shape or dtype.
    #[error("{path}: tensor `{name}` has shape {found:?} ({dtype}), expected {expected:?} (f32)")]
    Shape {
        /// The safetensors file.
        path: PathBuf,
        /// Variable name.
        name: String,
        /// Shape found.
        found: Vec<usize>,
        /// dtype found.
        dtype: String,
        /// Shape expected.
        expected: Vec<usize>,
    },
}

/// The manifest path beside a safetensors path (`x.safetensors` → `x.json`).
pub fn manifest_path(weights: &Path) -> PathBuf {
    weights.with_extension("json")
}

/// One variable of the network: its shape and its values, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightTensor {
    /// Conv weights `(out, in, 3, 3)`, linear weights `(out, in)`, biases `(out,)`.
    pub shape: Vec<usize>,
    /// `shape.iter().product()` values, row-major.
    pub values: Vec<f32>,
}

/// Weights read and checked from disk.
pub struct LoadedWeights {
    /// Every variable, by name, shapes checked.
    pub tensors: HashMap<String, WeightTensor>,
    /// The manifest.
    pub manifest: Manifest,
    /// The safetensors file it came from.
    pub path: PathBuf,
}

impl LoadedWeights {
    /// The values of one variable, flattened (row-major).
    pub fn values(&self, name: &str) -> Result<Vec<f32>, WeightsError> {
        self.tensors
            .get(name)
            .map(|t| t.values.clone())
            .ok_or_else(|| WeightsError::MissingTensor {
                path: self.path.clone(),
                name: name.to_string(),
            })
    }
}

/// Reads `path` and its manifest and checks version and shapes.
pub fn load_weights(path: impl AsRef<Path>) -> Result<LoadedWeights, WeightsError> {
    let path = path.as_ref().to_path_buf();
    let mpath = manifest_path(&path);
    if !path.is_file() {
        return Err(WeightsError::Missing(path));
    }
    if !mpath.is_file() {
        return Err(WeightsError::MissingManifest {
            path,
            manifest: mpath,
        });
    }
    let manifest = read_manifest(&mpath)?;
    let bytes = std::fs::read(&path).map_err(|source| WeightsError::Io {
        path: path.clone(),
        source,
    })?;
    check_hash(&path, &mpath, &manifest, &bytes)?;
    let tensors = read_tensors(&path, &bytes)?;
    Ok(LoadedWeights {
        tensors,
        manifest,
        path,
    })
}

/// Checks the weights' `bytes` are the file the manifest describes.
fn check_hash(
    path: &Path,
    mpath: &Path,
    manifest: &Manifest,
    bytes: &[u8],
) -> Result<(), WeightsError> {
    if manifest.sha256.is_empty() {
        return Err(WeightsError::NoHash {
            path: mpath.to_path_buf(),
        });
    }
    let found = sha256_hex(bytes);
    if found != manifest.sha256.to_ascii_lowercase() {
        return Err(WeightsError::HashMismatch {
            path: path.to_path_buf(),
            expected: manifest.sha256.clone(),
            found,
        });
    }
    Ok(())
}

/// Parses the manifest `mpath` and checks its architecture version.
fn read_manifest(mpath: &Path) -> Result<Manifest, WeightsError> {
    let text = std::fs::read_to_string(mpath).map_err(|source| WeightsError::Io {
        path: mpath.to_path_buf(),
        source,
    })?;
    let manifest: Manifest =
        serde_json::from_str(&text).map_err(|source| WeightsError::Manifest {
            path: mpath.to_path_buf(),
            source,
        })?;
    if manifest.arch_version != ARCH_VERSION {
        return Err(WeightsError::Version {
            path: mpath.to_path_buf(),
            found: manifest.arch_version,
        });
    }
    if let Some(cal) = &manifest.calibration {
        cal.check().map_err(|source| WeightsError::Calibration {
            path: mpath.to_path_buf(),
            source,
        })?;
    }
    Ok(manifest)
}

/// Every variable of [`var_shapes`] from the safetensors bytes of `path`,
/// checked to be f32 of the expected shape.
fn read_tensors(path: &Path, bytes: &[u8]) -> Result<HashMap<String, WeightTensor>, WeightsError> {
    let file = SafeTensors::deserialize(bytes).map_err(|source| WeightsError::Safetensors {
        path: path.to_path_buf(),
        source,
    })?;
    let mut tensors = HashMap::new();
    for (name, expected) in var_shapes() {
        let view = file
            .tensor(&name)
            .map_err(|_| WeightsError::MissingTensor {
                path: path.to_path_buf(),
                name: name.clone(),
            })?;
        if view.shape() != expected.as_slice() || view.dtype() != Dtype::F32 {
            return Err(WeightsError::Shape {
                path: path.to_path_buf(),
                name,
                found: view.shape().to_vec(),
                dtype: format!("{:?}", view.dtype()),
                expected,
            });
        }
        let values = f32_from_le_bytes(view.data());
        let count = values.iter().filter(|v| !v.is_finite()).count();
        if count > 0 {
            return Err(WeightsError::NonFinite {
                path: path.to_path_buf(),
                name,
                count,
            });
        }
        tensors.insert(
            name,
            WeightTensor {
                shape: expected,
                values,
            },
        );
    }
    Ok(tensors)
}

/// Little-endian f32 values, bit for bit (safetensors stores little-endian).
fn f32_from_le_bytes(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4)
        .map(|b| {
            let mut le = [0u8; 4];
            le.copy_from_slice(b);
            f32::from_le_bytes(le)
        })
        .collect()
}
