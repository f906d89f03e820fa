//! Where the shipped weights are, so that an installed executive finds them
//! without a configured path. The first that exists of:
//! 1. `PREFIX/share/tunnel/weights/yaw_cnn.safetensors`, PREFIX being the
//!    folder above the running executable's `bin/` (the package's layout:
//!    `/usr/share/tunnel/weights/` for `/usr/bin/tunnel`, and the same inside
//!    an unpacked package);
//! 2. [`INSTALLED`], for an executable installed elsewhere;
//! 3. the weights of the source tree this was built from ([`SOURCE_TREE`]),
//!    which is also the answer when none exists.
//!
//! The manifest `yaw_cnn.json` lies beside each.
//!
//! ```
//! let p = tunnel_models::shipped::weights_path();
//! assert!(p.ends_with("yaw_cnn.safetensors") && p.exists());
//! ```

use std::path::{Path, PathBuf};

/// The weights file's name.
pub const FILE_NAME: &str = "yaw_cnn.safetensors";

/// The weights' folder below an installation prefix.
pub const SHARE_DIR: &str = "share/tunnel/weights";

/// Where the package installs the weights.
pub const INSTALLED: &str = "/usr/share/tunnel/weights/yaw_cnn.safetensors";

/// The weights of the source tree this was built from.
pub const SOURCE_TREE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/weights/yaw_cnn.safetensors");

/// The places searched, in order (see the module docs).
pub fn candidates() -> Vec<PathBuf> {
    let beside_exe = std::env::current_exe()
        .ok()
        .and_then(|exe| Some(under_prefix(exe.parent()?.parent()?)));
    beside_exe
        .into_iter()
        .chain([PathBuf::from(INSTALLED), PathBuf::from(SOURCE_TREE)])
        .collect()
}

/// The weights below installation prefix `prefix`.
pub fn under_prefix(prefix: &Path) -> PathBuf {
    prefix.join(SHARE_DIR).join(FILE_NAME)
}

/// The first of [`candidates`] that exists, else [`SOURCE_TREE`].
pub fn weights_path() -> PathBuf {
    candidates()
        .into_iter()
        .find(|p| p.is_file())
        .unwrap_or_else(|| PathBuf::from(SOURCE_TREE))
}
