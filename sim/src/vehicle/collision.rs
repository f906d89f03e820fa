//! Collision of the airframe with the tunnel: the airframe is a sphere of its
//! half span around the centre of mass; it touches the wall when the nearest
//! point of the mesh is closer than the radius. The query is parry3d's BVH
//! point projection, bounded by the radius, so far-away triangles cost nothing.
//!
//! The mesh is taken in world coordinates (its vertices are world points, as
//! the tunnel generator and importers produce them). parry3d works in `f32`;
//! positions are converted at the call.
//!
//! ```
//! use nalgebra::{Isometry3, Vector3};
//! use parry3d::math::Vector;
//! use parry3d::shape::TriMesh;
//! use tunnel_sim::vehicle::Collision;
//! // A 10 m × 10 m wall in the plane x = 1.
//! let v = vec![
//!     Vector::new(1.0, -5.0, -5.0),
//!     Vector::new(1.0, 5.0, -5.0),
//!     Vector::new(1.0, 5.0, 5.0),
//!     Vector::new(1.0, -5.0, 5.0),
//! ];
//! let wall = TriMesh::new(v, vec![[0, 1, 2], [0, 2, 3]])?;
//! let c = Collision::new(0.4);
//! assert!(c.check(&wall, &Isometry3::translation(0.0, 0.0, 0.0)).is_none());
//! let hit = c.check(&wall, &Isometry3::translation(0.7, 0.0, 0.0)).ok_or("no contact")?;
//! assert!((hit.distance_m - 0.3).abs() < 1e-5);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use nalgebra::{Isometry3, Vector3};
use parry3d::math::Vector;
use parry3d::query::PointQuery;
use parry3d::shape::TriMesh;

/// A contact between the airframe sphere and the mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Nearest point of the mesh, world frame, m.
    pub point_m: Vector3<f64>,
    /// Distance from the centre of mass to that point, m (below the radius).
    pub distance_m: f64,
    /// How far the sphere reaches into the wall: radius − distance, m.
    pub penetration_m: f64,
}

/// A crash: the first contact, when and where it happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrashRecord {
    /// Plant time of the crash, ns.
    pub time_ns: u64,
    /// Position of the centre of mass at the crash, world frame, m.
    pub position_m: Vector3<f64>,
    /// Velocity at the crash, world frame, m/s.
    pub velocity_mps: Vector3<f64>,
    /// The contact that ended the flight.
    pub contact: Contact,
}

/// The airframe's collision shape: a sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collision {
    radius_m: f64,
}

impl Collision {
    /// A sphere of `radius_m` (the half span, 0.4 m for the paper's airframe).
    pub fn new(radius_m: f64) -> Self {
        Self { radius_m }
    }

    /// The sphere radius, m.
    pub fn radius_m(&self) -> f64 {
        self.radius_m
    }

    /// The contact of the sphere centred at `pose`'s origin with `mesh` (world
    /// coordinates), or `None` when the nearest triangle is at least a radius away.
    /// A non-finite pose gives `None`.
    pub fn check(&self, mesh: &TriMesh, pose: &Isometry3<f64>) -> Option<Contact> {
        let c = pose.translation.vector;
        let p = Vector::new(c.x as f32, c.y as f32, c.z as f32);
        let proj = mesh.project_local_point_with_max_dist(p, false, self.radius_m as f32)?;
        let point_m = Vector3::new(
            f64::from(proj.point.x),
            f64::from(proj.point.y),
            f64::from(proj.point.z),
        );
        let distance_m = (point_m - c).norm();
        (distance_m < self.radius_m).then_some(Contact {
            point_m,
            distance_m,
            penetration_m: self.radius_m - distance_m,
        })
    }
}
