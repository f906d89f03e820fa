//! The world the plant flies in: the tunnel wall as a parry3d [`TriMesh`] (with its BVH) and,
//! when known, the tunnel axis. Ray casts for the LiDARs and a clearance (distance to the
//! wall) query for collision checks and reports.
//!
//! parry3d works in f32; positions are converted from the simulator's f64 here. A tunnel
//! a few hundred metres long keeps f32 rounding below 0.1 mm.
//!
//! ```
//! use nalgebra::{Point3, Vector3};
//! use tunnel_sim::tunnel::{generate, Shape, TunnelSpec};
//! use tunnel_sim::world::World;
//! let mut spec = TunnelSpec::new(Shape::Straight);
//! spec.length_m = 20.0;
//! let world = World::from_tunnel(&generate(&spec).unwrap()).unwrap();
//! let up = world.cast_ray(&Point3::new(10.0, 0.0, 0.0), &Vector3::z(), 50.0).unwrap();
//! assert!((up - 2.0).abs() < 0.01);
//! assert!((world.clearance(&Point3::new(10.0, 0.5, 0.0)) - 1.5).abs() < 0.02);
//! ```

use nalgebra::{Point3, Vector3};
use parry3d::math::Vector;
use parry3d::query::{PointQuery, Ray, RayCast};
use parry3d::shape::TriMesh;

use crate::mesh::{Mesh, MeshError};
use crate::tunnel::{Axis, Tunnel};

mod ray_fan;

pub use ray_fan::{RAY_FAN_CAPACITY, RayFan};

/// Length of the origin nudge of a retried ray cast, m (see [`World::cast_ray_f32`]).
pub const EDGE_NUDGE_M: f32 = 2e-4;

/// How far [`World::encloses`] looks for a wall on every side, m (beyond the widest
/// tunnel or mine gallery a UAV flies through).
pub const ENCLOSURE_RANGE_M: f64 = 100.0;

/// Why a world could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// The mesh is unusable (no triangles, non-finite vertex, bad index).
    #[error("world mesh: {0}")]
    Mesh(#[from] MeshError),
    /// parry3d refused the mesh.
    #[error("world mesh rejected by parry3d: {0}")]
    TriMesh(String),
}

/// A query needs the tunnel axis but the world has none (e.g. an imported mesh without an
/// axis file).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the tunnel axis is unavailable (no axis was given for this mesh)")]
pub struct AxisUnavailable;

/// The tunnel wall and its optional axis.
pub struct World {
    trimesh: TriMesh,
    axis: Option<Axis>,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("triangles", &self.trimesh.indices().len())
            .field("axis", &self.axis.as_ref().map(Axis::length_m))
            .finish()
    }
}

/// Converts a simulator point or vector to parry3d's f32 vector.
#[inline]
pub fn to_parry(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

impl World {
    /// Builds the BVH over `mesh`; `axis` is the tunnel axis if known.
    pub fn new(mesh: &Mesh, axis: Option<Axis>) -> Result<World, WorldError> {
        mesh.validate()?;
        let vertices = mesh
            .vertices
            .iter()
            .map(|v| Vector::new(v[0] as f32, v[1] as f32, v[2] as f32))
            .collect();
        let trimesh = TriMesh::new(vertices, mesh.triangles.clone())
            .map_err(|e| WorldError::TriMesh(e.to_string()))?;
        Ok(World { trimesh, axis })
    }

    /// The world of a generated tunnel (its mesh and axis).
    pub fn from_tunnel(tunnel: &Tunnel) -> Result<World, WorldError> {
        World::new(&tunnel.mesh, Some(tunnel.axis.clone()))
    }

    /// The tunnel axis, if known.
    pub fn axis(&self) -> Option<&Axis> {
        self.axis.as_ref()
    }

    /// The tunnel axis, or [`AxisUnavailable`] for a world without one.
    pub fn require_axis(&self) -> Result<&Axis, AxisUnavailable> {
        self.axis.as_ref().ok_or(AxisUnavailable)
    }

    /// The parry3d mesh, for contact and distance queries with other shapes (world frame).
    pub fn trimesh(&self) -> &TriMesh {
        &self.trimesh
    }

    /// Distance along the unit direction `dir` from `origin` to the first wall hit within
    /// `max_m`, m; `None` if nothing is hit. Allocation free.
    #[inline]
    pub fn cast_ray(&self, origin: &Point3<f64>, dir: &Vector3<f64>, max_m: f64) -> Option<f64> {
        self.cast_ray_f32(to_parry(&origin.coords), to_parry(dir), max_m as f32)
            .map(f64::from)
    }

    /// [`World::cast_ray`] in parry3d's f32 types (the LiDAR's inner loop).
    ///
    /// parry3d's ray–triangle test is not watertight: a ray that meets the mesh exactly on
    /// an edge shared by two triangles can slip between them (this happens systematically
    /// for beams lying in the plane of a vertex ring, e.g. from a pose placed exactly on a
    /// ring). A miss is therefore cast once more from an origin nudged by
    /// [`EDGE_NUDGE_M`]; the range changes by at most that much. Genuine misses (open
    /// tunnel ends, beyond `max_m`) cost two casts.
    ///
    /// This is the reference cast; many rays from one origin (a LiDAR scan) are cheaper
    /// through [`World::ray_fan`], with the same results.
    #[inline]
    pub fn cast_ray_f32(&self, origin: Vector, dir: Vector, max_m: f32) -> Option<f32> {
        self.trimesh
            .cast_local_ray(&Ray::new(origin, dir), max_m, false)
            .or_else(|| self.cast_ray_nudged(origin, dir, max_m))
    }

    /// The retry of [`World::cast_ray_f32`] after a miss: the cast from the nudged origin.
    #[inline]
    fn cast_ray_nudged(&self, origin: Vector, dir: Vector, max_m: f32) -> Option<f32> {
        let nudged = origin + Vector::new(0.61, -0.43, 0.67) * EDGE_NUDGE_M;
        self.trimesh
            .cast_local_ray(&Ray::new(nudged, dir), max_m, false)
    }

    /// Prepares casting many rays from `origin` (m, world frame, parry3d's f32 type), e.g.
    /// the beams of one LiDAR scan: see [`RayFan`]. Allocation free.
    pub fn ray_fan(&self, origin: Vector) -> RayFan<'_> {
        RayFan::new(self, origin)
    }

    /// Whether `p` lies inside the tunnel: rays to the left, right, up and down of the
    /// horizontal heading `heading_rad` (rad from +x toward +y) all meet the wall within
    /// [`ENCLOSURE_RANGE_M`]. A point beside or above a tunnel sees open space on one side
    /// at least; the open ends of a tunnel lie ahead and behind, which are not cast.
    pub fn encloses(&self, p: &Point3<f64>, heading_rad: f64) -> bool {
        let left = Vector3::new(-heading_rad.sin(), heading_rad.cos(), 0.0);
        [left, -left, Vector3::z(), -Vector3::z()]
            .iter()
            .all(|d| self.cast_ray(p, d, ENCLOSURE_RANGE_M).is_some())
    }

    /// Distance from `p` to the nearest point of the wall, m (the wall is a surface: the
    /// value is the same on either side of it).
    pub fn clearance(&self, p: &Point3<f64>) -> f64 {
        f64::from(
            self.trimesh
                .distance_to_local_point(to_parry(&p.coords), false),
        )
    }
}
