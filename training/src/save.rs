//! Weights from and to candle: [`save_weights`] writes a `VarMap` as the
//! safetensors file and JSON manifest that [`tunnel_models::weights`] loads,
//! and [`to_varmap`] hands loaded weights back to the candle models (to
//! continue training, or to compare them with the flight inference).
//!
//! ```no_run
//! use tunnel_models::arch::Normalisation;
//! use tunnel_models::weights::{Manifest, TrainingInfo};
//! use tunnel_training::{init::init_varmap, save::save_weights};
//!
//! let vm = init_varmap(1)?;
//! let manifest = Manifest::new(Normalisation::default(), TrainingInfo::default());
//! save_weights(&vm, "yaw_cnn.safetensors", &manifest)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::VarMap;
use tunnel_models::arch::var_shapes;
use tunnel_models::weights::{LoadedWeights, Manifest, write_manifest};

/// Errors of [`save_weights`].
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    /// A variable of the network is not in the `VarMap`.
    #[error("{path}: tensor `{name}` is missing")]
    MissingTensor {
        /// The weights file.
        path: PathBuf,
        /// Variable name.
        name: String,
    },
    /// candle could not convert or write a tensor.
    #[error("safetensors {path}: {source}")]
    Candle {
        /// The weights file.
        path: PathBuf,
        /// candle's error.
        source: candle_core::Error,
    },
    /// A file could not be written or its permissions set.
    #[error("weights file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The manifest could not be hashed, serialised or written.
    #[error(transparent)]
    Manifest(tunnel_models::weights::WeightsError),
}

/// Saves the network variables of `vm` to `path` (safetensors, f32) and the
/// manifest beside it (`x.safetensors` → `x.json`), both readable by all.
pub fn save_weights(
    vm: &VarMap,
    path: impl AsRef<Path>,
    manifest: &Manifest,
) -> Result<(), SaveError> {
    let path = path.as_ref();
    let st_err = |source| SaveError::Candle {
        path: path.to_path_buf(),
        source,
    };
    let tensors: HashMap<String, Tensor> = {
        let data = vm.data().lock().unwrap_or_else(|e| e.into_inner());
        let mut m = HashMap::new();
        for (name, _) in var_shapes() {
            let v = data.get(&name).ok_or_else(|| SaveError::MissingTensor {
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
            |source| SaveError::Io {
                path: path.to_path_buf(),
                source,
            },
        )?;
    }
    write_manifest(path, manifest).map_err(SaveError::Manifest)
}

/// A fresh `VarMap` holding copies of the loaded weights (f32, on the CPU,
/// in the shapes the loader checked).
pub fn to_varmap(weights: &LoadedWeights) -> candle_core::Result<VarMap> {
    let vm = VarMap::new();
    {
        let mut data = vm.data().lock().unwrap_or_else(|e| e.into_inner());
        for (name, t) in &weights.tensors {
            let tensor = Tensor::from_slice(&t.values, t.shape.as_slice(), &Device::Cpu)?;
            data.insert(name.clone(), Var::from_tensor(&tensor)?);
        }
    }
    Ok(vm)
}
