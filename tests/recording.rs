//! The flight recorder end to end: `tunnel fly --record` and `tunnel exec
//! --record` write MCAP files that `tunnel replay` re-runs bit for bit, that
//! report a changed gain instead of failing, that survive a SIGKILL of the
//! executive mid-flight, and that the reference Python reader (PyPI `mcap`,
//! tests/requirements.txt; scripts/test puts target/venv first on PATH)
//! opens, counting the same channels and messages; Foxglove's own message
//! definitions (PyPI `foxglove-schemas-protobuf`) parse every Foxglove message. The
//! committed fixture (tests/fixtures/straight.mcap) is replayed too, and each driver's
//! wire recording of a flight through the wire is checked against the flight.

mod common;

use common::bounded::{FLIGHT, Within, wait_within};
use common::fly;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;
use tunnel_recorder::wire::read_wire;
use tunnel_recorder::{FlightWriter, Recording};

/// Every topic of a recording.
const TOPICS: [&str; 11] = [
    "scan/top",
    "scan/bottom",
    "imu",
    "command",
    "telemetry",
    "step",
    "foxglove/scan/top",
    "foxglove/scan/bottom",
    "foxglove/tf",
    "foxglove/circle",
    "control",
];

/// The committed fixture and how it was made (see tests/fixtures/README.md).
fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/straight.mcap")
}

fn dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tunnel-rec-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tunnel(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tunnel"))
        .args(args)
        .output_within(FLIGHT)
}

fn text(out: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// `tunnel replay ARGS --report R`: its exit status, output and report.
fn replay(args: &[&str], report: &Path) -> (bool, String, Value) {
    let mut all = vec!["replay"];
    all.extend_from_slice(args);
    all.extend(["--report", report.to_str().unwrap()]);
    let out = tunnel(&all);
    let r =
        std::fs::read_to_string(report).map_or(Value::Null, |t| serde_json::from_str(&t).unwrap());
    (out.status.success(), text(&out), r)
}

/// The JSON that the Python script `script` (tests/python) prints about `file`; `what`
/// says what a failure means.
fn python_json(script: &str, file: &Path, what: &str) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/python")
        .join(script);
    let out = Command::new("python3")
        .arg(script)
        .arg(file)
        .output_within(FLIGHT);
    assert!(
        out.status.success(),
        "{what} {} (pip install -r tests/requirements.txt): {}",
        file.display(),
        text(&out)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The Python reader's view of `file`: channels, messages per topic,
/// whether it is complete.
fn python_counts(file: &Path) -> Value {
    python_json("mcap_count.py", file, "the Python mcap reader failed on")
}

/// Foxglove's own definitions (PyPI foxglove-schemas-protobuf) parse every foxglove.*
/// message of `file`: messages checked per schema.
fn foxglove_counts(file: &Path) -> Value {
    let what = "a Foxglove message does not parse as Foxglove defines it in";
    python_json("foxglove_check.py", file, what)
}

/// The Python reader opens `file`, sees every channel with its encodings
/// and counts the messages the Rust reader counts.
fn assert_python_reads(file: &Path, complete: bool) {
    let py = python_counts(file);
    let rec = Recording::read(file).unwrap();
    assert_eq!(py["complete"], complete, "{py}");
    for topic in TOPICS {
        assert!(py["channels"][topic].is_object(), "{topic}: {py}");
        assert_eq!(
            py["messages"][topic].as_u64(),
            rec.messages.get(topic).copied(),
            "{topic}: {py}"
        );
    }
    assert_eq!(
        py["channels"]["scan/top"]["schema"],
        "tunnel::LidarSample/v1"
    );
    assert_eq!(
        py["channels"]["scan/top"]["message_encoding"],
        "tunnel-sample"
    );
    assert_eq!(
        py["channels"]["telemetry"]["schema"],
        "tunnel::TelemetrySample/v4"
    );
    assert_eq!(
        py["channels"]["foxglove/scan/top"]["schema"],
        "foxglove.LaserScan"
    );
    assert_eq!(
        py["channels"]["foxglove/tf"]["schema"],
        "foxglove.FrameTransform"
    );
    assert_eq!(
        py["channels"]["foxglove/tf"]["schema_encoding"],
        "jsonschema"
    );
    if complete {
        assert_eq!(py["metadata"], serde_json::json!(["tunnel"]), "{py}");
        assert_eq!(
            py["attachments"],
            serde_json::json!(["config.toml", "weights.json"]),
            "{py}"
        );
    }
}

#[test]
fn a_recorded_flight_replays_bit_for_bit_and_a_gain_change_is_reported() {
    let d = dir("replay");
    let file = d.join("flight.mcap");
    let r = fly(
        "record",
        &["--scenario", "straight", "--record", file.to_str().unwrap()],
    );
    assert_eq!(r["completed"], true, "{r:#}");
    let rec = Recording::read(&file).unwrap();
    assert!(!rec.truncated);
    assert!(rec.frames() > 300, "{} frames", rec.frames());
    assert_python_reads(&file, true);
    assert_truth_recorded(&file, &rec, &r);

    // The same configuration and weights: every field, bit for bit.
    let (ok, out, rep) = replay(&[file.to_str().unwrap()], &d.join("same.json"));
    assert!(ok, "{out}");
    assert_eq!(rep["identical"], true, "{rep:#}");
    assert_eq!(rep["frames"].as_u64(), Some(rec.frames() as u64), "{rep:#}");
    assert!(out.contains("identical"), "{out}");

    // Half the yaw gain: the decisions differ, reported, not an error.
    let cfg = toml_with(&rec.info.config_toml, "k_psi = 6.0", "k_psi = 3.0");
    let cfg_path = d.join("k_psi_3.toml");
    std::fs::write(&cfg_path, cfg).unwrap();
    let (ok, out, rep) = replay(
        &[
            file.to_str().unwrap(),
            "--config",
            cfg_path.to_str().unwrap(),
        ],
        &d.join("gain.json"),
    );
    assert!(ok, "{out}");
    let dec = &rep["decisions"];
    assert_eq!(rep["identical"], false, "{rep:#}");
    assert!(dec["differing_commands"].as_u64().unwrap() > 100, "{rep:#}");
    assert!(dec["first_frame"].as_u64().is_some(), "{rep:#}");
    let yaw = &dec["yaw_rate_radps"];
    assert!(yaw["difference"].as_f64().unwrap() > 0.0, "{rep:#}");
    // The yaw rate is −kψ·ψd: half the gain, half the rate where it is largest.
    let (a, b) = (
        yaw["recorded"].as_f64().unwrap(),
        yaw["replayed"].as_f64().unwrap(),
    );
    assert!((b - a / 2.0).abs() < 1e-3 * a.abs().max(1.0), "{yaw}");
    assert!(out.contains("commands differing"), "{out}");
    std::fs::remove_dir_all(&d).ok();
}

/// A bench recording holds the plant's ground truth: every sweep's, none lost, along the
/// distance the report says was flown, and the Python reader sees its channels.
fn assert_truth_recorded(file: &Path, rec: &Recording, report: &Value) {
    let sweeps = rec.messages["scan/top"];
    let seqs: Vec<u64> = rec.truth.iter().map(|t| t.scan_seq).collect();
    assert_eq!(seqs.first(), Some(&1), "the first truth samples were lost");
    assert!(
        seqs.windows(2).all(|w| w[1] == w[0] + 1),
        "a truth sample was lost"
    );
    // One per sweep the plant cast: at least every sweep the executive took.
    let truths = rec.truth.len() as u64;
    assert!(
        truths >= sweeps,
        "{truths} truth samples, {sweeps} sweeps taken"
    );
    let flown_m = report["distance_m"].as_f64().unwrap();
    let (first, last) = (rec.truth[0], rec.truth[rec.truth.len() - 1]);
    let along_m = f64::from(last.arc_length_m - first.arc_length_m);
    assert!(
        (along_m - flown_m).abs() < 0.5,
        "the truth moved {along_m} m along the axis, the report says {flown_m} m"
    );
    let py = python_counts(file);
    assert_eq!(py["channels"]["truth"]["schema"], "tunnel::TruthSample/v1");
    assert_eq!(
        py["channels"]["foxglove/truth"]["schema"],
        "foxglove.PoseInFrame"
    );
    assert_eq!(
        py["messages"]["foxglove/truth"].as_u64(),
        Some(truths),
        "{py}"
    );
    // Every Foxglove message, the truth's included, is what Foxglove defines.
    let fx = foxglove_counts(file);
    let m = &py["messages"];
    let laser_scans = [
        "foxglove/scan/top",
        "foxglove/scan/bottom",
        "foxglove/circle",
    ]
    .iter()
    .map(|t| m[*t].as_u64().unwrap())
    .sum::<u64>();
    assert_eq!(fx["foxglove.LaserScan"].as_u64(), Some(laser_scans), "{fx}");
    assert_eq!(fx["foxglove.FrameTransform"], m["foxglove/tf"], "{fx}");
    assert_eq!(fx["foxglove.PoseInFrame"].as_u64(), Some(truths), "{fx}");
}

/// `text` with `from` replaced by `to` (which must occur).
fn toml_with(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from} not in the configuration");
    text.replace(from, to)
}

/// A recording with no frame (an executive killed before its first chunk
/// closed, or one that never flew) has nothing to compare: the replay fails
/// saying so rather than calling it identical.
#[test]
fn a_recording_without_frames_is_no_identical_replay() {
    let d = dir("empty");
    let rec = Recording::read(&fixture()).expect("the committed fixture");
    let empty = d.join("empty.mcap");
    FlightWriter::create(&empty, &rec.info)
        .unwrap()
        .finish()
        .unwrap();
    assert_eq!(Recording::read(&empty).unwrap().frames(), 0);
    let (ok, out, _) = replay(&[empty.to_str().unwrap()], &d.join("r.json"));
    assert!(!ok, "nothing replayed must fail: {out}");
    assert!(
        out.contains("no frames")
            && out.contains("nothing to compare")
            && !out.contains("identical"),
        "{out}"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_replay_that_differs_fails_naming_the_frame_the_field_and_both_values() {
    let d = dir("differs");
    let rec = Recording::read(&fixture()).expect("the committed fixture");
    // The fixture again, with one recorded ψd changed in its 40th frame.
    let tampered = d.join("tampered.mcap");
    let mut w = FlightWriter::create(&tampered, &rec.info).unwrap();
    let mut frames = 0;
    for step in &rec.steps {
        let mut step = step.clone();
        if let Some(t) = &mut step.telemetry {
            frames += 1;
            if frames == 40 {
                t.psi_d_rad = 0.5;
            }
        }
        for r in step.records() {
            w.record(r).unwrap();
        }
    }
    w.finish().unwrap();
    let (ok, out, rep) = replay(&[tampered.to_str().unwrap()], &d.join("r.json"));
    assert!(!ok, "a difference must fail: {out}");
    let first = &rep["first_difference"];
    assert_eq!(first["field"], "telemetry.psi_d_rad", "{rep:#}");
    assert_eq!(first["recorded"], "0.5", "{rep:#}");
    let frame = first["frame"].as_u64().unwrap();
    assert!(
        out.contains(&format!("frame {frame}"))
            && out.contains("telemetry.psi_d_rad: recorded 0.5, replayed "),
        "{out}"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn the_committed_fixture_replays_bit_for_bit_and_the_python_reader_opens_it() {
    let f = fixture();
    let size = std::fs::metadata(&f)
        .expect("tests/fixtures/straight.mcap")
        .len();
    assert!(size < 1_000_000, "the fixture is {size} bytes");
    let rec = Recording::read(&f).unwrap();
    assert!(rec.frames() >= 60, "{} frames", rec.frames());
    let d = dir("fixture");
    let (ok, out, rep) = replay(&[f.to_str().unwrap()], &d.join("r.json"));
    assert!(ok, "{out}");
    assert_eq!(rep["identical"], true, "{rep:#}");
    assert_eq!(rep["outcome"], "identical", "{rep:#}");
    assert_python_reads(&f, true);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_sigkill_mid_flight_leaves_a_readable_recording_missing_at_most_a_second() {
    let d = dir("sigkill");
    let file = d.join("killed.mcap");
    let prefix = format!("rec-sigkill-{}", std::process::id());
    let spawn = common::proc::spawn_tunnel;
    let mut exec = spawn(&[
        "exec",
        "--prefix",
        &prefix,
        "--release",
        "data",
        "--record",
        file.to_str().unwrap(),
    ]);
    std::thread::sleep(Duration::from_millis(500));
    let _sim = spawn(&common::straight_plant_args(&prefix, "60"));
    std::thread::sleep(Duration::from_secs(3));
    let killed_ns = tunnel_timing::now_ns();
    // SAFETY: a signal to the child this test started.
    assert_eq!(unsafe { libc::kill(exec.0.id() as i32, libc::SIGKILL) }, 0);
    wait_within(&mut exec.0, FLIGHT, "the killed executive");
    let rec = Recording::read(&file).expect("a killed recording is readable");
    assert!(rec.truncated, "no summary after SIGKILL");
    assert!(rec.frames() > 60, "{} frames", rec.frames());
    let last_ns = rec.steps.last().unwrap().tap.received_ns;
    let lost_ns = killed_ns.saturating_sub(last_ns);
    assert!(
        lost_ns <= 1_000_000_000,
        "lost {} ms of flight",
        lost_ns / 1_000_000
    );
    assert_python_reads(&file, false);
    // What is there replays bit for bit.
    let (ok, out, rep) = replay(&[file.to_str().unwrap()], &d.join("r.json"));
    assert!(ok, "{out}");
    assert_eq!(
        (
            rep["identical"].clone(),
            rep["truncated"].clone(),
            rep["outcome"].clone()
        ),
        (
            Value::Bool(true),
            Value::Bool(true),
            Value::from("cut_short")
        ),
        "{rep:#}"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_time_triggered_recording_replays_bit_for_bit() {
    let d = dir("realtime");
    let file = d.join("realtime.mcap");
    // 3 s of wall-clock flight; `fly` reports the time limit as an
    // incomplete flight, the recording is whole.
    let out = tunnel(&[
        "fly",
        "--scenario",
        "straight",
        "--realtime",
        "--max-time",
        "3",
        "--record",
        file.to_str().unwrap(),
    ]);
    let rec = Recording::read(&file).unwrap_or_else(|e| panic!("{e}: {}", text(&out)));
    assert!(!rec.truncated);
    assert!(rec.steps.iter().all(|s| !s.tap.lock_step));
    assert!(rec.frames() > 120, "{} frames", rec.frames());
    let (ok, out, rep) = replay(&[file.to_str().unwrap()], &d.join("r.json"));
    assert!(ok, "{out}");
    assert_eq!(rep["identical"], true, "{rep:#}");
    assert_python_reads(&file, true);
    std::fs::remove_dir_all(&d).ok();
}

/// SCIP scan replies in a stream of bytes read: each MD data block's status line.
fn scip_scans(rx: &[Vec<u8>]) -> usize {
    let stream = rx.concat();
    stream.windows(5).filter(|w| w == b"\n99b\n").count()
}

#[test]
fn each_driver_of_a_flight_through_the_wire_records_its_raw_bytes_beside_the_flight() {
    let d = dir("wire");
    let file = d.join("flight.mcap");
    let r = common::fly_ust10lx(
        "wire-record",
        &["--lidar-wire", "--record", file.to_str().unwrap()],
    );
    assert_eq!(r["completed"], true, "{r:#}");
    let flight = Recording::read(&file).unwrap();
    for mount in ["top", "bottom"] {
        let path = d.join(format!("flight.lidar-{mount}.mcap"));
        let wire = read_wire(&path).unwrap();
        assert_eq!(wire.info.protocol, "scip2.0");
        assert_eq!(wire.info.process, format!("tunnel lidar {mount}"));
        // The set-up as the driver wrote it, then the stream request.
        let sent: Vec<&[u8]> = wire.tx.iter().map(Vec::as_slice).collect();
        assert_eq!(sent[..5], [b"QT\n", b"RS\n", b"VV\n", b"PP\n", b"II\n"]);
        assert!(sent.iter().any(|c| c.starts_with(b"MD")), "no MD: {sent:?}");
        // Every sweep the executive took came over this wire, and little else did.
        let taken = flight.messages[&format!("scan/{mount}")] as usize;
        let on_wire = scip_scans(&wire.rx);
        assert!(
            (taken..taken + 10).contains(&on_wire),
            "{on_wire} sweeps on the wire, {taken} taken by the executive"
        );
        let py = python_counts(&path);
        assert_eq!(py["complete"], true, "{py}");
        assert_eq!(py["channels"]["wire/rx"]["message_encoding"], "scip2.0");
        assert_eq!(
            py["messages"]["wire/rx"].as_u64(),
            Some(wire.rx.len() as u64)
        );
        assert_eq!(py["metadata"], serde_json::json!(["wire"]), "{py}");
    }
    std::fs::remove_dir_all(&d).ok();
}

/// A byte flipped inside a chunk of the committed fixture is corruption: the
/// replay says which chunk, what it left out, and fails, never naming a
/// difference of the executive's.
#[test]
fn a_corrupt_chunk_is_reported_as_corruption_not_as_a_replay_difference() {
    let d = dir("corrupt");
    let mut bytes = std::fs::read(fixture()).unwrap();
    let chunks = mcap::Summary::read(&bytes).unwrap().unwrap().chunk_indexes;
    let c = &chunks[chunks.len() / 2];
    bytes[(c.chunk_start_offset + c.chunk_length) as usize - 1] ^= 0xff;
    let bad = d.join("bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let (ok, out, rep) = replay(&[bad.to_str().unwrap()], &d.join("r.json"));
    assert!(!ok, "{out}");
    let at = format!("the chunk at offset {}", c.chunk_start_offset);
    assert!(
        out.contains("recording corrupt") && out.contains(&at) && !out.contains("differs"),
        "{out}"
    );
    assert!(rep["frames_not_replayed"].as_u64().unwrap() > 0, "{rep:#}");
    assert!(!out.contains("cut short"), "{out}");
    // The verdict is the exit's: corrupt, not identical, though every frame
    // replayed before the damage agrees.
    assert_eq!(
        (rep["outcome"].as_str(), rep["identical"].as_bool()),
        (Some("corrupt"), Some(false)),
        "{rep:#}"
    );
    // The fixture's frames are in one chunk: none replayed, none called identical.
    let frames = rep["frames"].as_u64().unwrap();
    let replayed = format!("the {frames} frames replayed are identical");
    assert!(
        (frames > 0) == out.contains(&replayed) && !out.contains("identical: every"),
        "{out}"
    );
    // A damaged weights SHA-256 in the metadata: the corruption leads, with
    // no hint to replay with other weights.
    let mut bytes = std::fs::read(fixture()).unwrap();
    let key = b"weights_sha256";
    let at = bytes.windows(key.len()).position(|w| w == key).unwrap() + key.len() + 4;
    bytes[at] ^= 0x01;
    std::fs::write(&bad, &bytes).unwrap();
    let (ok, out, _) = replay(&[bad.to_str().unwrap()], &d.join("r2.json"));
    assert!(!ok, "{out}");
    assert!(
        out.contains("Error: recording corrupt: the data section fails its CRC")
            && !out.contains("pass --weights"),
        "{out}"
    );
    std::fs::remove_dir_all(&d).ok();
}

/// `--config` holding one key is laid over the recorded configuration: a
/// flight recorded at 2 m/s replays with a file holding the recorded k_psi
/// with no command differing, and the replay says the file changed no key;
/// a changed k_psi is named, and only it.
#[test]
fn a_partial_config_is_laid_over_the_recorded_one_and_its_changes_are_listed() {
    let d = dir("overlay");
    let (v2, rec_file) = (d.join("v2.toml"), d.join("v2.mcap"));
    std::fs::write(&v2, "[control]\nvmax_mps = 2.0\nvmin_mps = 0.5\n").unwrap();
    let args = ["--scenario", "straight", "--max-time", "3", "--config"];
    let out = tunnel(
        &[
            &["fly"][..],
            &args,
            &[v2.to_str().unwrap(), "--record", rec_file.to_str().unwrap()],
        ]
        .concat(),
    );
    let rec = Recording::read(&rec_file).unwrap_or_else(|e| panic!("{e}: {}", text(&out)));
    let recorded = tunnel_executive::Config::from_toml_str(&rec.info.config_toml).unwrap();
    let k_psi = recorded.control.k_psi;
    let same = d.join("same.toml");
    std::fs::write(&same, format!("[control]\nk_psi = {k_psi:?}\n")).unwrap();
    let file = rec_file.to_str().unwrap();
    let (ok, out, rep) = replay(
        &[file, "--config", same.to_str().unwrap()],
        &d.join("a.json"),
    );
    assert!(ok, "{out}");
    assert_eq!(rep["decisions"]["differing_commands"], 0, "{rep:#}");
    assert!(out.contains("changes no key"), "{out}");
    assert!(
        !out.contains("largest") && !out.contains("frame -"),
        "{out}"
    );
    let other = d.join("other.toml");
    std::fs::write(&other, format!("[control]\nk_psi = {:?}\n", k_psi + 1.0)).unwrap();
    let (_, out, rep) = replay(
        &[file, "--config", other.to_str().unwrap()],
        &d.join("b.json"),
    );
    let changes = rep["config_changes"].as_array().unwrap();
    assert_eq!(changes.len(), 1, "{out}");
    assert_eq!(changes[0]["key"], "control.k_psi", "{out}");
    std::fs::remove_dir_all(&d).ok();
}

/// A recording whose writes start failing mid-flight (a file-size limit
/// standing in for a full disk): the failure is logged while the flight goes
/// on, the executive still writes its summary with the failure noted, and the
/// replay of what was written says where the file ends.
#[test]
fn a_write_failure_mid_flight_is_logged_and_the_summary_still_written() {
    let d = dir("full");
    let (file, summary) = (d.join("full.mcap"), d.join("summary.json"));
    let prefix = format!("rec-full-{}", std::process::id());
    // SIGXFSZ ignored: a write past the limit fails with EFBIG.
    let script = format!(
        "trap '' XFSZ; ulimit -f 600; exec {} exec --prefix {prefix} --release data --frames 240 --record {} --summary {}",
        env!("CARGO_BIN_EXE_tunnel"),
        file.display(),
        summary.display()
    );
    // bash: its `ulimit -f` counts 1024-byte blocks (600 KB: past the first chunks, short
    // of the whole run); dash's counts 512-byte ones.
    let mut exec = Command::new("bash")
        .args(["-c", &script])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let _ = tunnel(&common::straight_plant_args(&prefix, "5"));
    wait_within(&mut exec, FLIGHT, "the executive");
    let mut err = String::new();
    std::io::Read::read_to_string(exec.stderr.as_mut().unwrap(), &mut err).unwrap();
    let logged = err.find("the recording").expect(&err);
    let failed = err[logged..].lines().next().unwrap();
    assert!(
        failed.contains("failed") && failed.contains("File too large"),
        "{err}"
    );
    // Logged by the recorder when it happened, apart from the exit's error.
    assert!(
        err.find("Error: the recording").is_some_and(|f| f > logged),
        "{err}"
    );
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&summary).expect(&err)).unwrap();
    assert_eq!(s["summary"]["frames"], 240, "{s:#}");
    assert!(
        s["recording"]["failure"]
            .as_str()
            .unwrap()
            .contains("File too large"),
        "{s:#}"
    );
    let (_, out, rep) = replay(&[file.to_str().unwrap()], &d.join("r.json"));
    assert!(out.contains("cut short: it ends at byte"), "{out}");
    assert_eq!(rep["truncated"], true, "{rep:#}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_recording_is_never_overwritten() {
    let d = dir("no-overwrite");
    let kept = d.join("flight.mcap");
    std::fs::copy(fixture(), &kept).unwrap();
    let before = std::fs::read(&kept).unwrap();
    let k = kept.to_str().unwrap();
    for args in [
        &["exec", "--frames", "1", "--record", k][..],
        &[
            "fly",
            "--scenario",
            "straight",
            "--max-time",
            "1",
            "--record",
            k,
        ],
    ] {
        let out = tunnel(args);
        assert!(!out.status.success(), "{args:?}");
        assert!(text(&out).contains("never overwritten"), "{}", text(&out));
    }
    // Through the wire, a driver's recording beside a new flight's counts too.
    let new = d.join("new.mcap");
    std::fs::write(d.join("new.lidar-bottom.mcap"), b"an earlier flight").unwrap();
    let args = [
        "fly",
        "--scenario",
        "straight",
        "--lidar-wire",
        "--max-time",
        "1",
        "--record",
        new.to_str().unwrap(),
    ];
    let out = tunnel(&args);
    assert!(
        text(&out).contains("new.lidar-bottom.mcap: exists"),
        "{}",
        text(&out)
    );
    assert!(!new.exists(), "refused before anything ran");
    assert_eq!(std::fs::read(&kept).unwrap(), before);
    std::fs::remove_dir_all(&d).ok();
}
