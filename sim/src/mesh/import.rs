//! Import of tunnel meshes from OBJ (via `tobj`), STL (via `stl_io`), ASCII or binary, and
//! COLLADA (via `mesh-loader`: every geometry instanced by the visual scene, with its
//! nodes' transforms, the file's unit and its up axis applied). Every error names the
//! file; COLLADA's name the element and its line.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use super::collada_check::{scan_collada, to_z_up};
use super::obj_check::ObjDefect;
use super::stl_check::{
    FACET_BYTES, HEADER_BYTES, StlDefect, binary_size, first_non_finite_vertex, header_facets,
};
use super::{Mesh, MeshError};

/// Why a mesh file could not be imported.
#[derive(Debug, thiserror::Error)]
pub enum MeshImportError {
    /// The file does not exist or cannot be opened.
    #[error("cannot open mesh file {path}: {source}")]
    Missing {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a well-formed OBJ or STL.
    #[error("malformed mesh file {path}: {reason}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What the parser reported.
        reason: String,
    },
    /// The file parsed but holds no triangles.
    #[error("mesh file {path} has no triangles")]
    NoTriangles {
        /// The file.
        path: PathBuf,
    },
    /// The file holds a NaN or infinite vertex coordinate.
    #[error("mesh file {path}: vertex {index} is not finite: {value:?}")]
    NonFiniteVertex {
        /// The file.
        path: PathBuf,
        /// Index of the vertex.
        index: usize,
        /// Its coordinates.
        value: [f64; 3],
    },
    /// A face refers to a vertex that does not exist.
    #[error("mesh file {path}: triangle {index} refers to missing vertex {vertex}")]
    BadIndex {
        /// The file.
        path: PathBuf,
        /// Index of the triangle.
        index: usize,
        /// The missing vertex index.
        vertex: u32,
    },
    /// An OBJ vertex has a coordinate that is not finite (as the ray caster's `f32`).
    #[error(
        "mesh file {path}, line {line}: vertex {vertex} is not finite as a 32-bit float (the ray \
         caster's precision)"
    )]
    ObjNonFiniteVertex {
        /// The file.
        path: PathBuf,
        /// Its line.
        line: usize,
        /// The vertex's number in the file (1-based, as OBJ counts).
        vertex: usize,
    },
    /// An OBJ face refers to a vertex not defined before it.
    #[error(
        "mesh file {path}, line {line}: face {face} refers to vertex {reference}, which is not defined before it"
    )]
    ObjMissingVertex {
        /// The file.
        path: PathBuf,
        /// Its line.
        line: usize,
        /// The face's number in the file (1-based).
        face: usize,
        /// The reference as written.
        reference: i64,
    },
    /// An OBJ line holds a word where a number belongs.
    #[error("mesh file {path}, line {line}: {word:?} is not a number")]
    ObjNotANumber {
        /// The file.
        path: PathBuf,
        /// Its line.
        line: usize,
        /// The word.
        word: String,
    },
    /// An OBJ vertex has fewer than three coordinates.
    #[error("mesh file {path}, line {line}: vertex {vertex} has fewer than three coordinates")]
    ObjShortVertex {
        /// The file.
        path: PathBuf,
        /// Its line.
        line: usize,
        /// The vertex's number in the file (1-based).
        vertex: usize,
    },
    /// An OBJ line is not UTF-8 text.
    #[error("mesh file {path}, line {line}: not text (an OBJ file is UTF-8 text)")]
    ObjNotText {
        /// The file.
        path: PathBuf,
        /// Its line.
        line: usize,
    },
    /// An OBJ face has fewer than three vertices.
    #[error("mesh file {path}, line {line}: face {face} has fewer than three vertices")]
    ObjShortFace {
        /// The file.
        path: PathBuf,
        /// Its line.
        line: usize,
        /// The face's number in the file (1-based).
        face: usize,
    },
    /// An STL vertex has a coordinate that is not finite (as the ray caster's `f32`).
    #[error("mesh file {path}, {at}: a vertex is not finite")]
    StlNonFiniteVertex {
        /// The file.
        path: PathBuf,
        /// The vertex's line (ASCII) or facet (binary), as the file holds it.
        at: StlDefect,
    },
    /// The file extension is none of `.obj`, `.stl`, `.dae`.
    #[error("mesh file {path}: unknown extension (expected .obj, .stl or .dae)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
}

/// Imports an OBJ, STL or COLLADA file, chosen by extension (case-insensitive).
pub fn read_mesh(path: &Path) -> Result<Mesh, MeshImportError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("obj") => read_obj(path),
        Some("stl") => read_stl(path),
        Some("dae") => read_dae(path),
        _ => Err(MeshImportError::UnknownFormat {
            path: path.to_path_buf(),
        }),
    }
}

/// Imports every object of an OBJ file as one mesh; polygons are triangulated, points,
/// lines and materials are ignored.
pub fn read_obj(path: &Path) -> Result<Mesh, MeshImportError> {
    let bytes = std::fs::read(path).map_err(|source| MeshImportError::Missing {
        path: path.to_path_buf(),
        source,
    })?;
    check_text(&bytes, path)?;
    let options = tobj::LoadOptions {
        single_index: false,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _materials) =
        tobj::load_obj_buf(
            &mut Cursor::new(bytes),
            &options,
            |_| Ok(Default::default()),
        )
        .map_err(|e| MeshImportError::Malformed {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
    let mut mesh = Mesh::default();
    for model in &models {
        let m = &model.mesh;
        let base = mesh.vertices.len() as u32;
        mesh.vertices
            .extend(m.positions.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
        mesh.triangles.extend(
            m.indices
                .chunks_exact(3)
                .map(|t| [base + t[0], base + t[1], base + t[2]]),
        );
    }
    checked(mesh, path)
}

/// Refuses an OBJ text with a defect, naming the file's line, vertex or face.
fn check_text(bytes: &[u8], path: &Path) -> Result<(), MeshImportError> {
    let path = path.to_path_buf();
    match super::obj_check::check_obj_bytes(bytes) {
        None => Ok(()),
        Some(ObjDefect::NonFiniteVertex { line, vertex }) => {
            Err(MeshImportError::ObjNonFiniteVertex { path, line, vertex })
        }
        Some(ObjDefect::MissingVertex {
            line,
            face,
            reference,
        }) => Err(MeshImportError::ObjMissingVertex {
            path,
            line,
            face,
            reference,
        }),
        Some(ObjDefect::NotANumber { line, word }) => {
            Err(MeshImportError::ObjNotANumber { path, line, word })
        }
        Some(ObjDefect::ShortFace { line, face }) => {
            Err(MeshImportError::ObjShortFace { path, line, face })
        }
        Some(ObjDefect::ShortVertex { line, vertex }) => {
            Err(MeshImportError::ObjShortVertex { path, line, vertex })
        }
        Some(ObjDefect::NotText { line }) => Err(MeshImportError::ObjNotText { path, line }),
    }
}

/// Imports an STL file (ASCII or binary); vertices shared by position are merged.
pub fn read_stl(path: &Path) -> Result<Mesh, MeshImportError> {
    let bytes = std::fs::read(path).map_err(|source| MeshImportError::Missing {
        path: path.to_path_buf(),
        source,
    })?;
    if let Some(reason) = binary_stl_size_error(&bytes) {
        return Err(MeshImportError::Malformed {
            path: path.to_path_buf(),
            reason,
        });
    }
    if let Some(at) = first_non_finite_vertex(&bytes) {
        return Err(MeshImportError::StlNonFiniteVertex {
            path: path.to_path_buf(),
            at,
        });
    }
    let indexed =
        stl_io::read_stl(&mut Cursor::new(&bytes)).map_err(|e| MeshImportError::Malformed {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
    let vertices = indexed
        .vertices
        .iter()
        .map(|v| [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])])
        .collect();
    let mut triangles = Vec::with_capacity(indexed.faces.len());
    for face in &indexed.faces {
        let [a, b, c] = face.vertices;
        triangles.push([a as u32, b as u32, c as u32]);
    }
    checked(
        Mesh {
            vertices,
            triangles,
        },
        path,
    )
}

/// Imports a COLLADA file: every mesh of the geometries its visual scene instances as one
/// mesh, each placed by the node that instances it, turned Z up from its `<up_axis>` and
/// scaled by the file's `<unit meter>`. A geometry instanced by more than one node, an
/// instance of a missing geometry, or a vertex index beyond its positions is refused
/// naming its line (`super::collada_check`).
pub fn read_dae(path: &Path) -> Result<Mesh, MeshImportError> {
    let bytes = std::fs::read(path).map_err(|source| MeshImportError::Missing {
        path: path.to_path_buf(),
        source,
    })?;
    let malformed = |reason: String| MeshImportError::Malformed {
        path: path.to_path_buf(),
        reason,
    };
    let mut text = String::from_utf8_lossy(&bytes).into_owned();
    let scan = scan_collada(&text).map_err(malformed)?;
    if scan.instanced.is_empty() {
        return Err(malformed(
            "no node of a <library_visual_scenes> instances a geometry".to_string(),
        ));
    }
    // The unit is applied below, to the placed vertices: mesh-loader would scale the
    // vertices but not the nodes' translations.
    if let Some(r) = scan.unit_value.clone() {
        text.replace_range(r, "1");
    }
    let scene = std::panic::catch_unwind(|| mesh_loader::collada::from_str(&text))
        .map_err(|_| malformed("the COLLADA reader failed on this document".to_string()))?
        .map_err(|e| malformed(e.to_string()))?;
    let mut mesh = Mesh::default();
    for m in scene
        .meshes
        .iter()
        .filter(|m| scan.instanced.contains(&m.name))
    {
        let base = mesh.vertices.len() as u32;
        mesh.vertices.extend(
            m.vertices
                .iter()
                .map(|v| to_z_up(scan.up_axis, v.map(f64::from)).map(|c| c * scan.unit_m)),
        );
        mesh.triangles
            .extend(m.faces.iter().map(|f| f.map(|i| base + i)));
    }
    checked(mesh, path)
}

/// A binary STL is an 80-byte header, a triangle count n and n records of 50
/// bytes: a file of any other size is truncated or padded, and reading it
/// would lose triangles silently. ASCII STL (starting `solid`, and not of the
/// binary size) is left to the parser.
fn binary_stl_size_error(bytes: &[u8]) -> Option<String> {
    let ascii = bytes.starts_with(b"solid");
    let Some(n) = header_facets(bytes) else {
        return (!ascii).then(|| {
            format!(
                "{} bytes: shorter than a binary STL header ({HEADER_BYTES})",
                bytes.len()
            )
        });
    };
    let expected = binary_size(n);
    let len = bytes.len() as u64;
    (len != expected && !ascii).then(|| {
        format!(
            "binary STL header says {n} triangles ({expected} bytes) but the file has {len} bytes \
             ({} whole triangle records)",
            len.saturating_sub(HEADER_BYTES as u64) / FACET_BYTES as u64
        )
    })
}

fn checked(mesh: Mesh, path: &Path) -> Result<Mesh, MeshImportError> {
    let path = path.to_path_buf();
    match mesh.validate() {
        Ok(()) => Ok(mesh),
        Err(MeshError::NoTriangles) => Err(MeshImportError::NoTriangles { path }),
        Err(MeshError::NonFiniteVertex { index, value }) => {
            Err(MeshImportError::NonFiniteVertex { path, index, value })
        }
        Err(MeshError::IndexOutOfRange { index, vertex, .. }) => Err(MeshImportError::BadIndex {
            path,
            index,
            vertex,
        }),
    }
}
