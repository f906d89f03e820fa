//! Why the plant's loop could not start or had to stop: one error type for the whole
//! flight, each variant saying where it came from.

use tunnel_ipc::BusError;
use tunnel_sim::lidar::LidarModelError;
use tunnel_sim::vehicle::PlantError as VehicleError;
use tunnel_timing::{HistogramCreateError, ReleaseCreateError};

/// Why the plant's loop failed.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    /// The plant's node or one of its ports could not be opened.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// A port failed during the flight (loan, send, notify, wait or connection update).
    #[error("{op}: {detail}")]
    Ipc {
        /// What the plant was doing.
        op: &'static str,
        /// The transport's error.
        detail: String,
    },
    /// A LiDAR's configuration is invalid.
    #[error(transparent)]
    Lidar(#[from] LidarModelError),
    /// SCIP sensors were asked of a lock-step plant: a sensor on the wire keeps its
    /// own (real) time.
    #[error("the LiDARs are served over SCIP only in real time (--realtime)")]
    LidarServerLockStep,
    /// A MAVLink autopilot was asked of a lock-step plant.
    #[error("the flight controller is emulated over MAVLink only in real time (--realtime)")]
    MavlinkLockStep,
    /// The MAVLink autopilot could not be opened.
    #[error("the MAVLink autopilot: {0}")]
    Mavlink(String),
    /// The autopilot's offboard-loss timeout is not a positive number of seconds.
    #[error("the offboard-loss timeout must be a positive number of seconds, not {0}")]
    OffboardLoss(f64),
    /// A SCIP sensor could not be started on its address.
    #[error("serving a LiDAR over SCIP on {0}: {1}")]
    LidarServer(std::net::SocketAddr, String),
    /// The vehicle could not be built.
    #[error(transparent)]
    Vehicle(#[from] VehicleError),
    /// The airframe at the start pose touches a wall.
    #[error(
        "the start pose is {clearance_m:.2} m from a wall, closer than the airframe's radius \
         ({radius_m:.2} m): start further from the wall"
    )]
    StartInWall {
        /// Distance from the airframe's centre to the wall, m.
        clearance_m: f64,
        /// The airframe's radius, m.
        radius_m: f64,
    },
    /// The latency histogram could not be created.
    #[error(transparent)]
    Histogram(#[from] HistogramCreateError),
    /// The real-time scan clock could not be created.
    #[error(transparent)]
    Release(#[from] ReleaseCreateError),
    /// A fault of the campaign could not be injected.
    #[error(transparent)]
    Fault(#[from] crate::fault_inject::InjectError),
}

/// Turns a transport error into [`PlantError::Ipc`], naming what failed.
pub(crate) trait IpcContext<T> {
    /// `op`: what the plant was doing, e.g. `"sending a scan"`.
    fn ipc(self, op: &'static str) -> Result<T, PlantError>;
}

impl<T, E: core::fmt::Display> IpcContext<T> for Result<T, E> {
    fn ipc(self, op: &'static str) -> Result<T, PlantError> {
        self.map_err(|e| PlantError::Ipc {
            op,
            detail: e.to_string(),
        })
    }
}
