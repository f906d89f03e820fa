//! User-defined tunnel axes: a node list read from TOML or CSV.
//!
//! TOML:
//! ```toml
//! closed = false          # optional, default false
//! [[node]]
//! x = 0.0
//! y = 0.0
//! z = 0.0
//! radius = 2.0            # optional, default: the spec's radius
//! [[node]]
//! x = 30.0
//! y = 5.0
//! z = 1.0
//! ```
//! CSV: one node per line `x,y,z` or `x,y,z,radius`; blank lines, lines starting with `#`
//! and a header line (`x,y,z...`) are skipped. A CSV node list is open.

use std::path::{Path, PathBuf};

/// One node the axis passes through.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Node {
    /// East-ish coordinate, m.
    pub x: f64,
    /// North-ish coordinate, m.
    pub y: f64,
    /// Height, m.
    pub z: f64,
    /// Wall radius at this node, m (`None`: the spec's radius).
    #[serde(default, rename = "radius")]
    pub radius_m: Option<f64>,
}

/// Nodes of a user-defined axis, in order.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeList {
    /// Whether the axis closes into a circuit (last node back to the first).
    #[serde(default)]
    pub closed: bool,
    /// The nodes.
    #[serde(rename = "node")]
    pub nodes: Vec<Node>,
}

/// Why a node file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum NodeFileError {
    /// The file does not exist or cannot be read.
    #[error("cannot read node file {path}: {source}")]
    Missing {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML does not match the node-list layout.
    #[error("malformed node file {path}: {reason}")]
    MalformedToml {
        /// The file.
        path: PathBuf,
        /// What the parser reported.
        reason: String,
    },
    /// A CSV line is not 3 or 4 numbers.
    #[error("malformed node file {path}, line {line}: expected x,y,z[,radius], got {text:?}")]
    MalformedCsv {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// The line.
        text: String,
    },
    /// The extension is neither `.toml` nor `.csv`.
    #[error("node file {path}: unknown extension (expected .toml or .csv)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
}

impl NodeList {
    /// Reads a node list from a `.toml` or `.csv` file.
    pub fn read(path: &Path) -> Result<NodeList, NodeFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| NodeFileError::Missing {
            path: path.to_path_buf(),
            source,
        })?;
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("toml") => toml::from_str(&text).map_err(|e| NodeFileError::MalformedToml {
                path: path.to_path_buf(),
                reason: e.to_string(),
            }),
            Some("csv") => parse_csv(&text, path),
            _ => Err(NodeFileError::UnknownFormat {
                path: path.to_path_buf(),
            }),
        }
    }
}

/// Parses lines of comma-separated finite numbers (`min..=max` per line), skipping blanks,
/// `#` comments and a first non-numeric header line. Returns the 1-based line number and text
/// of the first bad line on failure (a NaN or an infinity is one).
pub(crate) fn parse_number_lines(
    text: &str,
    min: usize,
    max: usize,
) -> Result<Vec<Vec<f64>>, (usize, String)> {
    let mut rows = Vec::new();
    let mut first = true;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Result<Vec<f64>, _> =
            line.split(',').map(|f| f.trim().parse::<f64>()).collect();
        let header =
            first && fields.is_err() && line.chars().next().is_some_and(char::is_alphabetic);
        first = false;
        if header {
            continue;
        }
        match fields {
            Ok(v) if (min..=max).contains(&v.len()) && v.iter().all(|x| x.is_finite()) => {
                rows.push(v)
            }
            _ => return Err((i + 1, raw.to_string())),
        }
    }
    Ok(rows)
}

fn parse_csv(text: &str, path: &Path) -> Result<NodeList, NodeFileError> {
    let rows =
        parse_number_lines(text, 3, 4).map_err(|(line, text)| NodeFileError::MalformedCsv {
            path: path.to_path_buf(),
            line,
            text,
        })?;
    let nodes = rows
        .iter()
        .map(|r| Node {
            x: r[0],
            y: r[1],
            z: r[2],
            radius_m: r.get(3).copied(),
        })
        .collect();
    Ok(NodeList {
        closed: false,
        nodes,
    })
}
