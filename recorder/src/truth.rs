//! The simulator's ground truth in a bench recording (`tunnel exec --record F
//! --record-truth`, which `tunnel fly --record` passes): the recorder thread, never the
//! frame, subscribes to the plant's `{prefix}/truth` and writes each sample
//!
//! - raw on `truth` (schema: [`TruthSample`]'s versioned type name), and
//! - for Foxglove on `foxglove/truth` as a `foxglove.PoseInFrame` of the airframe in
//!   `world`, and on `foxglove/tf` as the `world` → `stabilised` transform (the true
//!   position and yaw), so a 3D panel in `world` lays every sweep along the true path.
//!
//! ```
//! use tunnel_ipc::{TruthSample, Zeroed};
//! let mut t = TruthSample::zeroed();
//! t.stamp_ns = 2_500_000_000;
//! t.position_m = [1.0, 2.0, 3.0];
//! let pose: serde_json::Value =
//!     serde_json::from_str(&tunnel_recorder::truth::pose_in_frame(&t)).unwrap();
//! assert_eq!(pose["frame_id"], "world");
//! assert_eq!(pose["timestamp"]["sec"], 2);
//! assert_eq!(pose["pose"]["position"]["y"], 2.0);
//! ```

use crate::RecordError;
use crate::foxglove::{mul, quat_x, quat_y, quat_z, time, transform};
use iceoryx2::prelude::*;
use serde_json::json;
use tunnel_ipc::{Bus, TRUTH_TOPIC, TruthSample};

/// Topic of the raw truth samples.
pub const TRUTH_CHANNEL: &str = tunnel_ipc::TRUTH;
/// Topic of the true pose for Foxglove.
pub const TRUTH_POSE: &str = "foxglove/truth";

/// JSON Schema of `foxglove.PoseInFrame`.
pub(crate) const POSE_IN_FRAME_SCHEMA: &str = r#"{"title":"foxglove.PoseInFrame","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"frame_id":{"type":"string"},"pose":{"type":"object","properties":{"position":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"orientation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}}}}"#;

/// Most truth samples taken in one turn of the recorder thread.
const MAX_PER_TURN: usize = 64;

/// Where the truth comes from: the plant's bus.
#[derive(Debug, Clone)]
pub struct TruthSource {
    /// The run's service-name prefix.
    pub prefix: String,
    /// iceoryx2's root directory, when not the default.
    pub root: Option<std::path::PathBuf>,
}

/// The recorder thread's subscription to the truth.
pub struct TruthFeed {
    _bus: Bus<ipc::Service>,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, TruthSample, ()>,
}

impl TruthFeed {
    /// Subscribes to `{prefix}/truth` (on the recorder's own thread: the ports stay on
    /// the thread that made them).
    pub fn open(source: &TruthSource) -> Result<Self, RecordError> {
        let bus = Bus::open_at("tunnel-recorder", &source.prefix, source.root.as_deref())
            .map_err(|e| RecordError::Bus(e.to_string()))?;
        let subscriber = bus
            .subscriber(&TRUTH_TOPIC)
            .map_err(|e| RecordError::Bus(e.to_string()))?;
        Ok(Self {
            _bus: bus,
            subscriber,
        })
    }

    /// Hands each truth sample received since the last call to `take`, at most
    /// [`MAX_PER_TURN`]; how many.
    pub fn drain(
        &mut self,
        mut take: impl FnMut(&TruthSample) -> Result<(), RecordError>,
    ) -> Result<usize, RecordError> {
        let mut n = 0;
        while n < MAX_PER_TURN {
            let Some(sample) = self
                .subscriber
                .receive()
                .map_err(|e| RecordError::Bus(format!("{e:?}")))?
            else {
                break;
            };
            take(&sample)?;
            n += 1;
        }
        Ok(n)
    }

    /// Hands `take` everything the topic's queue holds (the end of a recording).
    pub fn drain_all(
        &mut self,
        mut take: impl FnMut(&TruthSample) -> Result<(), RecordError>,
    ) -> Result<(), RecordError> {
        for _ in 0..=TRUTH_TOPIC.buffer / MAX_PER_TURN {
            if self.drain(&mut take)? == 0 {
                break;
            }
        }
        Ok(())
    }
}

/// The airframe's true orientation (roll, pitch, yaw in `world`, ZYX) as (x, y, z, w).
fn attitude(t: &TruthSample) -> [f64; 4] {
    let [roll, pitch, yaw] = t.attitude_rad.map(f64::from);
    mul(quat_z(yaw), mul(quat_y(pitch), quat_x(roll)))
}

/// The `foxglove.PoseInFrame` of a truth sample.
pub fn pose_in_frame(t: &TruthSample) -> String {
    let [x, y, z] = t.position_m.map(f64::from);
    let [qx, qy, qz, qw] = attitude(t);
    json!({
        "timestamp": time(t.stamp_ns),
        "frame_id": "world",
        "pose": {
            "position": {"x": x, "y": y, "z": z},
            "orientation": {"x": qx, "y": qy, "z": qz, "w": qw},
        },
    })
    .to_string()
}

/// The `world` → `stabilised` transform of a truth sample: the true position and yaw.
pub fn world_transform(t: &TruthSample) -> String {
    transform(
        t.stamp_ns,
        "world",
        "stabilised",
        t.position_m.map(f64::from),
        quat_z(f64::from(t.attitude_rad[2])),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use tunnel_ipc::Zeroed;

    fn value(s: &str) -> serde_json::Value {
        serde_json::from_str(s).unwrap()
    }

    #[test]
    fn a_pure_yaw_is_a_rotation_about_z_in_both_messages() {
        let mut t = TruthSample::zeroed();
        t.attitude_rad = [0.0, 0.0, std::f32::consts::FRAC_PI_2];
        let pose = value(&pose_in_frame(&t));
        let q = &pose["pose"]["orientation"];
        let half = std::f64::consts::FRAC_1_SQRT_2;
        assert!((q["z"].as_f64().unwrap() - half).abs() < 1e-6, "{q}");
        assert!((q["w"].as_f64().unwrap() - half).abs() < 1e-6, "{q}");
        let tf = value(&world_transform(&t));
        assert_eq!(tf["child_frame_id"], "stabilised");
        assert!((tf["rotation"]["z"].as_f64().unwrap() - half).abs() < 1e-6);
    }

    #[test]
    fn roll_and_pitch_leave_the_world_transform_level() {
        let mut t = TruthSample::zeroed();
        t.attitude_rad = [0.3, -0.2, 0.0];
        t.position_m = [4.0, -1.0, 1.5];
        let tf = value(&world_transform(&t));
        assert_eq!(tf["rotation"]["x"], 0.0);
        assert_eq!(tf["rotation"]["y"], 0.0);
        assert_eq!(tf["translation"]["x"], 4.0);
        let pose = value(&pose_in_frame(&t));
        assert!(pose["pose"]["orientation"]["x"].as_f64().unwrap().abs() > 0.1);
    }
}
