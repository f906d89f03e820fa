//! The bridge's configuration file: `[bridge]` ([`BridgeConfig`]) and `[ipc]`, where
//! the executive's bus is. Read and validated as a whole, so a file the package
//! ships is checked by the same code that runs it.
//!
//! ```
//! use tunnel_bridge::file::BridgeFile;
//! let f = BridgeFile::parse("[ipc]\nprefix = \"uav1\"\n[bridge]\nhold_s = 2.0\n").unwrap();
//! assert_eq!((f.ipc.prefix.as_deref(), f.bridge.hold_s), (Some("uav1"), 2.0));
//! assert!(BridgeFile::parse("[frame]\nrate_hz = 60.0\n").is_err());
//! ```

use crate::config::{BridgeConfig, ConfigError};
use std::path::{Path, PathBuf};

/// The whole file.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeFile {
    /// `[bridge]`.
    #[serde(default)]
    pub bridge: BridgeConfig,
    /// `[ipc]`.
    #[serde(default)]
    pub ipc: BridgeIpc,
}

/// `[ipc]`: the executive's bus, as in its own configuration.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeIpc {
    /// The services' prefix.
    pub prefix: Option<String>,
    /// iceoryx2's private root directory.
    pub root_path: Option<PathBuf>,
}

/// Why a bridge configuration file was refused.
#[derive(Debug, thiserror::Error)]
pub enum BridgeFileError {
    /// The file could not be read.
    #[error("reading {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The OS's reason.
        source: std::io::Error,
    },
    /// Not TOML, or a key or section the bridge does not know.
    #[error("parsing {path}: {source}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message (names line and key).
        source: toml::de::Error,
    },
    /// A `[bridge]` value out of its range.
    #[error("in {path}: {source}")]
    Invalid {
        /// The file.
        path: String,
        /// The key and its range.
        source: ConfigError,
    },
}

impl BridgeFile {
    /// Reads and validates the file at `path`.
    pub fn read(path: &Path) -> Result<Self, BridgeFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| BridgeFileError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_text(&text, &path.display().to_string())
    }

    /// Parses and validates `text` (no file: errors name `<text>`).
    pub fn parse(text: &str) -> Result<Self, BridgeFileError> {
        Self::from_text(text, "<text>")
    }

    fn from_text(text: &str, path: &str) -> Result<Self, BridgeFileError> {
        let file: Self = toml::from_str(text).map_err(|source| BridgeFileError::Parse {
            path: path.into(),
            source,
        })?;
        file.bridge
            .validate()
            .map_err(|source| BridgeFileError::Invalid {
                path: path.into(),
                source,
            })?;
        Ok(file)
    }
}
