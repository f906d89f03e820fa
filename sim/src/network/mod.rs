//! Tunnel networks: junctions, side galleries, chambers with dead-end pockets and dead ends,
//! which one swept tube cannot make. The free space is the union of passages (a centre line
//! through nodes with a circular, flat-floored horseshoe or elliptic section, each end open,
//! flat-capped or rounded) and chambers (rounded boxes, ellipsoids), its wall displaced by
//! optional seeded noise; the wall is the zero level set of that union's signed field,
//! meshed by [`crate::mesh::implicit`] on a grid of [`NetworkSpec::grid_m`] (default 0.1 m:
//! ranges within about a centimetre of the analytic wall away from creases).
//!
//! [`Preset`]s give the hard cases with their [`Route`]s: the centre line a flight should
//! follow, as an [`Axis`](crate::tunnel::Axis) rounded through the junctions, and the
//! junctions' arc lengths along it.
//!
//! ```
//! use nalgebra::{Point3, Vector3};
//! use tunnel_sim::network::{End, NetworkSpec, PassageSpec, Section, build_mesh};
//! use tunnel_sim::world::World;
//! let nodes = [Point3::new(0.0, 0.0, 0.0), Point3::new(12.0, 0.0, 0.0)];
//! let p = PassageSpec::straight("a", &nodes, Section::circular(2.0), [End::Flat, End::Flat]);
//! let mut spec = NetworkSpec::new(vec![p], vec![]);
//! spec.grid_m = 0.25;
//! let world = World::new(&build_mesh(&spec).unwrap(), None).unwrap();
//! let up = world.cast_ray(&Point3::new(6.0, 0.0, 0.0), &Vector3::z(), 10.0).unwrap();
//! let ahead = world.cast_ray(&Point3::new(6.0, 0.0, 0.0), &Vector3::x(), 10.0).unwrap();
//! assert!((up - 2.0).abs() < 0.05 && (ahead - 6.0).abs() < 0.05);
//! ```

mod field;
mod layout;
mod presets;
mod primitive;
mod route;
mod section;
mod spec;
#[cfg(test)]
mod tests;

pub use field::FreeSpace;
pub use layout::{Layout, POCKET_M, Pocket, chamber, dead_end, fork, main_line};
pub use presets::{
    ARM_M, CHAMBER_HALF_M, DEAD_END_M, PRESET_LAYOUT, PRESET_NAMES, PRESET_RADIUS_M, Preset,
};
pub use route::{
    END_MARGIN_M, Junction, JunctionKind, ROUTE_STEP_M, Route, RouteKind, RouteSpec, START_S_M,
    filleted,
};
pub use section::{End, MAX_HALF_EXTENT_M, MIN_HALF_EXTENT_M, Section};
pub use spec::{
    CELLS_PER_HALF_EXTENT, ChamberShape, ChamberSpec, DEFAULT_GRID_M, MAX_CHAMBER_HALF_EXTENT_M,
    MAX_TANGENT_Z, NetworkSpec, PassageSpec, SMOOTH_STEP_M,
};

use crate::mesh::Mesh;
use crate::mesh::implicit::{ImplicitError, mesh_field};
use crate::tunnel::AxisError;

/// Why a network, its mesh or a route could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NetworkError {
    /// A size or parameter is out of range.
    #[error("invalid network parameter {name} = {value}: expected {expected}")]
    InvalidParameter {
        /// What (e.g. `passage "stem": radius_m`).
        name: String,
        /// Its value.
        value: f64,
        /// The valid range.
        expected: &'static str,
    },
    /// The network has no passage and no chamber.
    #[error("the network has no passage and no chamber")]
    Empty,
    /// A passage has fewer than two nodes.
    #[error("passage {passage:?} has {count} node(s): it needs at least two")]
    TooFewNodes {
        /// The passage.
        passage: String,
        /// Its node count.
        count: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("{0} is not finite")]
    NonFinite(String),
    /// Two consecutive nodes coincide.
    #[error("{0} has two consecutive nodes at the same place")]
    RepeatedNode(String),
    /// A passage climbs or falls too steeply for a left/up frame.
    #[error("passage {passage:?} has a grade of {grade:.2} (at most ±0.98, 44°)")]
    TooSteep {
        /// The passage.
        passage: String,
        /// Rise over run.
        grade: f64,
    },
    /// The grid cannot resolve the narrowest section.
    #[error(
        "grid {grid_m} m is too coarse for the narrowest half-extent {narrowest_m} m: \
         at most {max_grid_m:.3} m (6 cells across it)"
    )]
    GridTooCoarse {
        /// The grid spacing, m.
        grid_m: f64,
        /// The narrowest section's or chamber's smallest half-extent, m.
        narrowest_m: f64,
        /// The coarsest grid allowed, m.
        max_grid_m: f64,
    },
    /// The meshing grid or mesh failed.
    #[error("meshing: {0}")]
    Meshing(#[from] ImplicitError),
    /// A route's axis could not be built.
    #[error("route axis: {0}")]
    Axis(#[from] AxisError),
    /// No preset has that name.
    #[error("no network preset {name:?}: the presets are {valid}")]
    UnknownPreset {
        /// The name asked for.
        name: String,
        /// The presets.
        valid: String,
    },
    /// The preset has no such route.
    #[error("network {preset:?} has no {route} route: its routes are {valid}")]
    UnknownRoute {
        /// The preset.
        preset: String,
        /// The route asked for.
        route: String,
        /// Its routes.
        valid: String,
    },
}

impl NetworkError {
    /// `Ok` when `ok` and `value` is finite, else [`NetworkError::InvalidParameter`].
    fn check(name: String, value: f64, ok: bool, expected: &'static str) -> Result<(), Self> {
        if ok && value.is_finite() {
            Ok(())
        } else {
            Err(NetworkError::InvalidParameter {
                name,
                value,
                expected,
            })
        }
    }
}

/// Meshes the network of `spec`: the wall between its free space and the rock, normals
/// into the free space, open where a passage has an open end.
pub fn build_mesh(spec: &NetworkSpec) -> Result<Mesh, NetworkError> {
    let field = FreeSpace::new(spec)?;
    let grid = field.grid()?;
    Ok(mesh_field(&field, &grid)?)
}
