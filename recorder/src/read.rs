//! `Recording`: a flight recording read back, step by step, from the raw
//! channels, every chunk and attachment checked against its CRC on the way
//! ([`crate::scan`]). A file whose writer was killed (no summary, the last
//! chunk cut) is read up to its last whole record and says where it ends
//! ([`End::CutShort`]); a step cut short at the end is left out. A damaged
//! record is listed ([`Damage`]) and the steps after the first lost one are
//! kept apart ([`Recording::continuous_steps`]); when the file has its summary,
//! the steps and frames it lists are given ([`Listed`]) so a reader can tell
//! what is missing.

use crate::channels::{SAMPLE_ENCODING, SCANS, STEP};
use crate::info::{CONFIG_ATTACHMENT, METADATA};
use crate::scan::{Damage, End, Item, scan};
use crate::{RecordError, RunInfo};
use mcap::records::Record;
use std::collections::BTreeMap;
use std::path::Path;
use tunnel_executive::tap::{StepKind, StepTap, TapRecord};
use tunnel_ipc::{
    COMMAND, CommandSample, IMU, ImuSample, LidarSample, Mount, SampleBytes, TELEMETRY, TRUTH,
    TelemetrySample, TruthSample,
};
/// One recorded step: what the executive took and what it wrote.
#[derive(Debug, Clone)]
pub struct Step {
    /// The sweeps taken from each LiDAR's subscriber, in order.
    pub sweeps: Vec<(Mount, LidarSample)>,
    /// The IMU samples the frame used.
    pub imu: Vec<ImuSample>,
    /// Clocks and flags.
    pub tap: StepTap,
    /// The command written.
    pub command: Option<CommandSample>,
    /// The telemetry written (frames only).
    pub telemetry: Option<TelemetrySample>,
}

impl Step {
    /// The step as the tap's records, in the order the executive pushed
    /// them (to write it again: [`crate::FlightWriter::record`]).
    pub fn records(&self) -> Vec<TapRecord> {
        let mut out: Vec<TapRecord> = self
            .sweeps
            .iter()
            .map(|(m, s)| TapRecord::Sweep(*m, *s))
            .collect();
        out.extend(self.imu.iter().map(|s| TapRecord::Imu(*s)));
        out.push(TapRecord::Step(self.tap));
        out.extend(self.command.map(TapRecord::Command));
        out.extend(self.telemetry.map(TapRecord::Telemetry));
        out
    }

    /// Every record of the step arrived.
    fn is_whole(&self) -> bool {
        self.command.is_some() && (self.tap.kind != StepKind::Frame || self.telemetry.is_some())
    }
}

/// What a complete file's summary lists: what a reader should find.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Listed {
    /// Steps (messages on `step`).
    pub steps: u64,
    /// Frames (messages on `telemetry`).
    pub frames: u64,
    /// Chunks.
    pub chunks: u64,
}

/// A flight recording read back.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The run it records.
    pub info: RunInfo,
    /// Its steps, in order.
    pub steps: Vec<Step>,
    /// Steps before the first damaged record: the run of steps that follow
    /// one another (all of them when nothing is damaged).
    pub continuous_steps: usize,
    /// Messages per topic, every channel.
    pub messages: BTreeMap<String, u64>,
    /// The simulator's ground truth, in order (a bench recording; empty otherwise).
    pub truth: Vec<TruthSample>,
    /// The file ended before its summary (a killed writer): see `end`.
    pub truncated: bool,
    /// How the file ends.
    pub end: End,
    /// Records that fail their checks.
    pub damage: Vec<Damage>,
    /// What the summary lists (`None`: no summary).
    pub listed: Option<Listed>,
}

/// Reading state: channels, the step being assembled.
#[derive(Default)]
struct Reader {
    schemas: BTreeMap<u16, String>,
    topics: BTreeMap<u16, String>,
    info: Option<RunInfo>,
    /// Other metadata records' names (what a non-flight file holds).
    other_metadata: Vec<String>,
    config_attachment: Option<String>,
    steps: Vec<Step>,
    continuous: Option<usize>,
    /// After a gap, until the next step: outputs of a step whose start was lost.
    orphaned: bool,
    sweeps: Vec<(Mount, LidarSample)>,
    imu: Vec<ImuSample>,
    truth: Vec<TruthSample>,
    messages: BTreeMap<String, u64>,
    /// The first record that could not be read: the rest are passed over
    /// (the walk still checks them) and it is reported once the walk ends,
    /// after any damage the walk found.
    failed: Option<RecordError>,
}

impl Recording {
    /// Reads the recording at `path`.
    pub fn read(path: &Path) -> Result<Self, RecordError> {
        let bytes = std::fs::read(path).map_err(|error| RecordError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        Self::from_bytes(&bytes)
    }

    /// Reads a recording from its bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, RecordError> {
        crate::identify::check_magic(bytes)?;
        let mut r = Reader::default();
        let scanned = scan(bytes, |item| {
            if r.failed.is_none() {
                r.failed = r.item(item).err();
            }
            Ok::<_, RecordError>(())
        })?;
        if let Some(e) = r.failed.take() {
            return Err(corrupt_first(&scanned.damage, e));
        }
        if r.steps.last().is_some_and(|s| !s.is_whole()) {
            r.steps.pop();
        }
        let Some(info) = r.info.take() else {
            return Err(crate::identify::not_a_flight(
                &r.other_metadata,
                &r.topics,
                &scanned,
            ));
        };
        if let Some(text) = &r.config_attachment
            && *text != info.config_toml
        {
            return Err(RecordError::Corrupt(format!(
                "the {METADATA} metadata's configuration differs from the {CONFIG_ATTACHMENT} attachment, whose CRC holds: the metadata record (which has no CRC of its own) was altered"
            )));
        }
        let listed = scanned.summary.as_ref().map(listed);
        Ok(Self {
            info,
            continuous_steps: r.continuous.unwrap_or(r.steps.len()).min(r.steps.len()),
            steps: r.steps,
            messages: r.messages,
            truth: r.truth,
            truncated: matches!(scanned.end, End::CutShort { .. }),
            end: scanned.end,
            damage: scanned.damage,
            listed,
        })
    }

    /// Frames recorded among the continuous steps.
    pub fn continuous_frames(&self) -> usize {
        frames(&self.steps[..self.continuous_steps])
    }

    /// Frames (not holds or the stop) recorded.
    pub fn frames(&self) -> usize {
        frames(&self.steps)
    }
}

/// `e`, or, when the walk found damage, the damage first (a record that
/// does not read may be why, e.g. a metadata key altered).
fn corrupt_first(damage: &[Damage], e: RecordError) -> RecordError {
    if damage.is_empty() {
        return e;
    }
    let list: Vec<String> = damage.iter().map(ToString::to_string).collect();
    RecordError::Corrupt(format!("{}; then: {e}", list.join("; ")))
}

/// Frames among `steps`.
fn frames(steps: &[Step]) -> usize {
    steps
        .iter()
        .filter(|s| s.tap.kind == StepKind::Frame)
        .count()
}

/// The steps, frames and chunks a summary lists.
fn listed(s: &mcap::Summary) -> Listed {
    let count = |topic: &str| {
        let stats = s.stats.as_ref();
        s.channels
            .values()
            .filter(|c| c.topic == topic)
            .filter_map(|c| stats?.channel_message_counts.get(&c.id))
            .sum()
    };
    Listed {
        steps: count(STEP),
        frames: count(TELEMETRY),
        chunks: s.chunk_indexes.len() as u64,
    }
}

impl Reader {
    fn item(&mut self, item: Item<'_>) -> Result<(), RecordError> {
        match item {
            Item::Record(rec) => self.take(rec),
            Item::Gap => {
                if self.steps.last().is_some_and(|s| !s.is_whole()) {
                    self.steps.pop();
                }
                self.continuous.get_or_insert(self.steps.len());
                self.orphaned = true;
                self.sweeps.clear();
                self.imu.clear();
                Ok(())
            }
        }
    }

    fn take(&mut self, rec: Record<'_>) -> Result<(), RecordError> {
        match rec {
            Record::Schema { header, .. } => {
                self.schemas.insert(header.id, header.name);
            }
            Record::Channel(c) => {
                if c.message_encoding == SAMPLE_ENCODING {
                    self.check_schema(c.schema_id, &c.topic)?;
                }
                self.topics.insert(c.id, c.topic);
            }
            Record::Metadata(m) if m.name == METADATA => {
                self.info = Some(RunInfo::from_metadata(&m.metadata)?);
            }
            Record::Metadata(m) => self.other_metadata.push(m.name),
            Record::Attachment { header, data, .. } if header.name == CONFIG_ATTACHMENT => {
                self.config_attachment = Some(String::from_utf8_lossy(&data).into_owned());
            }
            Record::Message { header, data } => {
                let topic = self
                    .topics
                    .get(&header.channel_id)
                    .cloned()
                    .unwrap_or_default();
                *self.messages.entry(topic.clone()).or_default() += 1;
                self.message(&topic, &data)?;
            }
            _ => {}
        }
        Ok(())
    }

    /// A raw channel's schema must be the type this build reads.
    fn check_schema(&self, schema_id: u16, topic: &str) -> Result<(), RecordError> {
        let want = match topic {
            IMU => ImuSample::schema_name(),
            COMMAND => CommandSample::schema_name(),
            TELEMETRY => TelemetrySample::schema_name(),
            TRUTH => TruthSample::schema_name(),
            t if SCANS.contains(&t) => LidarSample::schema_name(),
            _ => return Ok(()),
        };
        let found = self.schemas.get(&schema_id).map_or("", String::as_str);
        if found != want {
            return Err(RecordError::Format(format!(
                "channel {topic} holds {found:?}, this build reads {want}"
            )));
        }
        Ok(())
    }

    fn message(&mut self, topic: &str, data: &[u8]) -> Result<(), RecordError> {
        match topic {
            STEP => {
                let tap: StepTap = serde_json::from_slice(data)?;
                self.orphaned = false;
                self.steps.push(Step {
                    sweeps: core::mem::take(&mut self.sweeps),
                    imu: core::mem::take(&mut self.imu),
                    tap,
                    command: None,
                    telemetry: None,
                });
            }
            IMU => self.imu.push(sample(topic, data)?),
            TRUTH => self.truth.push(sample(topic, data)?),
            COMMAND => {
                let c = sample(topic, data)?;
                if let Some(s) = self.steps.last_mut().filter(|_| !self.orphaned) {
                    s.command = Some(c);
                }
            }
            TELEMETRY => {
                let t = sample(topic, data)?;
                if let Some(s) = self.steps.last_mut().filter(|_| !self.orphaned) {
                    s.telemetry = Some(t);
                }
            }
            t => {
                if let Some(k) = SCANS.iter().position(|s| *s == t) {
                    self.sweeps.push((Mount::BOTH[k], sample(topic, data)?));
                }
            }
        }
        Ok(())
    }
}

/// The sample in a message of `topic`.
fn sample<T: SampleBytes>(topic: &str, data: &[u8]) -> Result<T, RecordError> {
    T::from_bytes(data).ok_or_else(|| {
        RecordError::Format(format!(
            "a {topic} message of {} bytes, {} expected",
            data.len(),
            core::mem::size_of::<T>()
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FlightWriter;
    use crate::writer::{FLUSH_INTERVAL_NS, FLUSH_STEPS};
    use tunnel_executive::Config;
    use tunnel_executive::config::Estimator;
    use tunnel_ipc::Zeroed;

    /// `n` frames of one sweep per LiDAR and two IMU samples each.
    fn steps(n: u64) -> Vec<Step> {
        (1..=n)
            .map(|k| {
                let mut s = LidarSample::zeroed();
                (s.seq, s.scan.stamp_ns) = (k, k * 1_000);
                let mut imu = ImuSample::zeroed();
                imu.seq = k;
                let mut t = TelemetrySample::zeroed();
                (t.seq, t.psi_d_rad) = (k, k as f32 * 0.01);
                Step {
                    sweeps: vec![(Mount::Top, s), (Mount::Bottom, s)],
                    imu: vec![imu, imu],
                    tap: StepTap {
                        kind: StepKind::Frame,
                        received_ns: k,
                        ..StepTap::hold(StepKind::Frame, k * 1_000)
                    },
                    command: Some(CommandSample::hover(k, k * 1_000, [k, k], k)),
                    telemetry: Some(t),
                }
            })
            .collect()
    }

    /// Writes `steps`, closing a chunk after each: the file's bytes and its
    /// length after each step's chunk.
    fn write(path: &Path, steps: &[Step]) -> (Vec<u8>, Vec<usize>) {
        let mut config = Config::default();
        config.set_estimator(Estimator::Geometric);
        let info = RunInfo::of(&config, "test").unwrap();
        let mut w = FlightWriter::create(path, &info).unwrap();
        let mut ends = Vec::new();
        for (k, s) in steps.iter().enumerate() {
            for r in s.records() {
                w.record(r).unwrap();
            }
            w.tick(tunnel_timing::now_ns() + (k as u64 + 1) * FLUSH_INTERVAL_NS)
                .unwrap();
            ends.push(std::fs::metadata(path).unwrap().len() as usize);
        }
        w.finish().unwrap();
        (std::fs::read(path).unwrap(), ends)
    }

    #[test]
    fn steps_read_back_as_written_and_a_cut_file_up_to_its_last_whole_chunk() {
        let path = std::env::temp_dir().join(format!("rec-read-{}.mcap", std::process::id()));
        let written = steps(5);
        let (bytes, ends) = write(&path, &written);
        let rec = Recording::from_bytes(&bytes).unwrap();
        assert!(!rec.truncated);
        assert_eq!(rec.frames(), 5);
        for (a, b) in rec.steps.iter().zip(&written) {
            assert_eq!(a.tap, b.tap);
            assert_eq!(a.sweeps.len(), 2);
            assert_eq!(a.sweeps[1].1.as_bytes(), b.sweeps[1].1.as_bytes());
            assert_eq!(a.imu.len(), 2);
            assert_eq!(a.command, b.command);
            assert_eq!(a.telemetry, b.telemetry);
        }
        assert_eq!(rec.messages["scan/top"], 5);
        assert_eq!(rec.info.version, "test");
        // Cut inside the fourth step's chunk (a killed writer): the first
        // three remain.
        let cut = Recording::from_bytes(&bytes[..ends[2] + 20]).unwrap();
        assert!(cut.truncated);
        assert_eq!(cut.frames(), 3);
        assert_eq!(cut.steps[2].tap, written[2].tap);
        // Not a recording: refused.
        assert!(Recording::from_bytes(b"not an mcap file").is_err());
        std::fs::remove_file(&path).ok();
    }

    /// A flight flown faster than the host's clock (lock-step) still closes
    /// a chunk every [`FLUSH_STEPS`] steps: a writer killed after 2.5 of
    /// them, within one flush interval of host time, leaves the first two
    /// chunks' steps readable.
    #[test]
    fn a_chunk_closes_every_flush_steps_however_little_host_time_passed() {
        let path = std::env::temp_dir().join(format!("rec-steps-{}.mcap", std::process::id()));
        let mut config = Config::default();
        config.set_estimator(Estimator::Geometric);
        let info = RunInfo::of(&config, "test").unwrap();
        let mut w = FlightWriter::create(&path, &info).unwrap();
        let n = FLUSH_STEPS * 5 / 2;
        let t0 = tunnel_timing::now_ns();
        for s in steps(n) {
            for r in s.records() {
                w.record(r).unwrap();
            }
            w.tick(t0).unwrap();
        }
        let bytes = std::fs::read(&path).unwrap();
        let cut = Recording::from_bytes(&bytes).unwrap();
        assert!(cut.truncated, "the writer has not finished");
        assert_eq!(cut.frames() as u64, 2 * FLUSH_STEPS);
        assert_eq!(w.finish().unwrap().flushes, 2);
        std::fs::remove_file(&path).ok();
    }
}
