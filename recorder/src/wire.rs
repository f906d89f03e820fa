//! `WireRecorder`: a driver process's raw wire bytes into an MCAP file (`tunnel lidar
//! --record F.mcap`, `tunnel bridge --record F.mcap`; `tunnel fly --record F` makes one
//! beside F for each driver and the bridge). The driver hands every read and write to a
//! [`tunnel_ipc::wire_tap`]; this thread, at the process's ordinary scheduling, drains it
//! into two schemaless channels, `wire/rx` (bytes read from the device) and `wire/tx`
//! (bytes written to it), whose message encoding names the protocol (`scip2.0`,
//! `mavlink2`). Each message is one read or one write as the socket returned it; log
//! and publish time are when it happened (CLOCK_MONOTONIC shifted to Unix time). The
//! `wire` metadata names the process, the device's address and the protocol. Chunks
//! close at least every [`crate::writer::FLUSH_INTERVAL_NS`], so a killed driver leaves
//! a readable file.
//!
//! ```
//! use tunnel_ipc::wire_tap::{Direction, wire_tap};
//! use tunnel_recorder::wire::{WireInfo, WireRecorder, read_wire};
//! let path = std::env::temp_dir().join(format!("wire-doc-{}.mcap", std::process::id()));
//! let (mut tap, reader) = wire_tap(1 << 16);
//! let info = WireInfo::new("doc", "127.0.0.1:10940", "scip2.0");
//! let recorder = WireRecorder::start(reader, &path, &info).unwrap();
//! tap.record(Direction::Tx, 10, b"VV\n");
//! tap.record(Direction::Rx, 20, b"VV\n00P\n\n");
//! drop(tap);
//! assert_eq!(recorder.finish().unwrap().messages, 2);
//! let wire = read_wire(&path).unwrap();
//! assert_eq!(wire.info.protocol, "scip2.0");
//! assert_eq!(wire.tx, vec![b"VV\n".to_vec()]);
//! assert_eq!(wire.rx, vec![b"VV\n00P\n\n".to_vec()]);
//! # std::fs::remove_file(&path).ok();
//! ```

use crate::RecordError;
use crate::writer::FLUSH_INTERVAL_NS;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use tunnel_ipc::wire_tap::{Direction, WireTapReader};

/// Name of the metadata record.
pub const WIRE_METADATA: &str = "wire";
/// Topics of the bytes read and written.
pub const WIRE_TOPICS: [&str; 2] = ["wire/rx", "wire/tx"];
/// Bytes a wire tap holds by default: two seconds of a UST-10LX stream (≈ 3.4 kB a
/// sweep at 40 Hz), or of a MAVLink link at 921 600 baud.
pub const WIRE_TAP_BYTES: usize = 1 << 18;

/// What a wire recording is of.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WireInfo {
    /// The recording process (e.g. `tunnel lidar top`).
    pub process: String,
    /// The device's address or port.
    pub peer: String,
    /// The protocol on the wire, the channels' message encoding.
    pub protocol: String,
    /// `tunnel` version.
    pub version: String,
}

impl WireInfo {
    /// A recording of `process` talking `protocol` to `peer`, by this build.
    pub fn new(process: &str, peer: &str, protocol: &str) -> Self {
        Self {
            process: process.into(),
            peer: peer.into(),
            protocol: protocol.into(),
            version: env!("CARGO_PKG_VERSION").into(),
        }
    }

    fn metadata(&self, offset_ns: u64) -> BTreeMap<String, String> {
        BTreeMap::from([
            ("process".into(), self.process.clone()),
            ("peer".into(), self.peer.clone()),
            ("protocol".into(), self.protocol.clone()),
            ("version".into(), self.version.clone()),
            ("realtime_offset_ns".into(), offset_ns.to_string()),
        ])
    }
}

/// What a finished wire recording holds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WireCounts {
    /// Reads and writes written.
    pub messages: u64,
    /// Their bytes.
    pub bytes: u64,
}

/// A running wire recorder thread.
#[derive(Debug)]
pub struct WireRecorder {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<Result<WireCounts, RecordError>>,
}

impl WireRecorder {
    /// Creates `path` for `info` and starts draining `reader` into it.
    pub fn start(reader: WireTapReader, path: &Path, info: &WireInfo) -> Result<Self, RecordError> {
        let io = |error| RecordError::Io {
            path: path.to_path_buf(),
            error,
        };
        let file = File::create(path).map_err(io)?;
        let offset_ns = crate::info::realtime_offset_ns();
        let mut w = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            // Chunks built in memory and written whole (as the flight recorder's).
            .disable_seeking(true)
            .profile("")
            .library(format!("tunnel {}", info.version))
            .create(BufWriter::new(file))?;
        w.write_metadata(&Metadata {
            name: WIRE_METADATA.into(),
            metadata: info.metadata(offset_ns),
        })?;
        let mut channels = [0u16; 2];
        for (c, topic) in channels.iter_mut().zip(WIRE_TOPICS) {
            *c = w.add_channel(0, topic, &info.protocol, &BTreeMap::new())?;
        }
        w.flush()?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let sink = WireSink {
            w,
            channels,
            offset_ns,
            sequence: 0,
            counts: WireCounts::default(),
        };
        let handle = std::thread::Builder::new()
            .name("wire-recorder".into())
            .spawn(move || drain(reader, sink, &flag))
            .map_err(io)?;
        Ok(Self { stop, handle })
    }

    /// Takes what is left, writes the summary and closes the file.
    pub fn finish(self) -> Result<WireCounts, RecordError> {
        self.stop.store(true, Ordering::Release);
        self.handle.join().map_err(|_| RecordError::Panicked)?
    }
}

struct WireSink {
    w: Writer<BufWriter<File>>,
    channels: [u16; 2],
    offset_ns: u64,
    sequence: u32,
    counts: WireCounts,
}

impl WireSink {
    fn put(&mut self, direction: Direction, host_ns: u64, data: &[u8]) -> Result<(), RecordError> {
        self.sequence = self.sequence.wrapping_add(1);
        let time = self.offset_ns + host_ns;
        let channel_id = match direction {
            Direction::Rx => self.channels[0],
            Direction::Tx => self.channels[1],
        };
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: time,
            publish_time: time,
        };
        self.w.write_to_known_channel(&header, data)?;
        self.counts.messages += 1;
        self.counts.bytes += data.len() as u64;
        Ok(())
    }
}

/// The thread: records in, a chunk closed every flush interval; ends once asked (or
/// the driver's end is gone) and the ring is empty.
fn drain(
    mut reader: WireTapReader,
    mut sink: WireSink,
    stop: &AtomicBool,
) -> Result<WireCounts, RecordError> {
    let mut bytes = Vec::with_capacity(WIRE_TAP_BYTES);
    let mut last_flush_ns = tunnel_timing::now_ns();
    loop {
        let mut taken = 0;
        while taken < 256
            && let Some(r) = reader.pop(&mut bytes)
        {
            sink.put(r.direction, r.host_ns, &bytes)?;
            taken += 1;
        }
        let now_ns = tunnel_timing::now_ns();
        if now_ns.saturating_sub(last_flush_ns) >= FLUSH_INTERVAL_NS {
            sink.w.flush()?;
            last_flush_ns = now_ns;
        }
        if taken == 0 {
            if stop.load(Ordering::Acquire) || reader.is_finished() {
                while let Some(r) = reader.pop(&mut bytes) {
                    sink.put(r.direction, r.host_ns, &bytes)?;
                }
                sink.w.finish()?;
                return Ok(sink.counts);
            }
            std::thread::sleep(crate::thread::IDLE_SLEEP);
        }
    }
}

/// A wire recording read back: what it is of and its messages per direction, in order.
#[derive(Debug, Clone)]
pub struct WireRecording {
    /// The `wire` metadata.
    pub info: WireInfo,
    /// Each read, in order.
    pub rx: Vec<Vec<u8>>,
    /// Each write, in order.
    pub tx: Vec<Vec<u8>>,
}

/// Reads the wire recording at `path` (a truncated one up to its last whole chunk).
pub fn read_wire(path: &Path) -> Result<WireRecording, RecordError> {
    let bytes = std::fs::read(path).map_err(|error| RecordError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let mut info = None;
    let mut topics = BTreeMap::new();
    let (mut rx, mut tx) = (Vec::new(), Vec::new());
    let records = mcap::read::ChunkFlattener::new_with_options(
        &bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )?;
    for record in records {
        let Ok(record) = record else { break };
        match record {
            mcap::records::Record::Metadata(m) if m.name == WIRE_METADATA => {
                let get = |k: &str| m.metadata.get(k).cloned().unwrap_or_default();
                info = Some(WireInfo {
                    process: get("process"),
                    peer: get("peer"),
                    protocol: get("protocol"),
                    version: get("version"),
                });
            }
            mcap::records::Record::Channel(c) => {
                topics.insert(c.id, c.topic);
            }
            mcap::records::Record::Message { header, data } => {
                match topics.get(&header.channel_id).map(String::as_str) {
                    Some("wire/rx") => rx.push(data.into_owned()),
                    Some("wire/tx") => tx.push(data.into_owned()),
                    _ => {}
                }
            }
            _ => {}
        }
    }
    let info = info.ok_or_else(|| {
        RecordError::Format(format!("no {WIRE_METADATA} metadata: not a wire recording"))
    })?;
    Ok(WireRecording { info, rx, tx })
}
