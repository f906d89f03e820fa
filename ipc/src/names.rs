//! Service names: one leaf per sample type, under a per-run prefix so runs and
//! parallel tests never meet.

/// Leaf name of the top LiDAR's sweeps.
pub const SCAN_TOP: &str = "scan/top";
/// Leaf name of the bottom LiDAR's sweeps.
pub const SCAN_BOTTOM: &str = "scan/bottom";
/// Leaf name of the event a lock-step plant notifies once it has published
/// all the sweeps of one instant (the executive's data trigger). Sensor
/// drivers do not notify it: a time-triggered executive never waits on it.
pub const SCAN: &str = "scan";
/// Leaf name of the IMU service.
pub const IMU: &str = "imu";
/// Leaf name of the flight-controller link's health, published by the bridge.
pub const FC_LINK: &str = "fc/link";
/// Leaf name of the branch a mission planner chooses for the junctions ahead.
pub const BRANCH: &str = "branch";
/// Leaf name of the command service.
pub const COMMAND: &str = "command";
/// Leaf name of the telemetry service.
pub const TELEMETRY: &str = "telemetry";
/// Leaf name of the simulator's ground-truth service.
pub const TRUTH: &str = "truth";

/// Why a service name could not be built.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum ServiceNameError {
    /// The prefix is empty, non-ASCII, or contains characters other than
    /// letters, digits, `_`, `-`, `.` and `/`.
    #[error("service prefix {0:?} must be non-empty ASCII letters, digits, '_', '-', '.' or '/'")]
    BadPrefix(String),
    /// The full name would exceed iceoryx2's 255-byte limit.
    #[error("service name {0:?} is longer than 255 bytes")]
    TooLong(String),
}

/// The full service name `"{prefix}/{leaf}"`, checked against iceoryx2's rules.
///
/// ```
/// assert_eq!(tunnel_ipc::service_name("uav1", tunnel_ipc::SCAN_TOP).unwrap(), "uav1/scan/top");
/// assert!(tunnel_ipc::service_name("", tunnel_ipc::SCAN_TOP).is_err());
/// ```
pub fn service_name(prefix: &str, leaf: &str) -> Result<String, ServiceNameError> {
    let ok = !prefix.is_empty()
        && !prefix.starts_with("iox2://")
        && prefix
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.' | b'/'));
    if !ok {
        return Err(ServiceNameError::BadPrefix(prefix.to_string()));
    }
    let name = format!("{prefix}/{leaf}");
    if name.len() > 255 {
        return Err(ServiceNameError::TooLong(name));
    }
    Ok(name)
}
