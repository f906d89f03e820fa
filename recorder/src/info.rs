//! What a recording says about the run: the configuration used (TOML, as an
//! attachment and in the metadata), the weights' path, SHA-256 and manifest,
//! the binary's version, and the clocks of the log times.

use crate::RecordError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use tunnel_executive::Config;

/// Name of the metadata record and of the attachment holding the configuration.
pub const METADATA: &str = "tunnel";
/// Attachment: the configuration the executive ran, TOML.
pub const CONFIG_ATTACHMENT: &str = "config.toml";
/// Attachment: the weights' manifest, JSON.
pub const MANIFEST_ATTACHMENT: &str = "weights.json";

/// The run a recording is of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// `tunnel` version that recorded it.
    pub version: String,
    /// The executive's whole configuration, TOML.
    pub config_toml: String,
    /// The weights file the configuration names.
    pub weights_path: String,
    /// SHA-256 of that file as it was read when the recording started
    /// (empty: the configuration does not use the CNN).
    pub weights_sha256: String,
    /// The weights' manifest as read then (empty without the CNN).
    pub weights_manifest: String,
    /// CLOCK_REALTIME − CLOCK_MONOTONIC at the start, ns: log times are
    /// CLOCK_MONOTONIC plus this (Unix time that never jumps).
    pub realtime_offset_ns: u64,
}

impl RunInfo {
    /// The run of `config` by `tunnel` `version`, reading the weights if
    /// the configuration uses the CNN.
    pub fn of(config: &Config, version: &str) -> Result<Self, RecordError> {
        let weights = &config.estimator.weights;
        let (sha, manifest) = if config.estimator.uses_cnn() {
            let read = |p: &std::path::Path| {
                std::fs::read(p).map_err(|error| RecordError::Io {
                    path: p.to_path_buf(),
                    error,
                })
            };
            let bytes = read(weights)?;
            let m = read(&tunnel_models::weights::manifest_path(weights))?;
            (
                tunnel_models::weights::sha256_hex(&bytes),
                String::from_utf8_lossy(&m).into_owned(),
            )
        } else {
            (String::new(), String::new())
        };
        Ok(Self {
            version: version.to_string(),
            config_toml: config.to_toml(),
            weights_path: weights.display().to_string(),
            weights_sha256: sha,
            weights_manifest: manifest,
            realtime_offset_ns: realtime_offset_ns(),
        })
    }

    /// The metadata record's map.
    pub fn metadata(&self) -> BTreeMap<String, String> {
        [
            ("version", self.version.clone()),
            ("config", self.config_toml.clone()),
            ("weights_path", self.weights_path.clone()),
            ("weights_sha256", self.weights_sha256.clone()),
            ("weights_manifest", self.weights_manifest.clone()),
            ("realtime_offset_ns", self.realtime_offset_ns.to_string()),
            ("log_time", "CLOCK_MONOTONIC + realtime_offset_ns, ns: when the executive took the step's inputs".into()),
            ("publish_time", "the sample's own stamp, ns (lock-step: simulated time)".into()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
    }

    /// The run described by a metadata map written by [`RunInfo::metadata`].
    pub fn from_metadata(m: &BTreeMap<String, String>) -> Result<Self, RecordError> {
        let get = |k: &str| {
            m.get(k)
                .cloned()
                .ok_or_else(|| RecordError::Format(format!("the {METADATA} metadata has no {k}")))
        };
        Ok(Self {
            version: get("version")?,
            config_toml: get("config")?,
            weights_path: get("weights_path")?,
            weights_sha256: get("weights_sha256")?,
            weights_manifest: get("weights_manifest")?,
            realtime_offset_ns: get("realtime_offset_ns")?
                .parse()
                .map_err(|_| RecordError::Format("realtime_offset_ns is not a number".into()))?,
        })
    }
}

/// CLOCK_REALTIME − CLOCK_MONOTONIC now, ns (0 if the clock is before 1970).
pub(crate) fn realtime_offset_ns() -> u64 {
    let real = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    real.saturating_sub(tunnel_timing::now_ns())
}
