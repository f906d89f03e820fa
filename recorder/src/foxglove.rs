//! Channels Foxglove displays, JSON-encoded with Foxglove's schema names:
//!
//! - `foxglove/scan/top`, `foxglove/scan/bottom`: `foxglove.LaserScan` of
//!   each sweep, in the LiDAR's own frame (`lidar_top`, `lidar_bottom`);
//! - `foxglove/tf`: `foxglove.FrameTransform`s: each LiDAR's mount and tilt
//!   on `base_link`; `base_link` on `stabilised` (the frame's roll and pitch,
//!   so a 3D panel in `stabilised` shows the sections levelled); `section`,
//!   the tunnel frame's cross-section plane (its x along the tunnel y, its y
//!   up), on `stabilised`;
//! - `foxglove/circle`: circle C as a `foxglove.LaserScan` of constant range
//!   rc centred on (yc, zc) in `section`;
//! - `control`: the command, ψd (the heading error the controller turns to
//!   zero) from each estimator, circle C, mode and reasons, as plottable
//!   JSON numbers.
//!
//! Times are the samples' own stamps.
//!
//! ```
//! use tunnel_recorder::foxglove::tilt_rotation;
//! // Tilted up 45°: the LiDAR's x axis turns up, a rotation about y by −45°.
//! let [x, y, z, w] = tilt_rotation(std::f64::consts::FRAC_PI_4);
//! assert!(x == 0.0 && z == 0.0 && y < 0.0 && (w * w + y * y - 1.0).abs() < 1e-12);
//! ```

use crate::RecordError;
use crate::channels::json_channel;
use mcap::Writer;
use serde_json::{Value, json};
use std::io::{Seek, Write};
use tunnel_ipc::{LidarGeometry, LidarSample, Mount, TelemetrySample};

/// JSON Schema of `foxglove.LaserScan` (the fields Foxglove reads).
const LASER_SCAN_SCHEMA: &str = r#"{"title":"foxglove.LaserScan","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"frame_id":{"type":"string"},"pose":{"type":"object","properties":{"position":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"orientation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}},"start_angle":{"type":"number"},"end_angle":{"type":"number"},"ranges":{"type":"array","items":{"type":"number"}},"intensities":{"type":"array","items":{"type":"number"}}}}"#;

/// JSON Schema of `foxglove.FrameTransform`.
const FRAME_TRANSFORM_SCHEMA: &str = r#"{"title":"foxglove.FrameTransform","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},"translation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"rotation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}}"#;

/// JSON Schema of the `control` channel.
const CONTROL_SCHEMA: &str = r#"{"title":"tunnel.Control","type":"object","properties":{"vx_mps":{"type":"number"},"vy_mps":{"type":"number"},"vz_mps":{"type":"number"},"yaw_rate_radps":{"type":"number"},"psi_d_rad":{"type":"number"},"psi_cnn_rad":{"type":"number"},"psi_geometric_rad":{"type":"number"},"centre_y_m":{"type":"number"},"centre_z_m":{"type":"number"},"radius_m":{"type":"number"},"mode":{"type":"integer"},"reason":{"type":"integer"}}}"#;

/// Beams of the circle C scan.
const CIRCLE_BEAMS: usize = 72;

/// Ids of the Foxglove channels of one file.
#[derive(Debug, Clone, Copy)]
pub struct FoxgloveChannels {
    /// `foxglove/scan/top`, `foxglove/scan/bottom`.
    pub scans: [u16; 2],
    /// `foxglove/tf`.
    pub tf: u16,
    /// `foxglove/circle`.
    pub circle: u16,
    /// `control`.
    pub control: u16,
}

impl FoxgloveChannels {
    /// Adds the channels and their schemas to `w`.
    pub fn add<W: Write + Seek>(w: &mut Writer<W>) -> Result<Self, RecordError> {
        let scan = |w: &mut Writer<W>, topic| {
            json_channel(w, topic, "foxglove.LaserScan", LASER_SCAN_SCHEMA)
        };
        Ok(Self {
            scans: [
                scan(w, "foxglove/scan/top")?,
                scan(w, "foxglove/scan/bottom")?,
            ],
            tf: json_channel(
                w,
                "foxglove/tf",
                "foxglove.FrameTransform",
                FRAME_TRANSFORM_SCHEMA,
            )?,
            circle: scan(w, "foxglove/circle")?,
            control: json_channel(w, "control", "tunnel.Control", CONTROL_SCHEMA)?,
        })
    }

    /// The messages of one sweep: its scan and its LiDAR's mount.
    pub fn of_sweep(&self, mount: Mount, s: &LidarSample) -> [(u16, String); 2] {
        let g = &s.scan.geometry;
        let stamp = s.scan.stamp_ns;
        let [ox, oy, oz] = g.mount_offset_m;
        let scan = laser_scan(
            stamp,
            &frame_of(mount),
            [0.0; 3],
            g.angle_min_rad,
            g.angle_min_rad + g.angle_increment_rad * (g.beams().max(1) - 1) as f64,
            s.scan.ranges().iter().map(|r| finite_mm(*r, g)),
        );
        let tf = transform(
            stamp,
            "base_link",
            &frame_of(mount),
            [ox, oy, oz],
            tilt_rotation(g.tilt_rad),
        );
        [(self.scans[mount.index()], scan), (self.tf, tf)]
    }

    /// The messages of one frame's telemetry: attitude and section
    /// transforms, circle C and the control values.
    pub fn of_telemetry(&self, t: &TelemetrySample) -> [(u16, String); 4] {
        let stamp = t.stamp_ns;
        let (roll, pitch) = (f64::from(t.roll_rad), f64::from(t.pitch_rad));
        // base_link in stabilised: Ry(θ)·Rx(φ).
        let attitude = mul(quat_y(pitch), quat_x(roll));
        // The section plane: the tunnel frame (stabilised turned by −ψd
        // about z) with x along its y and y along its z.
        let psi = f64::from(t.psi_d_rad);
        let psi = if psi.is_finite() { psi } else { 0.0 };
        let section = mul(quat_z(-psi), [0.5, 0.5, 0.5, 0.5]);
        let tf = |child: &str, parent: &str, q| transform(stamp, parent, child, [0.0; 3], q);
        let rc = f64::from(t.radius_m);
        let circle = laser_scan(
            stamp,
            "section",
            [f64::from(t.centre_y_m), f64::from(t.centre_z_m), 0.0],
            -std::f64::consts::PI,
            std::f64::consts::PI,
            (0..CIRCLE_BEAMS).map(|_| json_number(rc)),
        );
        let control = json!({
            "vx_mps": t.vx_mps, "vy_mps": t.vy_mps, "vz_mps": t.vz_mps,
            "yaw_rate_radps": t.yaw_rate_radps,
            "psi_d_rad": t.psi_d_rad, "psi_cnn_rad": t.psi_cnn_rad,
            "psi_geometric_rad": t.psi_geometric_rad,
            "centre_y_m": t.centre_y_m, "centre_z_m": t.centre_z_m, "radius_m": t.radius_m,
            "mode": t.mode, "reason": t.reason,
        });
        [
            (self.tf, tf("base_link", "stabilised", attitude)),
            (self.tf, tf("section", "stabilised", section)),
            (self.circle, circle),
            (self.control, control.to_string()),
        ]
    }
}

/// The Foxglove frame of a LiDAR.
fn frame_of(mount: Mount) -> String {
    format!("lidar_{}", mount.name())
}

/// A range rounded to the millimetre; a non-return is `null`.
fn finite_mm(r: f32, g: &LidarGeometry) -> Value {
    if g.is_return(r) {
        json_number((f64::from(r) * 1000.0).round() / 1000.0)
    } else {
        Value::Null
    }
}

/// A JSON number, or `null` when not finite.
fn json_number(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

/// `foxglove.Time` of a stamp in ns.
pub(crate) fn time(stamp_ns: u64) -> Value {
    json!({"sec": stamp_ns / 1_000_000_000, "nsec": stamp_ns % 1_000_000_000})
}

/// A `foxglove.LaserScan` message.
fn laser_scan(
    stamp_ns: u64,
    frame: &str,
    position: [f64; 3],
    start_angle: f64,
    end_angle: f64,
    ranges: impl Iterator<Item = Value>,
) -> String {
    let [x, y, z] = position;
    json!({
        "timestamp": time(stamp_ns),
        "frame_id": frame,
        "pose": {"position": {"x": x, "y": y, "z": z}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
        "start_angle": start_angle,
        "end_angle": end_angle,
        "ranges": ranges.collect::<Vec<_>>(),
        "intensities": [],
    })
    .to_string()
}

/// A `foxglove.FrameTransform` message (rotation x, y, z, w).
pub(crate) fn transform(
    stamp_ns: u64,
    parent: &str,
    child: &str,
    t: [f64; 3],
    q: [f64; 4],
) -> String {
    json!({
        "timestamp": time(stamp_ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": {"x": t[0], "y": t[1], "z": t[2]},
        "rotation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]},
    })
    .to_string()
}

/// The rotation of a LiDAR tilted by τ (its x axis along (cos τ, 0, sin τ),
/// its y the body's): about y by −τ, as a quaternion (x, y, z, w).
pub fn tilt_rotation(tilt_rad: f64) -> [f64; 4] {
    quat_y(-tilt_rad)
}

pub(crate) fn quat_x(a: f64) -> [f64; 4] {
    [(a / 2.0).sin(), 0.0, 0.0, (a / 2.0).cos()]
}

pub(crate) fn quat_y(a: f64) -> [f64; 4] {
    [0.0, (a / 2.0).sin(), 0.0, (a / 2.0).cos()]
}

pub(crate) fn quat_z(a: f64) -> [f64; 4] {
    [0.0, 0.0, (a / 2.0).sin(), (a / 2.0).cos()]
}

/// Hamilton product a·b of quaternions (x, y, z, w).
pub(crate) fn mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}
