//! Weights on disk: `NAME.safetensors` (the 16 variables of
//! [`crate::arch::var_shapes`], f32) with a JSON manifest `NAME.json` beside
//! it ([`Manifest`]: architecture version, normalisation, how it was trained).
//!
//! Loading checks both files exist, the manifest's architecture version, and
//! that every tensor is present with its expected shape; each failure is a
//! [`WeightsError`] naming the file.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::VarMap;
use serde::{Deserialize, Serialize};

use crate::arch::{ARCH_VERSION, Normalisation, PARAM_COUNT, var_shapes};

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
}

impl Manifest {
    /// A manifest for the current architecture.
    pub fn new(normalisation: Normalisation, training: TrainingInfo) -> Self {
        Self {
            arch_version: ARCH_VERSION,
            param_count: PARAM_COUNT,
            normalisation,
            training,
        }
    }
}

/// Errors of saving and loading weights.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    /// A weights or manifest file does not exist.
    #[error("weights file {0} is missing")]
    Missing(PathBuf),
    /// A file could not be read or written.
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
    /// The safetensors file cannot be parsed, or writing it failed.
    #[error("safetensors {path}: {source}")]
    Safetensors {
        /// The safetensors file.
        path: PathBuf,
        /// candle's error.
        source: candle_core::Error,
    },
    /// A variable of the network is not in the file.
    #[error("{path}: tensor `{name}` is missing")]
    MissingTensor {
        /// The safetensors file.
        path: PathBuf,
        /// Variable name.
        name: String,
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

/// Weights read and checked from disk.
pub struct LoadedWeights {
    /// Every variable, by name, f32 on the CPU, shapes checked.
    pub tensors: HashMap<String, Tensor>,
    /// The manifest.
    pub manifest: Manifest,
    /// The safetensors file it came from.
    pub path: PathBuf,
}

impl LoadedWeights {
    /// The values of one variable, flattened (row-major).
    pub fn values(&self, name: &str) -> Result<Vec<f32>, WeightsError> {
        let t = self
            .tensors
            .get(name)
            .ok_or_else(|| WeightsError::MissingTensor {
                path: self.path.clone(),
                name: name.to_string(),
            })?;
        t.flatten_all()
            .and_then(|t| t.to_vec1())
            .map_err(|source| WeightsError::Safetensors {
                path: self.path.clone(),
                source,
            })
    }

    /// A fresh `VarMap` holding copies of the weights (for the candle models).
    pub fn to_varmap(&self) -> Result<VarMap, WeightsError> {
        let vm = VarMap::new();
        {
            let mut data = vm.data().lock().unwrap_or_else(|e| e.into_inner());
            for (name, t) in &self.tensors {
                let var = Var::from_tensor(t).map_err(|source| WeightsError::Safetensors {
                    path: self.path.clone(),
                    source,
                })?;
                data.insert(name.clone(), var);
            }
        }
        Ok(vm)
    }
}

/// Saves the network variables of `vm` to `path` (safetensors) and the
/// manifest beside it.
pub fn save_weights(
    vm: &VarMap,
    path: impl AsRef<Path>,
    manifest: &Manifest,
) -> Result<(), WeightsError> {
    let path = path.as_ref();
    let st_err = |source| WeightsError::Safetensors {
        path: path.to_path_buf(),
        source,
    };
    let tensors: HashMap<String, Tensor> = {
        let data = vm.data().lock().unwrap_or_else(|e| e.into_inner());
        let mut m = HashMap::new();
        for (name, _) in var_shapes() {
            let v = data.get(&name).ok_or_else(|| WeightsError::MissingTensor {
                path: path.to_path_buf(),
                name: name.clone(),
            })?;
            m.insert(name, v.as_tensor().to_dtype(DType::F32).map_err(st_err)?);
        }
        m
    };
    candle_core::safetensors::save(&tensors, path).map_err(st_err)?;
    // Readable by all like the manifest beside it (the writer makes its file
    // owner-only), so an executive running as another user can load it.
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o644)).map_err(
            |source| WeightsError::Io {
                path: path.to_path_buf(),
                source,
            },
        )?;
    }
    let mpath = manifest_path(path);
    let json = serde_json::to_string_pretty(manifest).map_err(|source| WeightsError::Manifest {
        path: mpath.clone(),
        source,
    })?;
    std::fs::write(&mpath, json).map_err(|source| WeightsError::Io {
        path: mpath.clone(),
        source,
    })
}

/// Reads `path` and its manifest and checks version and shapes.
pub fn load_weights(path: impl AsRef<Path>) -> Result<LoadedWeights, WeightsError> {
    let path = path.as_ref().to_path_buf();
    let mpath = manifest_path(&path);
    for p in [&path, &mpath] {
        if !p.is_file() {
            return Err(WeightsError::Missing(p.clone()));
        }
    }
    let text = std::fs::read_to_string(&mpath).map_err(|source| WeightsError::Io {
        path: mpath.clone(),
        source,
    })?;
    let manifest: Manifest =
        serde_json::from_str(&text).map_err(|source| WeightsError::Manifest {
            path: mpath.clone(),
            source,
        })?;
    if manifest.arch_version != ARCH_VERSION {
        return Err(WeightsError::Version {
            path: mpath,
            found: manifest.arch_version,
        });
    }
    let mut raw = candle_core::safetensors::load(&path, &Device::Cpu).map_err(|source| {
        WeightsError::Safetensors {
            path: path.clone(),
            source,
        }
    })?;
    let mut tensors = HashMap::new();
    for (name, expected) in var_shapes() {
        let t = raw
            .remove(&name)
            .ok_or_else(|| WeightsError::MissingTensor {
                path: path.clone(),
                name: name.clone(),
            })?;
        if t.dims() != expected.as_slice() || t.dtype() != DType::F32 {
            return Err(WeightsError::Shape {
                path: path.clone(),
                name,
                found: t.dims().to_vec(),
                dtype: format!("{:?}", t.dtype()),
                expected,
            });
        }
        tensors.insert(name, t);
    }
    Ok(LoadedWeights {
        tensors,
        manifest,
        path,
    })
}
