//! A recording read back is checked, not trusted: a byte flipped in a chunk,
//! an attachment or the metadata is corruption (never a cut file and never a
//! replay difference), the chunks after a bad one are still read and counted
//! against the summary, a killed writer's file ends after a whole chunk, and a
//! file that is no flight recording says what it is.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tunnel_executive::config::Estimator;
use tunnel_executive::tap::{StepKind, StepTap, TapRecord};
use tunnel_executive::{Config, Frame};
use tunnel_ipc::{CommandSample, ImuSample, LidarSample, Mount, TelemetrySample, Zeroed};
use tunnel_recorder::scan::{Damage, End};
use tunnel_recorder::writer::FLUSH_INTERVAL_NS;
use tunnel_recorder::{FlightWriter, RecordError, Recording, RunInfo};

/// A temp file of this test's own.
fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("rec-integrity-{}-{name}", std::process::id()))
}

fn config() -> Config {
    let mut config = Config::default();
    config.set_estimator(Estimator::Geometric);
    config
}

/// The records of frame `k`: a sweep per LiDAR, an IMU sample, the step, a
/// hover command and telemetry.
fn frame_records(k: u64) -> Vec<TapRecord> {
    let mut s = LidarSample::zeroed();
    (s.seq, s.scan.stamp_ns) = (k, k * 1_000);
    let mut imu = ImuSample::zeroed();
    imu.seq = k;
    let mut t = TelemetrySample::zeroed();
    t.seq = k;
    vec![
        TapRecord::Sweep(Mount::Top, s),
        TapRecord::Sweep(Mount::Bottom, s),
        TapRecord::Imu(imu),
        TapRecord::Step(StepTap {
            received_ns: k,
            ..StepTap::hold(StepKind::Frame, k * 1_000)
        }),
        TapRecord::Command(CommandSample::hover(k, k * 1_000, [k, k], k)),
        TapRecord::Telemetry(t),
    ]
}

/// Writes `n` frames at `path`, a chunk closed after each; the file's length
/// after each frame's chunk. Finished (with its summary) if `finish`.
fn write(path: &Path, n: u64, finish: bool) -> (Option<FlightWriter>, Vec<usize>) {
    let info = RunInfo::of(&config(), "test").unwrap();
    let mut w = FlightWriter::create(path, &info).unwrap();
    let mut ends = Vec::new();
    let t0 = tunnel_timing::now_ns();
    for k in 1..=n {
        for r in frame_records(k) {
            w.record(r).unwrap();
        }
        w.tick(t0 + k * FLUSH_INTERVAL_NS).unwrap();
        ends.push(std::fs::metadata(path).unwrap().len() as usize);
    }
    if finish {
        w.finish().unwrap();
        return (None, ends);
    }
    (Some(w), ends)
}

/// A whole recording of `n` frames, a chunk each: its bytes and where each
/// frame's chunk ends.
fn whole(name: &str, n: u64) -> (Vec<u8>, Vec<usize>) {
    let path = temp(name);
    let (_, ends) = write(&path, n, true);
    let bytes = std::fs::read(&path).unwrap();
    std::fs::remove_file(&path).ok();
    (bytes, ends)
}

#[test]
fn a_byte_flipped_in_a_chunk_is_corruption_and_the_chunks_after_it_are_still_read() {
    let (mut bytes, ends) = whole("flip", 5);
    // The last byte of the third frame's chunk (its compressed records).
    let chunks = mcap::Summary::read(&bytes).unwrap().unwrap().chunk_indexes;
    let c = chunks
        .iter()
        .find(|c| c.chunk_start_offset as usize >= ends[1])
        .unwrap();
    let own = messages_in(&bytes, c);
    bytes[(c.chunk_start_offset + c.chunk_length) as usize - 1] ^= 0xff;
    let rec = Recording::from_bytes(&bytes).unwrap();
    assert_eq!(
        rec.end,
        End::Complete,
        "a full-length file is not cut short"
    );
    assert!(!rec.truncated);
    assert_eq!(rec.damage.len(), 1, "{:?}", rec.damage);
    let Damage::Chunk {
        offset, messages, ..
    } = &rec.damage[0]
    else {
        panic!("{:?}", rec.damage);
    };
    assert_eq!(*offset, c.chunk_start_offset);
    assert_eq!(
        *messages, own,
        "its own messages, not those of the chunks after it"
    );
    // The two frames after the bad chunk are read, apart from the first two.
    assert_eq!((rec.continuous_steps, rec.frames()), (2, 4));
    assert_eq!(rec.listed.map(|l| l.frames), Some(5));
    let config = config();
    let mut frame = Frame::new(&config).unwrap();
    // Compared to the end (these frames are not the executive's own outputs).
    let report = tunnel_recorder::replay::replay(&rec, &config, &mut frame, false).unwrap();
    assert_eq!((report.frames, report.frames_not_replayed), (2, 3));
    assert_eq!(report.damage, rec.damage);
}

#[test]
fn an_attachment_that_fails_its_crc_is_damage_and_every_frame_is_still_read() {
    let (mut bytes, _) = whole("attach", 3);
    // The metadata holds the configuration first; the attachment after it.
    let at = rfind(&bytes, b"[control]");
    bytes[at + 1] ^= 0x01;
    let rec = Recording::from_bytes(&bytes).unwrap();
    assert_eq!(rec.frames(), 3);
    assert_eq!(
        rec.continuous_steps, 3,
        "an attachment is no gap in the steps"
    );
    match rec.damage.as_slice() {
        [Damage::Attachment { name, .. }] => assert_eq!(name, "config.toml"),
        d => panic!("{d:?}"),
    }
}

#[test]
fn an_altered_configuration_in_the_metadata_is_corruption() {
    let (mut bytes, _) = whole("meta", 2);
    // The metadata comes first; the config.toml attachment holds the same text.
    let key = b"vmax_mps = ";
    let at = find(&bytes, key) + key.len();
    bytes[at] = if bytes[at] == b'9' { b'8' } else { b'9' };
    let e = Recording::from_bytes(&bytes).unwrap_err();
    assert!(matches!(e, RecordError::Corrupt(_)), "{e}");
    assert!(e.to_string().contains("metadata"), "{e}");
}

#[test]
fn a_killed_writer_leaves_the_file_ending_after_its_last_whole_chunk() {
    let path = temp("killed");
    let (w, ends) = write(&path, 4, false);
    let bytes = std::fs::read(&path).unwrap();
    // No placeholder length of an open chunk: the file ends where the last
    // closed chunk (and its message indexes) ends.
    assert_eq!(bytes.len(), ends[3]);
    let rec = Recording::from_bytes(&bytes).unwrap();
    assert_eq!(
        rec.end,
        End::CutShort {
            offset: bytes.len() as u64,
            mid_record: false
        }
    );
    assert!(rec.damage.is_empty() && rec.frames() == 4);
    // Cut inside a chunk: cut short inside a record, not corrupt.
    let cut = Recording::from_bytes(&bytes[..ends[2] + 20]).unwrap();
    assert!(matches!(
        cut.end,
        End::CutShort {
            mid_record: true,
            ..
        }
    ));
    assert!(cut.damage.is_empty() && cut.frames() == 3);
    drop(w);
    std::fs::remove_file(&path).ok();
}

#[test]
fn a_file_that_is_no_flight_recording_says_what_it_is() {
    let (bytes, _) = whole("kinds", 1);
    let said = |b: &[u8]| Recording::from_bytes(b).unwrap_err().to_string();
    assert!(said(b"").contains("empty file"));
    assert!(said(b"a text file\n").contains("not an MCAP file"));
    assert!(said(&bytes[..100]).contains("cut short after 100 bytes, before its"));
    // Another program's MCAP file, and a driver's wire recording.
    let other = temp("other.mcap");
    let mut w = mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(
            std::fs::File::create(&other).unwrap(),
        ))
        .unwrap();
    w.add_channel(0, "camera", "raw", &BTreeMap::new()).unwrap();
    w.finish().unwrap();
    drop(w);
    let e = said(&std::fs::read(&other).unwrap());
    assert!(
        e.contains("without the `tunnel` metadata") && e.contains("camera"),
        "{e}"
    );
    let mut w = mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(
            std::fs::File::create(&other).unwrap(),
        ))
        .unwrap();
    let meta = mcap::records::Metadata {
        name: "wire".into(),
        metadata: BTreeMap::new(),
    };
    w.write_metadata(&meta).unwrap();
    w.finish().unwrap();
    drop(w);
    let e = said(&std::fs::read(&other).unwrap());
    assert!(e.contains("wire recording"), "{e}");
    std::fs::remove_file(&other).ok();
    // An OS error is said once.
    let e = Recording::read(&std::env::temp_dir()).unwrap_err();
    assert!(std::error::Error::source(&e).is_none(), "{e}");
}

/// The messages in the chunk `c` of the sound file `bytes`.
fn messages_in(bytes: &[u8], c: &mcap::records::ChunkIndex) -> u64 {
    let at = c.chunk_start_offset as usize;
    let body = &bytes[at + 9..at + c.chunk_length as usize];
    let Ok(mcap::records::Record::Chunk { header, data }) = mcap::parse_record(0x06, body) else {
        panic!("no chunk at {at}");
    };
    let records = mcap::read::ChunkReader::new(header, &data).unwrap();
    let messages = records.filter(|r| matches!(r, Ok(mcap::records::Record::Message { .. })));
    messages.count() as u64
}

/// Where `needle` last occurs in `hay`.
fn rfind(hay: &[u8], needle: &[u8]) -> usize {
    hay.windows(needle.len())
        .rposition(|w| w == needle)
        .expect("in the file")
}

/// Where `needle` first occurs in `hay`.
fn find(hay: &[u8], needle: &[u8]) -> usize {
    hay.windows(needle.len())
        .position(|w| w == needle)
        .expect("in the file")
}
