//! Triangle meshes of tunnels: the plain [`Mesh`] container, OBJ export, OBJ and STL import,
//! and a content hash for determinism checks.
//!
//! ```
//! use tunnel_sim::mesh::Mesh;
//! let mesh = Mesh {
//!     vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
//!     triangles: vec![[0, 1, 2]],
//! };
//! assert!(mesh.validate().is_ok());
//! let mut obj = Vec::new();
//! tunnel_sim::mesh::write_obj(&mesh, &mut obj).unwrap();
//! assert!(String::from_utf8(obj).unwrap().contains("f 1 2 3"));
//! ```

mod axis_csv;
pub mod collada_check;
pub mod implicit;
mod import;
mod obj;
pub mod obj_check;
pub mod stl_check;

pub use axis_csv::{
    AxisExportError, AxisImportError, export_axis_csv, read_axis_csv, read_axis_csv_detect,
    write_axis_csv,
};
pub use import::{MeshImportError, read_dae, read_mesh, read_obj, read_stl};
pub use obj::{MeshExportError, export_obj, write_obj};

/// A triangle mesh in world coordinates (m), f64 vertices and 0-based vertex indices.
///
/// Generated tunnels wind their triangles so the normals point into the tunnel (toward the
/// axis): a viewer with back-face culling shows the walls from inside.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    /// Vertex positions, m, world frame (x east-ish, y north-ish, z up).
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

/// Why a mesh cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// The mesh has no triangles.
    #[error("mesh has no triangles")]
    NoTriangles,
    /// A vertex coordinate is NaN or infinite (in f64, or once rounded to f32).
    #[error("vertex {index} is not finite: {value:?}")]
    NonFiniteVertex {
        /// Index of the vertex.
        index: usize,
        /// Its coordinates.
        value: [f64; 3],
    },
    /// A triangle refers to a vertex that does not exist.
    #[error("triangle {index} refers to vertex {vertex} but the mesh has {count} vertices")]
    IndexOutOfRange {
        /// Index of the triangle.
        index: usize,
        /// The offending vertex index.
        vertex: u32,
        /// Number of vertices.
        count: usize,
    },
}

impl Mesh {
    /// Checks that the mesh has triangles, finite vertices and valid indices.
    pub fn validate(&self) -> Result<(), MeshError> {
        if self.triangles.is_empty() {
            return Err(MeshError::NoTriangles);
        }
        if let Some((index, v)) = self
            .vertices
            .iter()
            .enumerate()
            // parry3d holds vertices in f32: finite there too.
            .find(|(_, v)| v.iter().any(|c| !(*c as f32).is_finite()))
        {
            return Err(MeshError::NonFiniteVertex { index, value: *v });
        }
        let count = self.vertices.len();
        for (index, t) in self.triangles.iter().enumerate() {
            if let Some(&vertex) = t.iter().find(|&&i| i as usize >= count) {
                return Err(MeshError::IndexOutOfRange {
                    index,
                    vertex,
                    count,
                });
            }
        }
        Ok(())
    }

    /// Axis-aligned bounding box `(min, max)` of the vertices, m; `None` for an empty mesh.
    pub fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        let first = *self.vertices.first()?;
        let mut lo = first;
        let mut hi = first;
        for v in &self.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        Some((lo, hi))
    }

    /// A 64-bit FNV-1a hash of the exact vertex bits and indices: equal meshes hash equal,
    /// and the value is stable across runs, platforms and Rust versions.
    pub fn content_hash(&self) -> u64 {
        const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
        const PRIME: u64 = 0x0000_0100_0000_01b3;
        let mut h = OFFSET;
        let mut eat = |bytes: &[u8]| {
            for &b in bytes {
                h ^= u64::from(b);
                h = h.wrapping_mul(PRIME);
            }
        };
        eat(&(self.vertices.len() as u64).to_le_bytes());
        for v in &self.vertices {
            for c in v {
                eat(&c.to_bits().to_le_bytes());
            }
        }
        eat(&(self.triangles.len() as u64).to_le_bytes());
        for t in &self.triangles {
            for i in t {
                eat(&i.to_le_bytes());
            }
        }
        h
    }
}
