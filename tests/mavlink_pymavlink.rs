//! The bridge and the autopilot emulator against code written elsewhere: pymavlink
//! (PyPI, tests/requirements.txt) plays the PX4 autopilot for `tunnel bridge`, and a
//! ground station for the emulator. Each side's messages are decoded by pymavlink, not by
//! the `mavlink` crate the project uses. Both tests fail when python3 or pymavlink is
//! missing (scripts/test installs it into target/venv and puts it first on PATH).

mod common;
use common::proc::Proc;

use common::bounded::{FLIGHT, Within, wait_within};
use iceoryx2::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use tunnel_bridge::emulator::{AutopilotEmulator, EmulatorConfig, Guidance, VehicleState};
use tunnel_ipc::{Bus, COMMAND, CommandSample, IMU_TOPIC, Mode};
use tunnel_recorder::wire::read_wire;
use tunnel_timing::now_ns;

const MS: u64 = 1_000_000;

fn python() -> String {
    let out = Command::new("python3")
        .args(["-c", "import pymavlink; print(pymavlink.__version__ if hasattr(pymavlink, '__version__') else 'ok')"])
        .output_within(FLIGHT);
    assert!(
        out.status.success(),
        "pymavlink is needed: `pip install -r tests/requirements.txt` into the python3 on PATH \
         (scripts/test does it): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    "python3".into()
}

fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/python")
        .join(name)
}

fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tunnel-mav-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn start_python(name: &str, port: u16, duration_s: f64, out: &Path) -> Proc {
    Proc(
        Command::new(python())
            .arg(script(name))
            .args([
                "--port",
                &port.to_string(),
                "--duration",
                &duration_s.to_string(),
            ])
            .arg("--out")
            .arg(out)
            .stdout(Stdio::piped())
            .spawn()
            .expect("start the pymavlink script"),
    )
}

fn wait_ready(p: &mut Proc) {
    use std::io::BufRead;
    let mut line = String::new();
    let stdout = p.0.stdout.take().expect("piped stdout");
    std::io::BufReader::new(stdout)
        .read_line(&mut line)
        .unwrap();
    assert_eq!(
        line.trim(),
        "ready",
        "the pymavlink autopilot did not start"
    );
}

fn finish(mut p: Proc, out: &Path) -> Value {
    let status = wait_within(&mut p.0, FLIGHT, "the pymavlink script");
    assert!(status.success(), "the pymavlink script failed: {status}");
    serde_json::from_str(&std::fs::read_to_string(out).expect("the script's record")).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

fn s(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

/// The hex strings of a JSON list.
fn hex_list(v: &Value) -> Vec<Vec<u8>> {
    let hex = |s: &str| {
        (0..s.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
            .collect()
    };
    v.as_array()
        .unwrap()
        .iter()
        .map(|s| hex(s.as_str().unwrap()))
        .collect()
}

/// Whether `part` occurs in `whole` in order (not necessarily adjacent).
fn in_order(part: &[Vec<u8>], whole: &[Vec<u8>]) -> bool {
    let mut rest = whole.iter();
    part.iter().all(|p| rest.any(|w| w == p))
}

/// The bridge's wire recording holds the exact bytes pymavlink exchanged with it: what
/// pymavlink received is what the bridge recorded sending, message for message, and every
/// datagram the bridge recorded reading is one pymavlink sent, in order.
fn assert_wire_recorded(path: &Path, rec: &Value) {
    let wire = read_wire(path).expect("the bridge's wire recording");
    assert_eq!(wire.info.protocol, "mavlink2");
    let (heard, spoken) = (hex_list(&rec["rx_raw"]), hex_list(&rec["tx_raw"]));
    assert!(
        heard.len() > 100,
        "pymavlink heard {} messages",
        heard.len()
    );
    assert_eq!(
        wire.tx.get(..heard.len()),
        Some(&heard[..]),
        "what the bridge recorded sending is not what pymavlink received"
    );
    assert!(
        wire.rx.len() > 100,
        "the bridge recorded {} datagrams",
        wire.rx.len()
    );
    assert!(
        in_order(&wire.rx, &spoken),
        "a datagram the bridge recorded reading was not sent by pymavlink: first read {:02x?}, first sent {:02x?}",
        wire.rx.first(),
        spoken.iter().take(3).collect::<Vec<_>>()
    );
}

#[test]
fn a_pymavlink_autopilot_sees_our_setpoints_heartbeat_rates_and_the_end_of_streaming() {
    let port = free_udp_port();
    let d = dir("autopilot");
    let (record, stats) = (d.join("autopilot.json"), d.join("stats.json"));
    let wire = d.join("bridge.mcap");
    let prefix = format!("e2e-mav/{}/{}", std::process::id(), now_ns());
    let bus = Bus::<ipc::Service>::open("test-executive", &prefix).unwrap();
    let epoch = 0xbeef;
    let mut board = bus.create_output_board(epoch).unwrap();
    let notifier = bus.notifier(COMMAND).unwrap();
    let imu_sub = bus.subscriber(&IMU_TOPIC).unwrap();

    // The bridge's own file: the bus prefix, and the watchdog's documented defaults.
    let config = d.join("bridge.toml");
    let text = format!(
        "[ipc]\nprefix = \"{prefix}\"\n\n[bridge]\ncommand_timeout_s = 0.2\nhold_s = 1.0\n"
    );
    std::fs::write(&config, text).unwrap();
    let mut ap = start_python("px4_autopilot.py", port, 6.0, &record);
    wait_ready(&mut ap);
    let bridge = Proc(
        Command::new(env!("CARGO_BIN_EXE_tunnel"))
            .args([
                "bridge",
                "--fc",
                &format!("udpout:127.0.0.1:{port}"),
                "--config",
            ])
            .arg(&config)
            .arg("--stats")
            .arg(&stats)
            .arg("--record")
            .arg(&wire)
            .spawn()
            .expect("start tunnel bridge"),
    );
    // Commands for 2 s at 60 Hz, then the executive falls silent (its writer stays).
    let t0 = now_ns();
    let command_until = t0 + 2_000 * MS;
    let mut imu = Vec::new();
    let (mut seq, mut next) = (0, t0);
    while now_ns() < t0 + 5_000 * MS {
        let now = now_ns();
        if now < command_until && now >= next {
            next += 16_666_667;
            seq += 1;
            let mut c = CommandSample::hover(seq, now_ns(), [seq, seq], now).with_epoch(epoch);
            c.mode = Mode::Nominal as u8;
            (c.vx_mps, c.vy_mps, c.vz_mps, c.yaw_rate_radps) = (1.0, 0.5, -0.25, 0.2);
            assert!(board.write_command(&c));
            notifier.notify().unwrap();
        }
        while let Ok(Some(s)) = imu_sub.receive() {
            imu.push(*s);
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let rec = finish(ap, &record);
    // SAFETY: kill(2) on our own child's pid.
    assert_eq!(
        unsafe { libc::kill(bridge.0.id() as i32, libc::SIGTERM) },
        0
    );
    let mut bridge = bridge;
    assert!(wait_within(&mut bridge.0, FLIGHT, "the bridge").success());
    let stats: Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_wire_recorded(&wire, &rec);

    let sp = rec["setpoints"].as_array().unwrap();
    assert!(!sp.is_empty(), "no setpoint reached the autopilot");
    for p in sp {
        assert_eq!(
            (p[1].as_u64(), p[2].as_u64()),
            (Some(8), Some(1479)),
            "frame and mask: {p}"
        );
        assert_eq!(
            (p[7].as_u64(), p[8].as_u64()),
            (Some(1), Some(1)),
            "target: {p}"
        );
        assert_eq!(
            (p[9].as_u64(), p[10].as_u64()),
            (Some(1), Some(191)),
            "source: {p}"
        );
    }
    let until = s(command_until);
    let moving: Vec<&Value> = sp.iter().filter(|p| f(&p[3]) != 0.0).collect();
    for p in &moving {
        // FLU (1, 0.5, −0.25, 0.2) is FRD (1, −0.5, 0.25, −0.2).
        let v = [3, 4, 5, 6].map(|i| f(&p[i]) as f32);
        assert_eq!(v, [1.0, -0.5, 0.25, -0.2], "{p}");
        // The newest command is re-sent until it is stale (0.2 s), never after.
        assert!(
            f(&p[0]) < until + 0.25,
            "a moving setpoint after the timeout: {p}"
        );
    }
    let window = |a: f64, b: f64| {
        moving.iter().filter(|p| (a..b).contains(&f(&p[0]))).count() as f64 / (b - a)
    };
    let rate = window(s(t0) + 0.5, until - 0.1);
    assert!(
        (50.0..70.0).contains(&rate),
        "setpoints at the executive's rate: {rate:.1} Hz"
    );
    let after: Vec<&Value> = sp.iter().filter(|p| f(&p[0]) > until + 0.3).collect();
    assert!(
        after
            .iter()
            .all(|p| [3, 4, 5, 6].iter().all(|&i| f(&p[i]) == 0.0)),
        "hover only"
    );
    assert!(
        after.len() >= 8,
        "hover streamed at ≥ 10 Hz during the hold: {}",
        after.len()
    );
    // Stale at 0.2 s, then hover for the 1 s hold, re-sent every 0.1 s: the last one within
    // a re-send period of the hold's end (and the last command up to a frame before
    // `until`).
    let last = f(&sp.last().unwrap()[0]) - until;
    assert!(
        (1.05..1.4).contains(&last),
        "streaming stopped {last:.3} s after the last command"
    );
    let hb = rec["heartbeats"].as_array().unwrap();
    assert!(hb.len() >= 5, "heartbeats at 1 Hz: {}", hb.len());
    for h in hb {
        // MAV_TYPE_ONBOARD_CONTROLLER (18), MAV_AUTOPILOT_INVALID (8), component 191.
        assert_eq!(
            (h[1].as_u64(), h[2].as_u64(), h[4].as_u64()),
            (Some(18), Some(8), Some(191)),
            "{h}"
        );
    }
    assert!(
        hb.iter().any(|h| f(&h[0]) > until + 2.0),
        "the heartbeat goes on after streaming stops"
    );
    let cmds = rec["commands"].as_array().unwrap();
    let interval = |id: f64| {
        cmds.iter()
            .any(|c| c[1] == 511 && f(&c[2]) == id && f(&c[3]) == 10_000.0)
    };
    assert!(
        interval(30.0) && interval(105.0),
        "ATTITUDE and HIGHRES_IMU asked at 100 Hz: {cmds:?}"
    );
    assert!(
        cmds.iter().all(|c| c[1] == 511),
        "no mode change or arming without --set-mode: {cmds:?}"
    );
    let acks = stats["acks"].as_array().unwrap();
    assert_eq!(
        acks.iter()
            .filter(|a| a["command"] == 511 && a["result"] == 0)
            .count(),
        2,
        "{stats}"
    );
    assert_eq!(stats["watchdog"]["releases"], 1, "{stats}");
    // Six heartbeats in 6 s, MAVLink 1 and 2 alike; never lost.
    assert!(
        stats["heartbeats_received"].as_u64().unwrap() >= 5,
        "{stats}"
    );
    assert_eq!(stats["heartbeat_losses"], 0, "{stats}");

    // The autopilot's IMU on the bus, in FLU, its attitude as the inclinometer.
    assert!(imu.len() > 150, "{} IMU samples", imu.len());
    let x = imu.last().unwrap();
    assert_eq!(x.gyro_radps, [0.1, -0.2, -0.3]);
    assert_eq!(x.accel_mps2, [0.5, -0.25, 9.81]);
    assert_eq!((x.inclinometer_valid, x.inclinometer_rad), (1, [0.2, -0.1]));
    assert!(imu.windows(2).all(|p| p[1].stamp_ns > p[0].stamp_ns));
    assert!(x.stamp_ns > t0 && x.stamp_ns <= now_ns());

    // TIMESYNC: the bridge asked at 10 Hz and took the autopilot's answers: the offset it
    // found is the autopilot's boot on this clock, to within its round trip.
    let requests = rec["timesync_requests"].as_array().unwrap();
    assert!(requests.len() >= 40, "{} TIMESYNC requests", requests.len());
    let boot_ns = rec["boot_ns"].as_i64().unwrap();
    let offset_ns = stats["timesync_offset_ns"]
        .as_i64()
        .expect("a TIMESYNC offset");
    let rtt_ns = (f(&stats["timesync_rtt_us"]) * 1e3) as i64;
    assert!(
        (offset_ns - boot_ns).abs() <= rtt_ns / 2 + 1_000_000,
        "offset {offset_ns} for a boot at {boot_ns} (round trip {rtt_ns} ns)"
    );
    // And it answered the autopilot's: its CLOCK_MONOTONIC between the request's send and
    // the answer's receipt, the request's stamp echoed.
    let replies = rec["timesync_replies"].as_array().unwrap();
    assert!(replies.len() >= 4, "{replies:?}");
    for r in replies {
        let [got, tc1, sent] = [0, 1, 2].map(|i| r[i].as_i64().unwrap());
        assert!(sent <= tc1 && tc1 <= got, "{r:?}");
    }
    assert_eq!(
        stats["timesync_requests_answered"].as_u64(),
        Some(replies.len() as u64)
    );
}

#[test]
fn a_pymavlink_ground_station_reads_the_emulators_heartbeat_attitude_and_imu() {
    let port = free_udp_port();
    let d = dir("gcs");
    let record = d.join("gcs.json");
    let mut emu = AutopilotEmulator::connect(
        &format!("udpin:127.0.0.1:{port}"),
        EmulatorConfig {
            imu_rate_hz: 20.0,
            ..EmulatorConfig::default()
        },
    )
    .unwrap();
    let gcs = start_python("ground_station.py", port, 4.0, &record);
    let state = VehicleState {
        time_ns: 0,
        attitude_rad: [0.1, 0.2, 0.3],
        body_rates_radps: [0.01, 0.02, 0.03],
        specific_force_mps2: [0.4, 0.5, 9.81],
    };
    let t0 = now_ns();
    let mut followed = Vec::new();
    while now_ns() < t0 + 4_500 * MS {
        let now = now_ns();
        if let Guidance::Velocity(v) = emu.poll(now) {
            followed.push(v);
        }
        emu.publish_state(&VehicleState {
            time_ns: now,
            ..state
        });
        std::thread::sleep(std::time::Duration::from_micros(500));
    }
    let rec = finish(gcs, &record);

    // pymavlink's body-NED (1, −0.5, 0.25, −0.2) reaches the plant as FLU (1, 0.5, −0.25, 0.2).
    assert!(
        followed.len() > 1_000,
        "{} polls followed a setpoint",
        followed.len()
    );
    let v = followed[0];
    assert_eq!(
        (v.vx_mps, v.vy_mps, v.vz_mps, v.yaw_rate_radps),
        (1.0, 0.5, -0.25, 0.2)
    );
    assert_eq!(
        emu.stats().failsafes,
        1,
        "the stream ended at 2.5 s: failsafe 1 s later"
    );

    let hb = rec["heartbeats"].as_array().unwrap();
    assert!(hb.len() >= 3, "{hb:?}");
    // MAV_TYPE_QUADROTOR (2), MAV_AUTOPILOT_PX4 (12), custom mode OFFBOARD (6 << 16) while
    // the setpoints streamed, Position (3 << 16) before and after.
    assert!(
        hb.iter()
            .all(|h| h[1] == 2 && h[2] == 12 && h[5] == 1 && h[6] == 1),
        "{hb:?}"
    );
    let t_gcs = f(&rec["t0"]);
    let mode_at = |a: f64, b: f64| {
        hb.iter()
            .filter(|h| (a..b).contains(&(f(&h[0]) - t_gcs)))
            .map(|h| h[4].as_u64().unwrap())
            .collect::<Vec<_>>()
    };
    assert!(
        mode_at(0.7, 2.4).iter().all(|&m| m == 6 << 16) && !mode_at(0.7, 2.4).is_empty(),
        "{hb:?}"
    );
    assert!(mode_at(3.6, 4.0).iter().all(|&m| m == 3 << 16), "{hb:?}");

    let att = rec["attitude"].as_array().unwrap();
    let a = att.last().unwrap();
    let close = |v: &Value, x: f64| (f(v) - x).abs() < 1e-6;
    assert!(
        close(&a[2], 0.1) && close(&a[3], -0.2) && close(&a[4], -0.3),
        "ATTITUDE in NED: {a}"
    );
    assert!(
        close(&a[5], 0.01) && close(&a[6], -0.02) && close(&a[7], -0.03),
        "rates in FRD: {a}"
    );
    let att_rate = att.len() as f64 / 4.0;
    assert!(
        (80.0..110.0).contains(&att_rate),
        "ATTITUDE at 100 Hz: {att_rate:.1}"
    );
    let imu = rec["imu"].as_array().unwrap();
    let m = imu.last().unwrap();
    assert!(
        close(&m[2], 0.4) && close(&m[3], -0.5) && (f(&m[4]) + 9.81).abs() < 1e-5,
        "FRD: {m}"
    );
    assert!(
        close(&m[5], 0.01) && close(&m[6], -0.02) && close(&m[7], -0.03),
        "{m}"
    );
    assert!(
        imu.windows(2).all(|p| p[1][1].as_u64() > p[0][1].as_u64()),
        "time_usec advances"
    );
    // HIGHRES_IMU came at 20 Hz until the ground station asked for 100 Hz at 1 s.
    let asked = f(&rec["asked_at"]);
    let count =
        |a: f64, b: f64| imu.iter().filter(|m| (a..b).contains(&f(&m[0]))).count() as f64 / (b - a);
    let (before, after) = (count(t_gcs + 0.2, asked), count(asked + 0.2, asked + 2.8));
    assert!(
        (14.0..26.0).contains(&before) && (80.0..110.0).contains(&after),
        "{before:.1} → {after:.1} Hz"
    );
    let acks = rec["acks"].as_array().unwrap();
    assert_eq!(
        acks.iter().filter(|a| a[1] == 511 && a[2] == 0).count(),
        1,
        "{acks:?}"
    );
}
