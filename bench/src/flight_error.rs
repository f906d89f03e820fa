//! Why a flight could not be set up ([`crate::flight::Flight::new`]): one variant per
//! refusal, the mesh's path or the scenario's name kept where it helps.

use std::path::PathBuf;
use tunnel_sim::mesh::{AxisImportError, MeshImportError};
use tunnel_sim::scenario::UnknownScenario;
use tunnel_sim::tunnel::{AxisError, GenerateError};
use tunnel_sim::world::{AxisUnavailable, WorldError};

/// Why a flight could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum FlightError {
    /// `--laps 0` was asked for.
    #[error("--laps must be at least 1")]
    ZeroLaps,
    /// The scenario name is not a preset.
    #[error(transparent)]
    UnknownScenario(#[from] UnknownScenario),
    /// The scenario's tunnel could not be generated.
    #[error("generating the tunnel of scenario {name}")]
    Generate {
        /// The scenario.
        name: String,
        /// Why generation failed.
        #[source]
        source: GenerateError,
    },
    /// The world (mesh BVH and axis) could not be built.
    #[error(transparent)]
    World(#[from] WorldError),
    /// `--laps` was given for a scenario that ends after a distance.
    #[error("--laps applies to a closed circuit (eight), not to {name}")]
    LapsOnOpenScenario {
        /// The scenario.
        name: String,
    },
    /// `--distance` is not a positive finite number.
    #[error("--distance must be a positive number of metres")]
    Distance,
    /// The mesh file could not be read.
    #[error(transparent)]
    Mesh(#[from] MeshImportError),
    /// The axis CSV could not be read.
    #[error(transparent)]
    AxisFile(#[from] AxisImportError),
    /// The axis could not be rebuilt in the shifted frame.
    #[error("shifting the axis")]
    ShiftAxis(#[source] AxisError),
    /// `--laps` was given for a mesh without a closed axis.
    #[error("--laps needs a closed circuit: an axis file whose last point comes back to its first")]
    LapsWithoutCircuit,
    /// The axis does not run inside the mesh's tunnel.
    #[error("the axis does not run inside {mesh}")]
    AxisOutsideMesh {
        /// The mesh file.
        mesh: PathBuf,
        /// What the check found.
        #[source]
        source: AxisCheckError,
    },
    /// No wall surrounds the start position within the enclosure range.
    #[error(
        "the start {},{},{} is not inside the tunnel of {mesh}: no wall to the left, right, above \
         or below it within {range_m} m",
        .start[0], .start[1], .start[2]
    )]
    StartOutside {
        /// The start position as given, m.
        start: [f64; 3],
        /// The mesh file.
        mesh: PathBuf,
        /// The range searched for walls, m.
        range_m: f64,
    },
    /// The start heading points against the axis (90° or more from it).
    #[error(
        "the start heading (yaw {yaw_rad} rad) points against the axis, {off_deg:.0}° from it: \
         the axis runs toward {axis_deg:.0}° there (yaw {axis_rad:.4} flies along it); head the \
         start less than 90° from it, or reverse the axis file",
        axis_rad = .axis_deg.to_radians()
    )]
    AgainstAxis {
        /// The start yaw, rad.
        yaw_rad: f64,
        /// The axis direction at the start, degrees.
        axis_deg: f64,
        /// The start heading's angle from it, degrees (90–180).
        off_deg: f64,
    },
    /// An open axis ends before the requested distance.
    #[error(
        "--distance {distance_m} m runs past the end of the axis: {ahead_m:.1} m of it lie ahead \
         of the start"
    )]
    PastAxisEnd {
        /// The requested distance, m.
        distance_m: f64,
        /// Axis length ahead of the start, m.
        ahead_m: f64,
    },
}

/// Why [`crate::flight::check_axis_inside`] refused a world's axis.
#[derive(Debug, thiserror::Error)]
pub enum AxisCheckError {
    /// The world has no axis to check.
    #[error(transparent)]
    NoAxis(#[from] AxisUnavailable),
    /// More than one in ten stations along the axis lie outside the tunnel.
    #[error("{outside} of {stations} stations are outside it (first at s = {first_s_m:.1} m)")]
    Outside {
        /// Stations outside.
        outside: usize,
        /// Stations checked.
        stations: usize,
        /// Arc length of the first station outside, m.
        first_s_m: f64,
    },
}
