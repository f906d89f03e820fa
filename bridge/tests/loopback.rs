//! The bridge against the project's autopilot emulator over loopback UDP: commands written
//! to a real output board come out of the emulator as the same heading-frame velocities;
//! a dead executive makes the bridge hover, then go silent, and the emulator's
//! offboard-loss failsafe takes over; the emulator's attitude and IMU reach the bus.

use iceoryx2::prelude::*;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use tunnel_bridge::emulator::{
    AutopilotEmulator, EmulatorConfig, Guidance, HoldCause, VehicleState,
};
use tunnel_bridge::{Autopilot, Bridge, BridgeConfig, BridgeOptions};
use tunnel_ipc::{Bus, COMMAND, CommandSample, IMU_TOPIC, Mode};
use tunnel_timing::now_ns;

fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn prefix(what: &str) -> String {
    format!("bridge-{what}/{}/{}", std::process::id(), now_ns())
}

const MS: u64 = 1_000_000;

#[test]
fn commands_reach_the_emulator_and_a_dead_executive_ends_in_its_failsafe() {
    let port = free_udp_port();
    let prefix = prefix("loopback");
    let bus = Bus::<ipc::Service>::open("test-executive", &prefix).unwrap();
    let epoch = 0x5eed;
    let mut board = bus.create_output_board(epoch).unwrap();
    let notifier = bus.notifier(COMMAND).unwrap();
    let imu_sub = bus.subscriber(&IMU_TOPIC).unwrap();
    let mut emu = AutopilotEmulator::connect(
        &format!("udpin:127.0.0.1:{port}"),
        EmulatorConfig::default(),
    )
    .unwrap();

    let (stop, bridge) = spawn_bridge(port, &prefix, true);

    let state = VehicleState {
        time_ns: 0,
        attitude_rad: [0.05, -0.1, 1.0],
        body_rates_radps: [0.1, 0.2, -0.3],
        specific_force_mps2: [0.0, 0.0, 9.81],
    };
    let t0 = now_ns();
    let (command_until, end) = (t0 + 2_000 * MS, t0 + 4_500 * MS);
    let (mut seq, mut next_cmd) = (0u64, t0);
    let mut followed = 0;
    let mut hover_after_stop = 0;
    let mut lost_at = None;
    let mut imu = Vec::new();
    while now_ns() < end {
        let now = now_ns();
        if now < command_until && now >= next_cmd {
            next_cmd += 16_666_667;
            seq += 1;
            let mut c = CommandSample::hover(seq, now_ns(), [seq, seq], now).with_epoch(epoch);
            c.mode = Mode::Nominal as u8;
            (c.vx_mps, c.vy_mps, c.vz_mps, c.yaw_rate_radps) = (1.0, 0.5, -0.25, 0.2);
            assert!(board.write_command(&c));
            notifier.notify().unwrap();
        }
        match emu.poll(now) {
            Guidance::Velocity(v) if now < command_until && v.vx_mps != 0.0 => {
                assert_eq!(
                    (v.vx_mps, v.vy_mps, v.vz_mps, v.yaw_rate_radps),
                    (1.0, 0.5, -0.25, 0.2)
                );
                followed += 1;
            }
            Guidance::Velocity(v) if now > command_until + 300 * MS => {
                assert_eq!(v.vx_mps, 0.0, "only hover once the executive is silent");
                hover_after_stop += 1;
            }
            Guidance::Hold(HoldCause::OffboardLost) => {
                lost_at.get_or_insert(now);
            }
            _ => {}
        }
        emu.publish_state(&VehicleState {
            time_ns: now,
            ..state
        });
        while let Ok(Some(s)) = imu_sub.receive() {
            imu.push(*s);
        }
        std::thread::sleep(std::time::Duration::from_micros(500));
    }
    stop.store(true, Ordering::Relaxed);
    let stats = bridge.join().unwrap();
    let es = emu.stats();

    assert!(
        followed > 500,
        "the emulator followed the commands ({followed} polls)"
    );
    assert!(
        hover_after_stop > 100,
        "hover streamed after the timeout ({hover_after_stop} polls)"
    );
    let lost_at = lost_at.expect("the emulator's failsafe took over");
    // Stale at 0.2 s, hover held 1 s, then PX4's 1 s loss timeout after the last hover
    // setpoint (which may be one 0.1 s re-send period before the release, and the last
    // command one frame before `command_until`).
    let lost_after_ms = (lost_at - command_until) / MS;
    assert!(
        (2_050..2_450).contains(&lost_after_ms),
        "failsafe {lost_after_ms} ms after the last command"
    );
    assert_eq!(es.failsafes, 1);
    assert_eq!(es.setpoints_refused, 0);
    let w = stats.watchdog;
    assert!(w.forwarded >= 100, "{stats:?}");
    assert_eq!(
        (w.hovers, w.stale, w.releases, w.foreign),
        (1, 1, 1, 0),
        "{stats:?}"
    );
    assert_eq!(
        stats.setpoints_sent, es.setpoints,
        "every setpoint arrived (loopback)"
    );
    // The bridge asked for 100 Hz of both streams and for OFFBOARD, and was answered.
    assert_eq!(emu.intervals_ns(), (10 * MS, 10 * MS));
    let accepted = |cmd: u32| {
        stats
            .acks
            .iter()
            .filter(|a| a.command == cmd && a.result == 0)
            .count()
    };
    assert_eq!(accepted(511), 2, "{:?}", stats.acks);
    assert_eq!(accepted(176), 1, "{:?}", stats.acks);
    assert_eq!(stats.unsolicited_acks, 0, "every ACK answered a request");
    assert!(
        stats.heartbeats_received >= 4 && es.peer_heartbeats >= 4,
        "{stats:?} {es:?}"
    );
    // The emulator's IMU, back in FLU on the bus, with the attitude as inclinometer.
    assert!(imu.len() > 300, "{} IMU samples", imu.len());
    let s = imu.last().unwrap();
    assert_eq!(s.gyro_radps, [0.1, 0.2, -0.3]);
    assert_eq!(s.accel_mps2, [0.0, 0.0, 9.81]);
    assert_eq!(
        (s.inclinometer_valid, s.inclinometer_rad),
        (1, [0.05, -0.1])
    );
    assert!(
        imu.windows(2)
            .all(|p| p[1].stamp_ns > p[0].stamp_ns && p[1].seq == p[0].seq + 1)
    );
    assert!(s.stamp_ns <= now_ns() && s.stamp_ns + 20 * MS >= t0);
    assert!(
        stats.latency_us.count >= 100 && stats.latency_us.p50 < 5_000.0,
        "{stats:?}"
    );
    assert!(
        stats.scan_to_setpoint_us.count >= 100 && stats.scan_to_setpoint_us.p50 < 5_000.0,
        "{stats:?}"
    );
    // TIMESYNC both ways: the bridge's requests at 10 Hz were answered with the
    // emulator's time since its boot (its first poll, just after t0), so the offset found
    // is that boot's companion time, to within the round trip.
    assert!(
        es.timesync_answered >= 30 && stats.timesync_replies >= 30,
        "{stats:?} {es:?}"
    );
    let offset = stats.timesync_offset_ns.unwrap();
    let rtt_ns = (stats.timesync_rtt_us.unwrap() * 1e3) as i64;
    assert!(rtt_ns < 2 * MS as i64, "{stats:?}");
    let boot = t0 as i64;
    assert!(
        (boot - 10 * MS as i64..boot + 50 * MS as i64).contains(&offset),
        "offset {offset} for a boot at about {boot}"
    );
}

#[test]
fn a_silent_autopilot_is_reported_lost_to_the_executive() {
    let port = free_udp_port();
    let prefix = prefix("fc-link");
    let bus = Bus::<ipc::Service>::open("test-executive", &prefix).unwrap();
    let link = bus.subscriber(&tunnel_ipc::FC_LINK_TOPIC).unwrap();
    let mut emu = AutopilotEmulator::connect(
        &format!("udpin:127.0.0.1:{port}"),
        EmulatorConfig::default(),
    )
    .unwrap();
    let (stop, bridge) = spawn_bridge(port, &prefix, false);
    let mut reports = Vec::new();
    let mut watch = |until_ns: u64, emu: Option<&mut AutopilotEmulator>| {
        let mut emu = emu;
        while now_ns() < until_ns {
            if let Some(e) = emu.as_deref_mut() {
                e.poll(now_ns());
            }
            while let Ok(Some(s)) = link.receive() {
                reports.push((now_ns(), *s));
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    };
    // 1.5 s of heartbeats, then the autopilot falls silent.
    watch(now_ns() + 1_500 * MS, Some(&mut emu));
    let silent_at = now_ns();
    drop(emu);
    watch(silent_at + 2_500 * MS, None);
    stop.store(true, Ordering::Relaxed);
    let stats = bridge.join().unwrap();

    let alive = tunnel_ipc::FcLink::Alive as u8;
    let before: Vec<_> = reports.iter().filter(|r| r.0 < silent_at).collect();
    assert!(before.len() >= 10, "reports at 10 Hz: {}", before.len());
    assert_eq!(before.last().unwrap().1.link, alive, "{:?}", before.last());
    assert!(reports.windows(2).all(|w| w[1].1.seq == w[0].1.seq + 1));
    let lost = reports
        .iter()
        .find(|r| r.1.lost())
        .expect("the loss was reported");
    // The heartbeat timeout is 1.5 s after the last heartbeat (≤ 1 s before the silence).
    let after_ms = (lost.0 - silent_at) / MS;
    assert!((400..1_700).contains(&after_ms), "lost {after_ms} ms after");
    assert!(lost.1.heartbeat_age_ns > 1_500 * MS && lost.1.losses == 1);
    assert!(reports.last().unwrap().1.lost(), "still lost at the end");
    assert_eq!(stats.heartbeat_losses, 1);
}

/// Writes one command of run `epoch` with forward speed `vx_mps` (and `reason`).
/// The bridge on its own thread, PX4 over `udpout:` to `port`, until the flag is set.
fn spawn_bridge(
    port: u16,
    prefix: &str,
    set_mode: bool,
) -> (
    Arc<AtomicBool>,
    std::thread::JoinHandle<tunnel_bridge::BridgeStats>,
) {
    let stop = Arc::new(AtomicBool::new(false));
    let opts = BridgeOptions {
        fc_url: format!("udpout:127.0.0.1:{port}"),
        autopilot: Autopilot::Px4,
        prefix: prefix.to_string(),
        root: None,
        config: BridgeConfig::default(),
        set_mode,
    };
    let flag = stop.clone();
    let bridge = std::thread::spawn(move || {
        let mut b = Bridge::open(opts).unwrap();
        b.run(&|| flag.load(Ordering::Relaxed))
    });
    (stop, bridge)
}

fn write(
    board: &mut tunnel_ipc::OutputWriter<ipc::Service>,
    notifier: &iceoryx2::port::notifier::Notifier<ipc::Service>,
    epoch: u64,
    seq: u64,
    vx_mps: f32,
    reason: u32,
) {
    let mut c = CommandSample::hover(seq, now_ns(), [seq, seq], 0).with_epoch(epoch);
    if reason == 0 {
        c.mode = Mode::Nominal as u8;
        c.vx_mps = vx_mps;
    }
    c.reason = reason;
    assert!(board.write_command(&c));
    notifier.notify().unwrap();
}

#[test]
fn a_restarted_executive_is_followed_after_the_first_one_stopped() {
    let port = free_udp_port();
    let prefix = prefix("restart");
    let mut emu = AutopilotEmulator::connect(
        &format!("udpin:127.0.0.1:{port}"),
        EmulatorConfig::default(),
    )
    .unwrap();
    let bus = Bus::<ipc::Service>::open("test-executive", &prefix).unwrap();
    let notifier = bus.notifier(COMMAND).unwrap();
    let mut board = bus.create_output_board(1).unwrap();
    let (stop, bridge) = spawn_bridge(port, &prefix, false);
    let mut seen = Vec::new();
    let mut run =
        |emu: &mut AutopilotEmulator, until_ns: u64, mut each: Box<dyn FnMut(u64) + '_>| {
            let mut next = now_ns();
            while now_ns() < until_ns {
                let now = now_ns();
                if now >= next {
                    next += 16_666_667;
                    each(now);
                }
                if let Guidance::Velocity(v) = emu.poll(now) {
                    seen.push(v.vx_mps);
                }
                std::thread::sleep(std::time::Duration::from_micros(500));
            }
        };
    // Run 1: 1 s at 1 m/s, then its last command says STOPPED and its board goes.
    let mut seq = 0;
    run(
        &mut emu,
        now_ns() + 1_000 * MS,
        Box::new(|_| {
            seq += 1;
            write(&mut board, &notifier, 1, seq, 1.0, 0);
        }),
    );
    write(
        &mut board,
        &notifier,
        1,
        seq + 1,
        0.0,
        tunnel_ipc::Reason::STOPPED.0,
    );
    drop(board);
    // Run 2 makes the board again once the bridge has let go of it (within its 0.1 s check).
    let t = now_ns();
    let mut board = loop {
        match bus.create_output_board(2) {
            Ok(b) => break b,
            Err(_) if now_ns() < t + 2_000 * MS => {
                std::thread::sleep(std::time::Duration::from_millis(10))
            }
            Err(e) => panic!("the bridge kept the stopped run's board: {e}"),
        }
    };
    let released_ms = (now_ns() - t) / MS;
    let mut seq2 = 0;
    run(
        &mut emu,
        now_ns() + 1_000 * MS,
        Box::new(|_| {
            seq2 += 1;
            write(&mut board, &notifier, 2, seq2, 2.0, 0);
        }),
    );
    stop.store(true, Ordering::Relaxed);
    let stats = bridge.join().unwrap();

    assert!(
        released_ms < 500,
        "board released {released_ms} ms after the stop"
    );
    let first = seen.iter().position(|&v| v == 1.0).expect("run 1 followed");
    let second = seen.iter().position(|&v| v == 2.0).expect("run 2 followed");
    assert!(first < second);
    assert!(
        seen[second..].iter().all(|&v| v == 2.0),
        "run 1 never comes back"
    );
    assert!(seen[first..second].contains(&0.0), "hover between the runs");
    let w = stats.watchdog;
    assert_eq!((w.foreign, w.hovers), (0, 1), "{stats:?}");
}

#[test]
fn a_flood_of_acks_for_nothing_asked_is_counted_not_kept() {
    use mavlink::dialects::common::{COMMAND_ACK_DATA, MavCmd, MavMessage, MavResult};
    use mavlink::{MAVLinkV2MessageRaw, MavHeader};
    // This test is the autopilot: it hears the bridge's first datagram, then sends it
    // 5000 COMMAND_ACKs of a command the bridge never asked for (the right ids).
    let autopilot = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = autopilot.local_addr().unwrap().port();
    let (stop, bridge) = spawn_bridge(port, &prefix("ack-flood"), false);
    let mut buf = [0u8; 300];
    let (_, peer) = autopilot.recv_from(&mut buf).unwrap();
    let ack = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command: MavCmd::MAV_CMD_DO_SET_SERVO,
        result: MavResult::MAV_RESULT_ACCEPTED,
    });
    for k in 0..5000u32 {
        let mut raw = MAVLinkV2MessageRaw::new();
        let header = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: k as u8,
        };
        raw.serialize_message(header, &ack);
        autopilot.send_to(raw.raw_bytes(), peer).unwrap();
        if k % 500 == 0 {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    stop.store(true, Ordering::Relaxed);
    let stats = bridge.join().unwrap();
    assert!(stats.acks.is_empty(), "{:?}", stats.acks);
    // Loopback UDP may drop some of a flood; most arrive.
    assert!(stats.unsolicited_acks >= 1000, "{}", stats.unsolicited_acks);
}
