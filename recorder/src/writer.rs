//! `FlightWriter`: the tap's records into an MCAP file. A step's records are
//! buffered until its [`StepTap`] arrives, then written with one log time
//! (when the executive took the step's inputs, CLOCK_MONOTONIC shifted to
//! Unix time: [`crate::RunInfo::realtime_offset_ns`]) and each sample's own
//! stamp as its publish time. Chunks are zstd-compressed; one is closed and
//! flushed to the file at least every [`FLUSH_INTERVAL_NS`] of the
//! recording host's time and every [`FLUSH_STEPS`] steps (as much flight
//! time at 60 Hz, which a lock-step bench flies many times faster than the
//! host's clock), so a process killed mid-flight leaves a file readable up to
//! its last closed chunk. Each chunk is built in memory and written whole,
//! its length first (the library's non-seeking mode), so a killed writer
//! leaves no chunk with a placeholder length: the file ends after its last
//! closed chunk, or inside the one being written, as any streaming MCAP reader
//! expects.

use crate::channels::RawChannels;
use crate::foxglove::FoxgloveChannels;
use crate::info::{CONFIG_ATTACHMENT, MANIFEST_ATTACHMENT, METADATA};
use crate::truth::{
    POSE_IN_FRAME_SCHEMA, TRUTH_CHANNEL, TRUTH_POSE, pose_in_frame, world_transform,
};
use crate::{RecordError, RunInfo};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions, Writer};
use std::borrow::Cow;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use tunnel_executive::tap::{StepTap, TapRecord};
use tunnel_ipc::{SampleBytes, TruthSample};

/// Longest time between two closed chunks, ns: what a crash may lose.
pub const FLUSH_INTERVAL_NS: u64 = 500_000_000;

/// Longest run of steps between two closed chunks: [`FLUSH_INTERVAL_NS`] of
/// frames at 60 Hz, what a crash may lose of a flight flown faster than real
/// time.
pub const FLUSH_STEPS: u64 = 30;

/// Chunks close at this size before the interval (uncompressed bytes).
const CHUNK_SIZE: u64 = 4 << 20;

/// What a finished recording holds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct WriteCounts {
    /// Steps written.
    pub steps: u64,
    /// Messages written, every channel.
    pub messages: u64,
    /// Chunks closed by the flush interval.
    pub flushes: u64,
}

/// An MCAP flight recording being written.
pub struct FlightWriter {
    w: Writer<BufWriter<File>>,
    raw: RawChannels,
    foxglove: FoxgloveChannels,
    /// `truth` and `foxglove/truth`, once [`FlightWriter::with_truth`] added them.
    truth: Option<[u16; 2]>,
    offset_ns: u64,
    pending: Vec<TapRecord>,
    sequence: u32,
    last_log_ns: u64,
    last_flush_ns: u64,
    /// Steps written when the last chunk was closed.
    steps_at_flush: u64,
    counts: WriteCounts,
}

impl FlightWriter {
    /// Creates `path` with the channels, the metadata and the attachments of `info`.
    pub fn create(path: &Path, info: &RunInfo) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|error| RecordError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        let mut w = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .chunk_size(Some(CHUNK_SIZE))
            .disable_seeking(true)
            .profile("")
            .library(format!("tunnel {}", info.version))
            .create(BufWriter::new(file))?;
        let log_time = info.realtime_offset_ns + tunnel_timing::now_ns();
        w.write_metadata(&Metadata {
            name: METADATA.to_string(),
            metadata: info.metadata(),
        })?;
        let attach = |name: &str, media: &str, text: &str| Attachment {
            log_time,
            create_time: log_time,
            name: name.to_string(),
            media_type: media.to_string(),
            data: Cow::Owned(text.as_bytes().to_vec()),
        };
        w.attach(&attach(
            CONFIG_ATTACHMENT,
            "application/toml",
            &info.config_toml,
        ))?;
        if !info.weights_manifest.is_empty() {
            w.attach(&attach(
                MANIFEST_ATTACHMENT,
                "application/json",
                &info.weights_manifest,
            ))?;
        }
        let raw = RawChannels::add(&mut w)?;
        let foxglove = FoxgloveChannels::add(&mut w)?;
        w.flush()?;
        Ok(Self {
            w,
            raw,
            foxglove,
            truth: None,
            offset_ns: info.realtime_offset_ns,
            pending: Vec::with_capacity(tunnel_executive::tap::MAX_RECORDS_PER_STEP),
            sequence: 0,
            last_log_ns: 0,
            last_flush_ns: tunnel_timing::now_ns(),
            steps_at_flush: 0,
            counts: WriteCounts::default(),
        })
    }

    /// Adds the channels of the simulator's ground truth ([`crate::truth`]).
    pub fn with_truth(mut self) -> Result<Self, RecordError> {
        let raw = crate::channels::sample_channel::<TruthSample, _>(&mut self.w, TRUTH_CHANNEL)?;
        let pose = crate::channels::json_channel(
            &mut self.w,
            TRUTH_POSE,
            "foxglove.PoseInFrame",
            POSE_IN_FRAME_SCHEMA,
        )?;
        self.truth = Some([raw, pose]);
        Ok(self)
    }

    /// Writes a truth sample received at host time `now_ns` (CLOCK_MONOTONIC); nothing
    /// unless [`FlightWriter::with_truth`] added its channels.
    pub fn truth(&mut self, t: &TruthSample, now_ns: u64) -> Result<(), RecordError> {
        let Some([raw, pose]) = self.truth else {
            return Ok(());
        };
        let log_time = self.offset_ns + now_ns;
        self.put_at(raw, log_time, t.stamp_ns, t.as_bytes())?;
        self.put_at(pose, log_time, t.stamp_ns, pose_in_frame(t).as_bytes())?;
        let tf = self.foxglove.tf;
        self.put_at(tf, log_time, t.stamp_ns, world_transform(t).as_bytes())
    }

    /// Takes one record of the tap; a step is written when its `Step` came.
    pub fn record(&mut self, record: TapRecord) -> Result<(), RecordError> {
        match record {
            TapRecord::Step(step) => {
                self.pending.push(record);
                let records = core::mem::take(&mut self.pending);
                let out = self.write_step(&step, &records);
                self.pending = records;
                self.pending.clear();
                out
            }
            TapRecord::Command(_) | TapRecord::Telemetry(_) => self.write_output(&record),
            r => {
                self.pending.push(r);
                Ok(())
            }
        }
    }

    /// Closes the current chunk if the flush interval has passed at host
    /// time `now_ns` (CLOCK_MONOTONIC) or [`FLUSH_STEPS`] steps were written
    /// since the last one.
    pub fn tick(&mut self, now_ns: u64) -> Result<(), RecordError> {
        let steps = self.counts.steps - self.steps_at_flush;
        if now_ns.saturating_sub(self.last_flush_ns) >= FLUSH_INTERVAL_NS || steps >= FLUSH_STEPS {
            self.w.flush()?;
            self.last_flush_ns = now_ns;
            self.steps_at_flush = self.counts.steps;
            self.counts.flushes += 1;
        }
        Ok(())
    }

    /// What has been handed to the writer so far.
    pub fn counts(&self) -> WriteCounts {
        self.counts
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> Result<WriteCounts, RecordError> {
        self.w.finish()?;
        Ok(self.counts)
    }

    /// The step's inputs, in the order they were taken, and the step.
    fn write_step(&mut self, step: &StepTap, records: &[TapRecord]) -> Result<(), RecordError> {
        self.last_log_ns = self.offset_ns + step.received_ns;
        for r in records {
            match r {
                TapRecord::Sweep(mount, s) => {
                    self.put(self.raw.scans[mount.index()], s.scan.stamp_ns, s.as_bytes())?;
                    for (channel, json) in self.foxglove.of_sweep(*mount, s) {
                        self.put(channel, s.scan.stamp_ns, json.as_bytes())?;
                    }
                }
                TapRecord::Imu(s) => self.put(self.raw.imu, s.stamp_ns, s.as_bytes())?,
                TapRecord::Step(s) => {
                    let json = serde_json::to_vec(s)?;
                    self.put(self.raw.step, s.now_ns, &json)?;
                }
                TapRecord::Command(_) | TapRecord::Telemetry(_) => {}
            }
        }
        self.counts.steps += 1;
        Ok(())
    }

    /// A command or telemetry sample (after its step).
    fn write_output(&mut self, record: &TapRecord) -> Result<(), RecordError> {
        match record {
            TapRecord::Command(c) => self.put(self.raw.command, c.stamp_ns, c.as_bytes()),
            TapRecord::Telemetry(t) => {
                self.put(self.raw.telemetry, t.stamp_ns, t.as_bytes())?;
                for (channel, json) in self.foxglove.of_telemetry(t) {
                    self.put(channel, t.stamp_ns, json.as_bytes())?;
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    fn put(&mut self, channel_id: u16, publish_time: u64, data: &[u8]) -> Result<(), RecordError> {
        self.put_at(channel_id, self.last_log_ns, publish_time, data)
    }

    fn put_at(
        &mut self,
        channel_id: u16,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time,
            publish_time,
        };
        self.w.write_to_known_channel(&header, data)?;
        self.counts.messages += 1;
        Ok(())
    }
}
