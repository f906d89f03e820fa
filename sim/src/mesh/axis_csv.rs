//! Axis files: CSV with one `x,y,z` point per line (m). Import computes arc length and
//! tangents; an optional 4th column is the wall radius. Blank lines, `#` comments and a
//! header line are skipped.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use nalgebra::Point3;

use crate::tunnel::{Axis, AxisError, parse_number_lines};

/// Why an axis file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum AxisImportError {
    /// The file does not exist or cannot be read.
    #[error("cannot read axis file {path}: {source}")]
    Missing {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A line is not 3 (or 4) finite numbers.
    #[error(
        "malformed axis file {path}, line {line}: expected x,y,z (finite numbers), got {text:?}"
    )]
    Malformed {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// The line.
        text: String,
    },
    /// The points do not make an axis (too few, non-finite, vertical).
    #[error("axis file {path}: {source}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Why.
        source: AxisError,
    },
}

/// Why an axis file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum AxisExportError {
    /// The file could not be created or written.
    #[error("cannot write axis file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Reads an axis file; `closed` says whether the points form a circuit.
pub fn read_axis_csv(path: &Path, closed: bool) -> Result<Axis, AxisImportError> {
    let (points, radii) = read_points(path)?;
    build(path, &points, radii.as_deref(), closed)
}

/// Reads an axis file that does not say whether it is a circuit: it is one when
/// its last point lies within 1.5 mean point spacings of its first (a last point
/// repeating the first is dropped). So the axis `tunnel gen` writes for a closed
/// shape comes back closed.
pub fn read_axis_csv_detect(path: &Path) -> Result<Axis, AxisImportError> {
    let (mut points, mut radii) = read_points(path)?;
    let n = points.len();
    let mut closed = false;
    if n >= 4 {
        let length: f64 = points.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        let gap = (points[n - 1] - points[0]).norm();
        if gap <= 1e-9 {
            points.pop();
            if let Some(r) = radii.as_mut() {
                r.pop();
            }
            closed = true;
        } else {
            closed = gap < 1.5 * length / (n - 1) as f64;
        }
    }
    build(path, &points, radii.as_deref(), closed)
}

type Points = (Vec<Point3<f64>>, Option<Vec<f64>>);

fn read_points(path: &Path) -> Result<Points, AxisImportError> {
    let text = std::fs::read_to_string(path).map_err(|source| AxisImportError::Missing {
        path: path.to_path_buf(),
        source,
    })?;
    // A byte-order mark, as spreadsheet programs write one, is not part of the header.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let rows =
        parse_number_lines(text, 3, 4).map_err(|(line, text)| AxisImportError::Malformed {
            path: path.to_path_buf(),
            line,
            text,
        })?;
    let points = rows.iter().map(|r| Point3::new(r[0], r[1], r[2])).collect();
    let radii: Option<Vec<f64>> = rows.iter().map(|r| r.get(3).copied()).collect();
    Ok((points, radii))
}

fn build(
    path: &Path,
    points: &[Point3<f64>],
    radii: Option<&[f64]>,
    closed: bool,
) -> Result<Axis, AxisImportError> {
    Axis::from_points(points, radii, closed).map_err(|source| AxisImportError::Invalid {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes the axis samples as `x,y,z` lines (shortest round-trip decimals), no header.
pub fn write_axis_csv<W: Write>(axis: &Axis, out: W) -> std::io::Result<()> {
    let mut out = BufWriter::new(out);
    for s in axis.samples() {
        writeln!(
            out,
            "{:?},{:?},{:?}",
            s.position.x, s.position.y, s.position.z
        )?;
    }
    out.flush()
}

/// Writes the axis samples to `path` (see [`write_axis_csv`]).
pub fn export_axis_csv(axis: &Axis, path: &Path) -> Result<(), AxisExportError> {
    let io = |source| AxisExportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    write_axis_csv(axis, file).map_err(io)
}
