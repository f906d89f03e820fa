//! `tunnel replay --config FILE`: the file laid over the recorded
//! configuration key by key, so a file holding one key changes that key and
//! no other, then validated as the executive validates its own; and the keys
//! whose values the file changed from the recording.

use anyhow::{Context, Result, anyhow, bail};
use std::collections::BTreeMap;
use std::path::Path;
use tunnel_executive::Config;

/// One key the file changed from the recorded configuration.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct KeyChange {
    /// Dotted key, e.g. `control.k_psi`.
    pub key: String,
    /// The recorded value (TOML; empty: unset).
    pub recorded: String,
    /// The value replayed (TOML; empty: unset).
    pub replayed: String,
}

/// The recorded configuration `recorded` (TOML, every key) with the file at
/// `path` laid over it, and the keys it changed.
pub fn overlay(recorded: &str, path: &Path) -> Result<(Config, Vec<KeyChange>)> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading --config {}", path.display()))?;
    let file: toml::Table = match toml::from_str(&text) {
        Ok(t) => t,
        // The executive's own parser names the file and the line.
        Err(e) => {
            Config::from_file(path)?;
            bail!("{}: {e}", path.display())
        }
    };
    let mut merged: toml::Table =
        toml::from_str(recorded).context("the recording's configuration")?;
    lay(&mut merged, file);
    let config = match Config::from_toml_str(&toml::to_string(&merged)?) {
        Ok(c) => c,
        Err(e) => {
            // A key or type the file itself gets wrong: its own message, with its line.
            Config::from_file(path)?;
            return Err(anyhow!(e).context(format!(
                "--config {} laid over the recorded configuration",
                path.display()
            )));
        }
    };
    let changed = changes(recorded, &config.to_toml())?;
    Ok((config, changed))
}

/// Lays `over` on `base`: tables key by key, any other value replaced.
fn lay(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => lay(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

/// The keys whose values differ between two configurations' TOML.
fn changes(recorded: &str, replayed: &str) -> Result<Vec<KeyChange>> {
    let (a, b) = (flatten_text(recorded)?, flatten_text(replayed)?);
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    Ok(keys
        .into_iter()
        .filter(|k| a.get(*k) != b.get(*k))
        .map(|k| KeyChange {
            key: k.clone(),
            recorded: a.get(k).cloned().unwrap_or_default(),
            replayed: b.get(k).cloned().unwrap_or_default(),
        })
        .collect())
}

/// Every leaf of a TOML text by dotted key, its value as TOML.
fn flatten_text(text: &str) -> Result<BTreeMap<String, String>> {
    let table: toml::Table = toml::from_str(text).context("a configuration's TOML")?;
    let mut out = BTreeMap::new();
    flatten("", &table, &mut out);
    Ok(out)
}

fn flatten(prefix: &str, table: &toml::Table, out: &mut BTreeMap<String, String>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => flatten(&key, t, out),
            v => {
                out.insert(key, v.to_string());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file holding one key changes that key only; one holding the recorded
    /// value changes nothing.
    #[test]
    fn a_partial_file_changes_its_own_keys_only() {
        let mut recorded = Config::default();
        recorded.control.vmax_mps = 2.0;
        recorded.control.vmin_mps = 0.5;
        let text = recorded.to_toml();
        let dir = std::env::temp_dir().join(format!("replay-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let same = dir.join("same.toml");
        let k_psi = recorded.control.k_psi;
        std::fs::write(&same, format!("[control]\nk_psi = {k_psi:?}\n")).unwrap();
        let (c, changed) = overlay(&text, &same).unwrap();
        assert!(changed.is_empty(), "{changed:?}");
        assert_eq!(c.control.vmax_mps, 2.0);
        assert_eq!(c.to_toml(), text);
        let other = dir.join("other.toml");
        std::fs::write(&other, format!("[control]\nk_psi = {:?}\n", k_psi + 1.0)).unwrap();
        let (c, changed) = overlay(&text, &other).unwrap();
        assert_eq!(c.control.vmax_mps, 2.0);
        assert_eq!(changed.len(), 1, "{changed:?}");
        assert_eq!(changed[0].key, "control.k_psi");
        // Refused as the executive refuses: the key the file gets wrong.
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, "[control]\nvmin_mps = 2.5\n").unwrap();
        let e = format!("{:#}", overlay(&text, &bad).unwrap_err());
        assert!(e.contains("vmin_mps"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
