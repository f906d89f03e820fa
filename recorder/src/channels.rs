//! The channels of a flight recording: one per input service with the exact
//! sample bytes (`scan/top`, `scan/bottom`, `imu`; schema name: the sample's
//! versioned type name, encoding [`SAMPLE_ENCODING`]), the executive's
//! outputs the same way (`command`, `telemetry`), and `step`: each step's
//! clocks and flags ([`tunnel_executive::tap::StepTap`]) as JSON.

use crate::RecordError;
use mcap::Writer;
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use tunnel_ipc::{
    COMMAND, CommandSample, IMU, ImuSample, LidarSample, SCAN_BOTTOM, SCAN_TOP, SampleBytes,
    TELEMETRY, TelemetrySample,
};

/// Message and schema encoding of the raw sample channels: the sample's
/// `#[repr(C)]` bytes, little-endian, exactly as in shared memory.
pub const SAMPLE_ENCODING: &str = "tunnel-sample";
/// Topic of each step's clocks and flags (JSON).
pub const STEP: &str = "step";
/// Schema name of the `step` channel.
pub const STEP_SCHEMA: &str = "tunnel.StepTap";
/// Topics of the LiDARs' sweeps, top then bottom (the services' leaves).
pub const SCANS: [&str; 2] = [SCAN_TOP, SCAN_BOTTOM];

/// Ids of the raw channels of one file.
#[derive(Debug, Clone, Copy)]
pub struct RawChannels {
    /// `scan/top`, `scan/bottom`.
    pub scans: [u16; 2],
    /// `imu`.
    pub imu: u16,
    /// `command`.
    pub command: u16,
    /// `telemetry`.
    pub telemetry: u16,
    /// `step`.
    pub step: u16,
}

impl RawChannels {
    /// Adds the raw channels and their schemas to `w`.
    pub fn add<W: Write + Seek>(w: &mut Writer<W>) -> Result<Self, RecordError> {
        Ok(Self {
            scans: [
                sample_channel::<LidarSample, W>(w, SCAN_TOP)?,
                sample_channel::<LidarSample, W>(w, SCAN_BOTTOM)?,
            ],
            imu: sample_channel::<ImuSample, W>(w, IMU)?,
            command: sample_channel::<CommandSample, W>(w, COMMAND)?,
            telemetry: sample_channel::<TelemetrySample, W>(w, TELEMETRY)?,
            step: json_channel(w, STEP, STEP_SCHEMA, r#"{"type":"object"}"#)?,
        })
    }
}

/// A channel of `T`'s raw bytes on `topic`, its schema named by `T`'s
/// versioned type name.
pub(crate) fn sample_channel<T: SampleBytes, W: Write + Seek>(
    w: &mut Writer<W>,
    topic: &str,
) -> Result<u16, RecordError> {
    let about = format!(
        "{}: #[repr(C)], little-endian, {} bytes, no padding (tunnel-ipc)",
        T::schema_name(),
        core::mem::size_of::<T>()
    );
    let schema = w.add_schema(T::schema_name(), SAMPLE_ENCODING, about.as_bytes())?;
    Ok(w.add_channel(schema, topic, SAMPLE_ENCODING, &BTreeMap::new())?)
}

/// A JSON channel on `topic` whose schema `name` is the JSON Schema `schema`.
pub fn json_channel<W: Write + Seek>(
    w: &mut Writer<W>,
    topic: &str,
    name: &str,
    schema: &str,
) -> Result<u16, RecordError> {
    let id = w.add_schema(name, "jsonschema", schema.as_bytes())?;
    Ok(w.add_channel(id, topic, "json", &BTreeMap::new())?)
}
