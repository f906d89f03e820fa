//! What a flight is: the world, the start pose, when it ends, and how the
//! sensors are set up. Built from a scenario preset or an imported mesh.

use crate::flight_error::{AxisCheckError, FlightError};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use std::path::PathBuf;
use tunnel_sim::lidar::LidarModel;
use tunnel_sim::scenario::{EndCondition, Scenario};
use tunnel_sim::world::World;

/// Where to fly.
#[derive(Debug, Clone)]
pub enum Course {
    /// A named preset of `tunnel_sim::scenario`.
    Scenario(String),
    /// An imported mesh (OBJ, STL or COLLADA), optional axis CSV, start pose and distance.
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
    pub lidars: (LidarModel, LidarModel),
    /// How far an imported mesh far from its origin was shifted to be flown (the
    /// report's positions are in the shifted frame), m; the plant warns of it.
    pub origin_shift_m: Option<nalgebra::Vector3<f64>>,
}

/// When a flight is over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// After this distance along the axis, m.
    Distance(f64),
    /// After this many laps of a closed circuit.
    Laps(u32),
    /// After this net distance along the start heading (no axis), m
    /// ([`crate::net_progress`]).
    Flown(f64),
}

impl Flight {
    /// Builds the flight for `course`; `laps` overrides a circuit's lap count.
    pub fn new(course: &Course, laps: Option<u32>) -> Result<Flight, FlightError> {
        if laps == Some(0) {
            return Err(FlightError::ZeroLaps);
        }
        match course {
            Course::Scenario(name) => {
                let sc = Scenario::by_name(name)?;
                let tunnel = sc.generate().map_err(|source| FlightError::Generate {
                    name: name.clone(),
                    source,
                })?;
                let start = sc.start_pose(&tunnel.axis);
                let world = World::from_tunnel(&tunnel)?;
                let end = match sc.end {
                    EndCondition::DistanceAlongAxis { .. } if laps.is_some() => {
                        return Err(FlightError::LapsOnOpenScenario { name: name.clone() });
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
                    lidars: (LidarModel::default_top(), LidarModel::default_bottom()),
                    origin_shift_m: None,
                })
            }
            Course::Mesh {
                mesh,
                axis,
                start,
                distance_m,
            } => {
                if !(distance_m.is_finite() && *distance_m > 0.0) {
                    return Err(FlightError::Distance);
                }
                let mut m = tunnel_sim::mesh::read_mesh(mesh)?;
                let mut axis = match axis {
                    Some(p) => Some(tunnel_sim::mesh::read_axis_csv_detect(p)?),
                    None => None,
                };
                let given = *start;
                let mut start = given;
                let origin_shift_m = super::local_frame::local_origin(&m);
                if let Some(o) = origin_shift_m {
                    axis = super::local_frame::shift(&mut m, axis, &o)?;
                    for k in 0..3 {
                        start[k] -= o[k];
                    }
                }
                let closed = axis.as_ref().is_some_and(|a| a.is_closed());
                if laps.is_some() && !closed {
                    return Err(FlightError::LapsWithoutCircuit);
                }
                let has_axis = axis.is_some();
                let world = World::new(&m, axis)?;
                if has_axis {
                    check_axis_inside(&world).map_err(|source| FlightError::AxisOutsideMesh {
                        mesh: mesh.clone(),
                        source,
                    })?;
                }
                let pose = Isometry3::from_parts(
                    Translation3::new(start[0], start[1], start[2]),
                    UnitQuaternion::from_euler_angles(0.0, 0.0, start[3]),
                );
                let p = Point3::from(pose.translation.vector);
                if !world.encloses(&p, start[3]) {
                    return Err(FlightError::StartOutside {
                        start: [given[0], given[1], given[2]],
                        mesh: mesh.clone(),
                        range_m: tunnel_sim::world::ENCLOSURE_RANGE_M,
                    });
                }
                if let Some(a) = world.axis() {
                    check_start_on_axis(a, &pose, start[3], *distance_m)?;
                }
                Ok(Flight {
                    name: mesh.display().to_string(),
                    world,
                    start: pose,
                    end: match (has_axis, laps) {
                        (true, Some(l)) => End::Laps(l),
                        (true, None) => End::Distance(*distance_m),
                        (false, _) => End::Flown(*distance_m),
                    },
                    speed_law: (3.0, 1.0),
                    lidars: (LidarModel::default_top(), LidarModel::default_bottom()),
                    origin_shift_m,
                })
            }
        }
    }
}

/// Fails unless at least 90 % of 20 stations spread along the axis lie inside
/// the tunnel ([`World::encloses`]; a scanned mesh may have a hole or two).
pub fn check_axis_inside(world: &World) -> Result<(), AxisCheckError> {
    let axis = world.require_axis()?;
    const STATIONS: usize = 20;
    let outside: Vec<f64> = (0..STATIONS)
        .map(|k| (k as f64 + 0.5) / STATIONS as f64 * axis.length_m())
        .filter(|&s| {
            let a = axis.at(s);
            !world.encloses(&a.position, a.tangent.y.atan2(a.tangent.x))
        })
        .collect();
    if outside.len() * 10 > STATIONS {
        return Err(AxisCheckError::Outside {
            outside: outside.len(),
            stations: STATIONS,
            first_s_m: outside[0],
        });
    }
    Ok(())
}

/// The start must head along the axis (its direction defines progress and ψd)
/// and, on an open axis, leave `distance_m` of it ahead.
fn check_start_on_axis(
    axis: &tunnel_sim::tunnel::Axis,
    pose: &Isometry3<f64>,
    yaw_rad: f64,
    distance_m: f64,
) -> Result<(), FlightError> {
    let q = axis.nearest(&Point3::from(pose.translation.vector));
    let t = axis.at(q.s_m).tangent;
    if t.x * yaw_rad.cos() + t.y * yaw_rad.sin() < 0.0 {
        let axis_rad = t.y.atan2(t.x);
        let off_rad = tunnel_sim::vehicle::wrap_pi(yaw_rad - axis_rad);
        return Err(FlightError::AgainstAxis {
            yaw_rad,
            axis_deg: axis_rad.to_degrees(),
            off_deg: off_rad.abs().to_degrees(),
        });
    }
    let ahead = axis.length_m() - q.s_m;
    if !axis.is_closed() && distance_m > ahead {
        return Err(FlightError::PastAxisEnd {
            distance_m,
            ahead_m: ahead,
        });
    }
    Ok(())
}
