//! Meshing an implicit surface: the zero level set of a scalar field sampled on a regular
//! grid, by Naive Surface Nets ([`fast_surface_nets`], bonsairobo's crate, used with its
//! `ndshape` re-export), one chunk of the grid at a time.
//!
//! Crates checked: `fast-surface-nets` 0.2.1 (chosen: chunk-friendly by design, one vertex
//! per surface cell so chunks stitch by cell index, closed consistently wound output);
//! `isosurface` 0.1.0-alpha.0 (an alpha release); `mcubes` 0.1.7 (marching cubes over one
//! dense f32 array of the whole volume: no chunks, so a 150 m × 60 m × 10 m network at 0.1 m
//! would need 90 M samples at once). Nothing is meshed by hand here.
//!
//! The grid is cut into chunks of [`CHUNK_CELLS`]³ cells. The field decides per chunk
//! ([`ChunkedField::chunk`]) whether the surface can pass through it; only those chunks are
//! sampled, so time and memory follow the surface area, not the grid volume. Chunks are
//! sampled in parallel and merged in a fixed order: the same field gives the same mesh.
//! Vertices shared by two chunks (a surface cell in both padded arrays) are computed from the
//! same samples in both and merged by global cell index, so the mesh is closed where the
//! surface is (it is open only where the surface leaves the grid).
//!
//! The field is negative inside the volume being bounded (free space) and positive outside;
//! triangles are wound with normals pointing into the negative side.
//!
//! ```
//! use tunnel_sim::mesh::implicit::{ChunkedField, Grid, mesh_field};
//! struct Ball;
//! impl ChunkedField for Ball {
//!     fn chunk(&self, _lo: [f64; 3], _hi: [f64; 3]) -> Option<impl Fn([f64; 3]) -> f64 + '_> {
//!         Some(|p: [f64; 3]| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() - 1.0)
//!     }
//! }
//! let grid = Grid::covering([-1.5; 3], [1.5; 3], 0.1).unwrap();
//! let mesh = mesh_field(&Ball, &grid).unwrap();
//! let r = mesh.vertices.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
//! assert!(r.fold(0.0_f64, |m, r| m.max((r - 1.0).abs())) < 0.01);
//! ```

use std::collections::HashMap;

use fast_surface_nets::ndshape::{ConstShape, ConstShape3u32};
use fast_surface_nets::{SurfaceNetsBuffer, surface_nets};
use rayon::prelude::*;

use super::Mesh;

/// Cells along each side of a chunk.
pub const CHUNK_CELLS: u32 = 16;

/// Samples along each side of a chunk's array: its cells' corners plus one layer beyond its
/// far faces, so the surface cells on those faces are complete.
const CHUNK_SAMPLES: u32 = CHUNK_CELLS + 2;

type ChunkShape = ConstShape3u32<CHUNK_SAMPLES, CHUNK_SAMPLES, CHUNK_SAMPLES>;

/// Most cells along one side of the grid (cell indices are packed 21 bits a side).
pub const MAX_CELLS_PER_SIDE: u32 = 1 << 20;

/// Most chunks in a grid (each is visited, if only to be skipped): 4 M chunks of 0.1 m
/// cells hold 16 km³.
pub const MAX_CHUNKS: u64 = 4_000_000;

/// A scalar field that can say, for a box, that the surface does not pass through it.
pub trait ChunkedField: Sync {
    /// An evaluator for points in the box `lo`–`hi` (m), or `None` when the field provably
    /// keeps one sign over the whole box (no surface there). The evaluator may drop parts of
    /// the field that cannot change its values near the zero level set inside the box.
    fn chunk(&self, lo: [f64; 3], hi: [f64; 3]) -> Option<impl Fn([f64; 3]) -> f64 + '_>;
}

/// The sampling lattice: `cells` cubes of side `spacing_m` from `origin`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Corner of the lattice with the smallest coordinates, m.
    pub origin: [f64; 3],
    /// Side of a cell, m.
    pub spacing_m: f64,
    /// Cells along x, y, z (a whole number of chunks).
    pub cells: [u32; 3],
}

/// Why a grid cannot be meshed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImplicitError {
    /// The spacing is not a positive finite length.
    #[error("grid spacing {0} m is not a positive length")]
    BadSpacing(f64),
    /// The box is empty, not finite, or needs too many cells along one side.
    #[error(
        "grid over {lo:?}–{hi:?} m at {spacing_m} m needs {cells} cells along one side (at most {MAX_CELLS_PER_SIDE})"
    )]
    TooLarge {
        /// Low corner, m.
        lo: [f64; 3],
        /// High corner, m.
        hi: [f64; 3],
        /// Spacing, m.
        spacing_m: f64,
        /// Cells needed along the longest side.
        cells: f64,
    },
    /// The grid has more than [`MAX_CHUNKS`] chunks.
    #[error(
        "the grid at {spacing_m} m needs {chunks} chunks (at most {MAX_CHUNKS}): coarsen it or shrink the network"
    )]
    TooManyChunks {
        /// Spacing, m.
        spacing_m: f64,
        /// Chunks needed.
        chunks: u64,
    },
    /// The field gave no surface inside the grid.
    #[error("the field has no surface inside the grid")]
    NoSurface,
    /// The mesh has more vertices than 32-bit indices address.
    #[error("the mesh has more than 2^32 vertices")]
    TooManyVertices,
}

impl Grid {
    /// The smallest grid of `spacing_m` cells, whole chunks, covering the box `lo`–`hi` (m).
    pub fn covering(lo: [f64; 3], hi: [f64; 3], spacing_m: f64) -> Result<Grid, ImplicitError> {
        if !(spacing_m.is_finite() && spacing_m > 0.0) {
            return Err(ImplicitError::BadSpacing(spacing_m));
        }
        let mut cells = [0u32; 3];
        for k in 0..3 {
            let n = ((hi[k] - lo[k]) / spacing_m).ceil();
            let chunks = (n / f64::from(CHUNK_CELLS)).ceil();
            let total = chunks * f64::from(CHUNK_CELLS);
            if !(n.is_finite() && n >= 1.0 && total <= f64::from(MAX_CELLS_PER_SIDE)) {
                return Err(ImplicitError::TooLarge {
                    lo,
                    hi,
                    spacing_m,
                    cells: n,
                });
            }
            cells[k] = total as u32;
        }
        let chunks: u64 = cells.iter().map(|&n| u64::from(n / CHUNK_CELLS)).product();
        if chunks > MAX_CHUNKS {
            return Err(ImplicitError::TooManyChunks { spacing_m, chunks });
        }
        Ok(Grid {
            origin: lo,
            spacing_m,
            cells,
        })
    }

    /// Chunks along x, y, z.
    pub fn chunks(&self) -> [u32; 3] {
        self.cells.map(|n| n / CHUNK_CELLS)
    }

    /// The point of lattice index `i` (may lie past the last cell), m.
    fn point(&self, i: [u32; 3]) -> [f64; 3] {
        std::array::from_fn(|k| self.origin[k] + f64::from(i[k]) * self.spacing_m)
    }
}

/// The triangles of one chunk: vertices keyed by global cell, triangles over local indices.
struct ChunkMesh {
    keys: Vec<u64>,
    positions: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
}

fn cell_key(c: [u32; 3]) -> u64 {
    u64::from(c[0]) | (u64::from(c[1]) << 21) | (u64::from(c[2]) << 42)
}

/// Samples and meshes the chunk whose first cell is `first`; `None` without surface.
fn mesh_chunk<F: ChunkedField>(field: &F, grid: &Grid, first: [u32; 3]) -> Option<ChunkMesh> {
    let last = first.map(|f| f + CHUNK_SAMPLES - 1);
    let eval = field.chunk(grid.point(first), grid.point(last))?;
    let mut sdf = vec![0f32; ChunkShape::USIZE];
    let (mut negative, mut positive) = (false, false);
    for (i, value) in sdf.iter_mut().enumerate() {
        let [x, y, z] = ChunkShape::delinearize(i as u32);
        let v = eval(grid.point([first[0] + x, first[1] + y, first[2] + z])) as f32;
        negative |= v < 0.0;
        positive |= v >= 0.0;
        *value = v;
    }
    if !(negative && positive) {
        return None;
    }
    let mut buffer = SurfaceNetsBuffer::default();
    surface_nets(
        &sdf,
        &ChunkShape {},
        [0; 3],
        [CHUNK_SAMPLES - 1; 3],
        &mut buffer,
    );
    if buffer.indices.is_empty() {
        return None;
    }
    let h = grid.spacing_m;
    let keys = buffer
        .surface_points
        .iter()
        .map(|c| cell_key([first[0] + c[0], first[1] + c[1], first[2] + c[2]]))
        .collect();
    let positions = buffer
        .positions
        .iter()
        .map(|p| {
            std::array::from_fn(|k| grid.origin[k] + (f64::from(first[k]) + f64::from(p[k])) * h)
        })
        .collect();
    // Surface Nets winds its quads with normals toward the positive side: flip them to
    // point into free space.
    let triangles = buffer
        .indices
        .chunks_exact(3)
        .map(|t| [t[0], t[2], t[1]])
        .collect();
    Some(ChunkMesh {
        keys,
        positions,
        triangles,
    })
}

/// Meshes the zero level set of `field` over `grid` (see the module doc).
pub fn mesh_field<F: ChunkedField>(field: &F, grid: &Grid) -> Result<Mesh, ImplicitError> {
    let [cx, cy, cz] = grid.chunks().map(|n| n as usize);
    let chunks: Vec<ChunkMesh> = (0..cx * cy * cz)
        .into_par_iter()
        .filter_map(|i| {
            let c = [i % cx, (i / cx) % cy, i / (cx * cy)];
            mesh_chunk(field, grid, c.map(|k| k as u32 * CHUNK_CELLS))
        })
        .collect();
    merge(&chunks)
}

/// Joins chunk meshes in order, merging vertices of the same global cell; only vertices used
/// by a triangle are kept.
fn merge(chunks: &[ChunkMesh]) -> Result<Mesh, ImplicitError> {
    let mut mesh = Mesh::default();
    let mut index: HashMap<u64, u32> = HashMap::new();
    for chunk in chunks {
        let mut local = vec![u32::MAX; chunk.keys.len()];
        for t in &chunk.triangles {
            let mut tri = [0u32; 3];
            for (out, &v) in tri.iter_mut().zip(t) {
                let v = v as usize;
                if local[v] == u32::MAX {
                    let next = u32::try_from(mesh.vertices.len())
                        .map_err(|_| ImplicitError::TooManyVertices)?;
                    local[v] = *index.entry(chunk.keys[v]).or_insert_with(|| {
                        mesh.vertices.push(chunk.positions[v]);
                        next
                    });
                }
                *out = local[v];
            }
            mesh.triangles.push(tri);
        }
    }
    if mesh.triangles.is_empty() {
        return Err(ImplicitError::NoSurface);
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ball of radius 1 m at `c`, culled per chunk by its 1-Lipschitz distance.
    struct Ball {
        c: [f64; 3],
    }

    impl Ball {
        fn value(&self, p: [f64; 3]) -> f64 {
            let d: f64 = (0..3).map(|k| (p[k] - self.c[k]).powi(2)).sum();
            d.sqrt() - 1.0
        }
    }

    impl ChunkedField for Ball {
        fn chunk(&self, lo: [f64; 3], hi: [f64; 3]) -> Option<impl Fn([f64; 3]) -> f64 + '_> {
            let mid: [f64; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
            let half: f64 = (0..3).map(|k| (0.5 * (hi[k] - lo[k])).powi(2)).sum();
            (self.value(mid).abs() <= half.sqrt()).then_some(|p| self.value(p))
        }
    }

    fn ball_mesh(spacing_m: f64) -> Mesh {
        let ball = Ball {
            c: [0.3, -0.2, 0.1],
        };
        let grid = Grid::covering([-1.5; 3], [2.0; 3], spacing_m).unwrap();
        mesh_field(&ball, &grid).unwrap()
    }

    #[test]
    fn every_edge_is_shared_by_two_triangles_across_chunks() {
        let mesh = ball_mesh(0.05);
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &mesh.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                // Oriented: a closed, consistently wound surface cancels every edge.
                *edges.entry((a.min(b), a.max(b))).or_default() += if a < b { 1 } else { -1 };
            }
        }
        assert!(edges.values().all(|&n| n == 0), "open or misoriented edges");
        assert!(mesh.vertices.len() > 1000);
    }

    #[test]
    fn normals_point_into_the_negative_side() {
        let mesh = ball_mesh(0.1);
        let c = [0.3, -0.2, 0.1];
        let mut bad = 0;
        for t in &mesh.triangles {
            let [a, b, d] = t.map(|i| mesh.vertices[i as usize]);
            let u: [f64; 3] = std::array::from_fn(|k| b[k] - a[k]);
            let v: [f64; 3] = std::array::from_fn(|k| d[k] - a[k]);
            let n = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let out: f64 = (0..3).map(|k| n[k] * (a[k] - c[k])).sum();
            if out >= 0.0 {
                bad += 1;
            }
        }
        // Surface Nets' quads are not planar: a few of their halves lean over.
        assert!(
            bad * 200 < mesh.triangles.len(),
            "{bad} of {}",
            mesh.triangles.len()
        );
    }

    #[test]
    fn same_field_same_mesh() {
        assert_eq!(
            ball_mesh(0.07).content_hash(),
            ball_mesh(0.07).content_hash()
        );
    }

    #[test]
    fn bad_grids_are_refused() {
        assert!(matches!(
            Grid::covering([0.0; 3], [1.0; 3], 0.0),
            Err(ImplicitError::BadSpacing(_))
        ));
        assert!(matches!(
            Grid::covering([0.0; 3], [1e6; 3], 1e-3),
            Err(ImplicitError::TooLarge { .. })
        ));
        assert!(matches!(
            Grid::covering([0.0; 3], [1e4, 1e4, 10.0], 0.1),
            Err(ImplicitError::TooManyChunks { .. })
        ));
        let far = Ball { c: [50.0; 3] };
        let grid = Grid::covering([0.0; 3], [1.0; 3], 0.1).unwrap();
        assert_eq!(mesh_field(&far, &grid), Err(ImplicitError::NoSurface));
    }
}
