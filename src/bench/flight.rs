//! What a flight is: the world, the start pose, when it ends, and how the
//! sensors are set up. Built from a scenario preset or an imported mesh.

use anyhow::{Context, Result, bail};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use std::path::PathBuf;
use tunnel_sim::lidar::LidarConfig;
use tunnel_sim::scenario::{EndCondition, Scenario};
use tunnel_sim::world::World;

/// Where to fly.
#[derive(Debug, Clone)]
pub enum Course {
    /// A named preset of `tunnel_sim::scenario`.
    Scenario(String),
    /// An imported mesh (OBJ or STL), optional axis CSV, start pose and distance.
    Mesh {
        /// Mesh file.
        mesh: PathBuf,
        /// Axis CSV (`x,y,z` per line), if the tunnel has one.
        axis: Option<PathBuf>,
        /// Start position (m) and yaw (rad) in the mesh's frame.
        start: [f64; 4],
        /// Distance to fly (along the axis, or as flown without one), m.
        distance_m: f64,
    },
}

/// The flight's fixed setup.
pub struct Flight {
    /// Name for reports.
    pub name: String,
    /// Tunnel mesh (BVH) and axis.
    pub world: World,
    /// Start pose, world←body.
    pub start: Isometry3<f64>,
    /// When the flight is over.
    pub end: End,
    /// Speed law defaults of the preset, m/s (vmax, vmin).
    pub speed_law: (f64, f64),
    /// The LiDARs (top, bottom).
    pub lidars: (LidarConfig, LidarConfig),
}

/// When a flight is over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// After this distance along the axis, m.
    Distance(f64),
    /// After this many laps of a closed circuit.
    Laps(u32),
    /// After this distance flown (no axis), m.
    Flown(f64),
}

impl Flight {
    /// Builds the flight for `course`; `laps` overrides a circuit's lap count.
    pub fn new(course: &Course, laps: Option<u32>) -> Result<Flight> {
        if laps == Some(0) {
            bail!("--laps must be at least 1");
        }
        match course {
            Course::Scenario(name) => {
                let sc = Scenario::by_name(name)?;
                let tunnel = sc
                    .generate()
                    .with_context(|| format!("generating the tunnel of scenario {name}"))?;
                let start = sc.start_pose(&tunnel.axis);
                let world = World::from_tunnel(&tunnel)?;
                let end = match sc.end {
                    EndCondition::DistanceAlongAxis { .. } if laps.is_some() => {
                        bail!("--laps applies to a closed circuit (eight), not to {name}")
                    }
                    EndCondition::DistanceAlongAxis { s_m } => End::Distance(s_m - sc.start_s_m),
                    EndCondition::Laps { laps: l } => End::Laps(laps.unwrap_or(l)),
                };
                Ok(Flight {
                    name: sc.name.to_string(),
                    world,
                    start,
                    end,
                    speed_law: (sc.speed.vmax_mps, sc.speed.vmin_mps),
                    lidars: (LidarConfig::default_top(), LidarConfig::default_bottom()),
                })
            }
            Course::Mesh {
                mesh,
                axis,
                start,
                distance_m,
            } => {
                if !(distance_m.is_finite() && *distance_m > 0.0) {
                    bail!("--distance must be a positive number of metres");
                }
                if laps.is_some() {
                    bail!("--laps applies to a closed circuit preset (eight), not to a mesh");
                }
                let m = tunnel_sim::mesh::read_mesh(mesh)?;
                let axis = match axis {
                    Some(p) => Some(tunnel_sim::mesh::read_axis_csv(p, false)?),
                    None => None,
                };
                let has_axis = axis.is_some();
                let world = World::new(&m, axis)?;
                let pose = Isometry3::from_parts(
                    Translation3::new(start[0], start[1], start[2]),
                    UnitQuaternion::from_euler_angles(0.0, 0.0, start[3]),
                );
                let p = Point3::from(pose.translation.vector);
                if !world.encloses(&p, start[3]) {
                    bail!(
                        "the start {},{},{} is not inside the tunnel of {}: no wall to the left, \
                         right, above or below it within {} m",
                        start[0],
                        start[1],
                        start[2],
                        mesh.display(),
                        tunnel_sim::world::ENCLOSURE_RANGE_M
                    );
                }
                Ok(Flight {
                    name: mesh.display().to_string(),
                    world,
                    start: pose,
                    end: if has_axis {
                        End::Distance(*distance_m)
                    } else {
                        End::Flown(*distance_m)
                    },
                    speed_law: (3.0, 1.0),
                    lidars: (LidarConfig::default_top(), LidarConfig::default_bottom()),
                })
            }
        }
    }
}
