//! Wavefront OBJ export (opens in Blender, MeshLab and Gazebo).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::Mesh;

/// Why a mesh could not be written.
#[derive(Debug, thiserror::Error)]
pub enum MeshExportError {
    /// The file could not be created or written.
    #[error("cannot write mesh {path}: {source}")]
    Io {
        /// The file being written.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Writes `mesh` as OBJ text: one `v x y z` line per vertex (shortest round-trip decimal of
/// each f64, so a re-import is bit-exact), then one `f a b c` line per triangle (1-based).
pub fn write_obj<W: Write>(mesh: &Mesh, out: W) -> std::io::Result<()> {
    let mut out = BufWriter::new(out);
    writeln!(
        out,
        "# tunnel-sim mesh: {} vertices, {} triangles",
        mesh.vertices.len(),
        mesh.triangles.len()
    )?;
    writeln!(out, "o tunnel")?;
    for v in &mesh.vertices {
        writeln!(out, "v {:?} {:?} {:?}", v[0], v[1], v[2])?;
    }
    for t in &mesh.triangles {
        writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
    }
    out.flush()
}

/// Writes `mesh` as an OBJ file at `path` (see [`write_obj`]).
pub fn export_obj(mesh: &Mesh, path: &Path) -> Result<(), MeshExportError> {
    let io = |source| MeshExportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = File::create(path).map_err(io)?;
    write_obj(mesh, file).map_err(io)
}
