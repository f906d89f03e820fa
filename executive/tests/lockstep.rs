//! The executive in lock-step over a process-local bus: it answers every scan
//! with one command for that scan, flies toward the centre, and falls back to
//! hover when the data goes bad or stops.

mod common;

use common::*;
use iceoryx2::prelude::*;
use tunnel_executive::Executive;
use tunnel_ipc::*;

#[test]
fn every_scan_gets_its_command_and_the_uav_heads_for_the_centre() {
    let p = prefix("answers");
    let bus = Bus::<local::Service>::open("exec", &p).unwrap();
    let mut exec = Executive::new(truth_config(&p), &bus).unwrap();
    let mut plant = FakePlant::new(&bus);
    let mut last = None;
    for _ in 0..120 {
        plant.publish(offset_scan(), 0.1);
        exec.step_data_triggered();
        let c = plant.newest_command().expect("a command per scan");
        assert_eq!(c.scan_seqs, [plant.seq; 2]);
        assert_eq!(c.scan_stamp_ns, plant.stamp_ns);
        last = Some(c);
    }
    let c = last.unwrap();
    assert_eq!(c.mode(), Some(Mode::Nominal), "reason {}", c.reason());
    // 1.4 m left of the axis: the centre of C is to the right (−y).
    assert!(c.vy_mps < -0.1, "vy {}", c.vy_mps);
    // ψd > 0 (nose left): turn right.
    assert!(c.yaw_rate_radps < 0.0);
    assert!(c.vx_mps > 2.0, "vx {}", c.vx_mps);
    let s = exec.summary();
    assert_eq!(s.frames, 120);
    assert!(s.transitions >= 2, "startup hover -> recovering -> nominal");
    // Overruns (CPU time) and stalls (wall time only) add up over the tasks;
    // each task's CPU time is within its wall time.
    assert_eq!(s.tasks.len(), 11);
    assert_eq!(s.overruns, s.tasks.iter().map(|t| t.overruns).sum::<u64>());
    assert_eq!(s.stalls, s.tasks.iter().map(|t| t.stalls).sum::<u64>());
    for t in &s.tasks {
        assert!(t.cpu_max_us <= t.time_us.max + 1.0, "{t:?}");
        assert_eq!(t.pass, t.overruns == 0);
    }
    let attitude = &s.tasks[0];
    assert_eq!(attitude.time_us.count, 120);
    assert!(attitude.cpu_max_us > 0.0, "the CPU clock was read");
}

#[test]
fn all_nan_scans_give_hover_and_never_panic() {
    let p = prefix("nan");
    let (_bus, mut exec, mut plant) = flying_nominal(truth_config(&p), &p);
    let mut nan = offset_scan();
    nan.top.ranges_m = [f32::NAN; MAX_BEAMS];
    nan.bottom.ranges_m = [f32::NAN; MAX_BEAMS];
    for _ in 0..30 {
        plant.publish(nan, 0.0);
        exec.step_data_triggered();
        let c = plant.newest_command().unwrap();
        assert_eq!(c.mode(), Some(Mode::Hover));
        assert_eq!([c.vx_mps, c.vy_mps, c.vz_mps, c.yaw_rate_radps], [0.0; 4]);
        assert!(
            c.reason().contains(Reason::TOO_FEW_POINTS),
            "{}",
            c.reason()
        );
    }
}

#[test]
fn a_silent_plant_makes_the_executive_hover_at_the_first_timeout() {
    let p = prefix("silent");
    let (_bus, mut exec, plant) = flying_nominal(truth_config(&p), &p);
    let before = plant.newest_command().unwrap();
    // No more scans: the first wait that times out publishes Hover, for the
    // last scan, and runs no frame.
    let d = exec.step_data_triggered();
    assert_eq!((d.mode, d.reason), (Mode::Hover, Reason::STALE_SCAN));
    assert!(d.changed);
    let c = plant.newest_command().unwrap();
    assert_eq!(c.mode(), Some(Mode::Hover));
    assert!(c.reason().contains(Reason::STALE_SCAN));
    assert_eq!([c.vx_mps, c.vy_mps, c.vz_mps, c.yaw_rate_radps], [0.0; 4]);
    assert_eq!((c.seq, c.scan_seqs), (before.seq + 1, before.scan_seqs));
    let s = exec.summary();
    assert_eq!((s.frames, s.data_timeouts), (60, 1));
    // It keeps saying so, without logging it again.
    assert!(!exec.step_data_triggered().changed);
    assert_eq!(plant.newest_command().unwrap().seq, before.seq + 2);
}

#[test]
fn before_the_first_scan_the_executive_hovers_for_startup() {
    let p = prefix("startup");
    let bus = Bus::<local::Service>::open("exec", &p).unwrap();
    let mut cfg = truth_config(&p);
    cfg.frame.data_timeout_periods = 0.5;
    let mut exec = Executive::new(cfg, &bus).unwrap();
    let plant = FakePlant::new(&bus);
    let d = exec.step_data_triggered();
    assert_eq!((d.mode, d.reason), (Mode::Hover, Reason::STARTUP));
    let c = plant.newest_command().unwrap();
    assert_eq!((c.mode(), c.reason()), (Some(Mode::Hover), Reason::STARTUP));
    assert_eq!(exec.summary().frames, 0);
}

/// The commands that answered scans, as (scan seq, mode, reason, velocities).
fn answers(
    exec: &mut Executive<local::Service>,
    plant: &mut FakePlant<local::Service>,
    stall_before: &[u64],
) -> Vec<(u64, u8, u32, [f32; 4])> {
    let mut out = Vec::new();
    for k in 0..150u64 {
        // The plant is held up here: the executive waits in vain first.
        for _ in 0..stall_before.iter().filter(|&&s| s == k).count() {
            let d = exec.step_data_triggered();
            assert_eq!(d.mode, Mode::Hover, "a wait without a scan hovers");
        }
        let psi = 0.2 * (k as f32 * 0.05).sin();
        plant.publish(offset_scan(), psi);
        exec.step_data_triggered();
        let c = plant.newest_command().unwrap();
        assert_eq!(c.scan_seqs, [plant.seq; 2]);
        out.push((
            c.scan_seqs[0],
            c.mode,
            c.reason,
            [c.vx_mps, c.vy_mps, c.vz_mps, c.yaw_rate_radps],
        ));
    }
    out
}

#[test]
fn a_plant_that_stalls_resumes_the_same_flight() {
    // Two executives fly the same scans; one plant stalls three times (once
    // for three timeouts in a row, longer than the watchdog's stale-scan N):
    // every command that answers a scan is the same, bit for bit.
    let flights: Vec<_> = [&[][..], &[40, 80, 80, 80, 120][..]]
        .iter()
        .enumerate()
        .map(|(i, stalls)| {
            let p = prefix(&format!("stall-{i}"));
            let bus = Bus::<local::Service>::open("exec", &p).unwrap();
            let mut cfg = truth_config(&p);
            cfg.frame.data_timeout_periods = 0.5;
            let mut exec = Executive::new(cfg, &bus).unwrap();
            let mut plant = FakePlant::new(&bus);
            let a = answers(&mut exec, &mut plant, stalls);
            let s = exec.summary();
            assert_eq!(s.frames, 150);
            assert_eq!(s.data_timeouts, stalls.len() as u64);
            a
        })
        .collect();
    assert_eq!(flights[0], flights[1]);
    let last = flights[1].last().unwrap();
    assert_eq!(last.1, Mode::Nominal as u8, "reason {}", Reason(last.2));
    assert!(last.3[0] > 2.0, "still flying: {:?}", last.3);
}

#[test]
fn a_lidar_slower_than_the_frame_does_not_trip_the_watchdog() {
    // A 40 Hz LiDAR in lock-step: a frame per scan, 25 ms of the plant's
    // clock apart; none is stale.
    let p = prefix("slow");
    let bus = Bus::<local::Service>::open("exec", &p).unwrap();
    let mut exec = Executive::new(truth_config(&p), &bus).unwrap();
    let mut plant = FakePlant::new(&bus);
    plant.period_ns = 25_000_000;
    let mut last_stamp = None;
    for k in 0..120 {
        plant.publish(offset_scan(), 0.0);
        exec.step_data_triggered();
        let c = plant.newest_command().unwrap();
        assert_eq!(c.scan_seqs, [plant.seq; 2]);
        if let Some(t) = last_stamp {
            assert_eq!(c.stamp_ns - t, 25_000_000, "frame {k}");
        }
        last_stamp = Some(c.stamp_ns);
        if k > 30 {
            assert_eq!(c.mode(), Some(Mode::Nominal), "frame {k}: {}", c.reason());
        }
    }
    assert_eq!(exec.summary().data_timeouts, 0);
}

#[test]
fn a_wake_up_without_a_scan_is_waited_through_not_a_timeout() {
    let p = prefix("spurious");
    let bus = Bus::<local::Service>::open("exec", &p).unwrap();
    let mut cfg = truth_config(&p);
    // A long data timeout (0.5 s), so a wait cut short shows.
    cfg.frame.data_timeout_periods = 30.0;
    let timeout = std::time::Duration::from_nanos(cfg.frame.data_timeout_ns());
    let mut exec = Executive::new(cfg, &bus).unwrap();
    let mut plant = FakePlant::new(&bus);
    for _ in 0..60 {
        plant.publish(offset_scan(), 0.0);
        exec.step_data_triggered();
    }
    // The event fires, but no scan was sent.
    plant.scan_notifier.notify().unwrap();
    let start = std::time::Instant::now();
    let d = exec.step_data_triggered();
    let waited = start.elapsed();
    assert!(
        waited >= timeout,
        "the wait ended after {waited:?}, before the {timeout:?} data timeout"
    );
    assert_eq!((d.mode, d.reason), (Mode::Hover, Reason::STALE_SCAN));
    assert_eq!(exec.summary().data_timeouts, 1);
    assert!(exec.spurious_wakeups() >= 1);
    // A wake-up without a scan, then the scan: one frame, no timeout.
    plant.scan_notifier.notify().unwrap();
    plant.publish(offset_scan(), 0.0);
    exec.step_data_triggered();
    plant.assert_answered();
    assert_eq!(exec.summary().data_timeouts, 1);
    assert_eq!(exec.summary().frames, 61);
}

#[test]
fn a_lidar_that_stops_is_missing_from_the_pair_and_the_uav_hovers_until_it_returns() {
    let p = prefix("lidar-missing");
    let (_bus, mut exec, mut plant) = flying_nominal(truth_config(&p), &p);
    // Only the top LiDAR goes on. Its first sweep still pairs with the bottom's
    // last (16.7 ms apart, within lidar.max_pair_skew_ms); from the second on the
    // bottom is missing: every sweep is answered, none is perceived.
    let mut scan = offset_scan();
    for k in 1..=10u64 {
        plant.stamp_ns += plant.period_ns;
        plant.seq += 1;
        (scan.seq, scan.stamp_ns) = (plant.seq, plant.stamp_ns);
        let mut truth = TruthSample::zeroed();
        truth.stamp_ns = plant.stamp_ns;
        plant.truth.send_copy(truth).unwrap();
        let [top, _] = scan.split(0);
        plant.scans[0].send_copy(top).unwrap();
        plant.scan_notifier.notify().unwrap();
        exec.step_data_triggered();
        let c = plant.newest_command().unwrap();
        assert_eq!(c.scan_seqs[0], plant.seq, "sweep {k} answered");
        if k == 1 {
            assert_eq!(c.mode(), Some(Mode::Nominal), "{}", c.reason());
            continue;
        }
        assert_eq!(c.mode(), Some(Mode::Hover), "sweep {k}: {}", c.reason());
        assert!(c.reason().contains(Reason::LIDAR_MISSING), "{}", c.reason());
    }
    assert_eq!(exec.summary().lidar_missing_frames, 9);
    // Both again: the pair forms, perception runs, and the UAV recovers.
    for _ in 0..30 {
        plant.publish(offset_scan(), 0.0);
        exec.step_data_triggered();
    }
    let c = plant.newest_command().unwrap();
    assert_eq!(c.mode(), Some(Mode::Nominal), "{}", c.reason());
}

#[test]
fn two_lidars_on_their_own_phases_are_paired_and_flown() {
    let p = prefix("phases");
    let bus = Bus::<local::Service>::open("exec", &p).unwrap();
    let mut exec = Executive::new(truth_config(&p), &bus).unwrap();
    let mut plant = FakePlant::new(&bus);
    // Each LiDAR at 40 Hz, the bottom 12.5 ms after the top: one sweep per turn.
    let scan = offset_scan();
    let mut seqs = [0u64; 2];
    let mut t = plant.stamp_ns;
    for turn in 0..160u64 {
        let k = (turn % 2) as usize;
        t += 12_500_000;
        seqs[k] += 1;
        for i in 1..=3u64 {
            plant.imu_seq += 1;
            let mut s = ImuSample::zeroed();
            (s.seq, s.stamp_ns) = (plant.imu_seq, t - 12_500_000 + i * 4_000_000);
            s.accel_mps2 = [0.0, 0.0, 9.806_65];
            plant.imu.send_copy(s).unwrap();
        }
        let mut pair = scan;
        (pair.seq, pair.stamp_ns) = (seqs[k], t);
        let mut truth = TruthSample::zeroed();
        (truth.stamp_ns, truth.psi_d_rad) = (t, 0.0);
        plant.truth.send_copy(truth).unwrap();
        plant.scans[k].send_copy(pair.split(0)[k]).unwrap();
        plant.scan_notifier.notify().unwrap();
        exec.step_data_triggered();
        let c = plant.newest_command().unwrap();
        assert_eq!(c.scan_seqs, seqs, "turn {turn}");
        assert_eq!(c.scan_stamp_ns, t);
        let telemetry = plant.outputs.telemetry();
        if turn > 0 {
            let skew_us = telemetry.pair_skew_us;
            assert!((skew_us - 12_500.0).abs() < 0.01, "turn {turn}: {skew_us}");
        }
    }
    let c = plant.newest_command().unwrap();
    assert_eq!(c.mode(), Some(Mode::Nominal), "{}", c.reason());
    assert_eq!(
        exec.summary().lidar_missing_frames,
        1,
        "only the first top sweep is alone"
    );
}

#[test]
fn a_lost_flight_controller_link_hovers_until_the_bridge_reports_it_alive() {
    let p = prefix("fc-link");
    let (bus, mut exec, mut plant) = flying_nominal(truth_config(&p), &p);
    let bridge = bus.publisher(&FC_LINK_TOPIC).unwrap();
    let report = |seq: u64, link: u8| {
        let mut s = FcLinkSample::zeroed();
        (s.seq, s.link) = (seq, link);
        bridge.send_copy(s).unwrap();
    };
    report(1, FcLink::Lost as u8);
    for k in 0..5 {
        plant.publish(offset_scan(), 0.0);
        exec.step_data_triggered();
        let c = plant.newest_command().unwrap();
        assert_eq!(c.mode(), Some(Mode::Hover), "frame {k}");
        assert!(c.reason().contains(Reason::FC_LINK_LOST), "{}", c.reason());
    }
    // A code this version does not know is taken as lost, too.
    report(2, 9);
    plant.publish(offset_scan(), 0.0);
    exec.step_data_triggered();
    assert!(
        plant
            .newest_command()
            .unwrap()
            .reason()
            .contains(Reason::FC_LINK_LOST)
    );
    assert_eq!(exec.summary().fc_link_lost_frames, 6);
    report(3, FcLink::Alive as u8);
    for _ in 0..30 {
        plant.publish(offset_scan(), 0.0);
        exec.step_data_triggered();
    }
    let c = plant.newest_command().unwrap();
    assert_eq!(c.mode(), Some(Mode::Nominal), "{}", c.reason());
    assert_eq!(exec.summary().fc_link_lost_frames, 6);
}

#[test]
fn a_branch_command_is_in_force_from_its_frame_on_and_an_unknown_code_is_refused() {
    let p = prefix("branch");
    let (bus, mut exec, mut plant) = flying_nominal(truth_config(&p), &p);
    let planner = bus.publisher(&BRANCH_TOPIC).unwrap();
    let branch_in_force = |exec: &mut Executive<local::Service>, plant: &mut FakePlant<_>| {
        plant.publish(offset_scan(), 0.0);
        exec.step_data_triggered();
        plant.outputs.telemetry().branch
    };
    let command = |seq: u64, code: u8| {
        let mut s = BranchSample::zeroed();
        (s.seq, s.branch) = (seq, code);
        planner.send_copy(s).unwrap();
    };
    // `[junction] branch` (straight) until a command comes.
    assert_eq!(
        branch_in_force(&mut exec, &mut plant),
        BranchCode::Straight as u8
    );
    command(1, BranchCode::Left as u8);
    assert_eq!(
        branch_in_force(&mut exec, &mut plant),
        BranchCode::Left as u8
    );
    // Kept while nothing new comes.
    for _ in 0..5 {
        assert_eq!(
            branch_in_force(&mut exec, &mut plant),
            BranchCode::Left as u8
        );
    }
    // A code this version does not know leaves the branch in force, counted.
    command(2, 7);
    assert_eq!(
        branch_in_force(&mut exec, &mut plant),
        BranchCode::Left as u8
    );
    assert_eq!(exec.summary().branch_commands_refused, 1);
    // The newest of several queued counts.
    command(3, BranchCode::Straight as u8);
    command(4, BranchCode::Right as u8);
    assert_eq!(
        branch_in_force(&mut exec, &mut plant),
        BranchCode::Right as u8
    );
    assert_eq!(exec.summary().branch_commands_refused, 1);
    // A branch command is no health input: the UAV flies on.
    let c = plant.newest_command().unwrap();
    assert_eq!(c.mode(), Some(Mode::Nominal), "{}", c.reason());
}

/// Lock-step frames on a tap of two steps' room, drained by a recorder that
/// takes 1 ms a record: the steps the tap dropped, and the frame steps the
/// recorder got.
fn frames_with_a_slow_recorder(test: &str, wait: Option<std::time::Duration>) -> (u64, u64) {
    let p = prefix(test);
    let bus = Bus::<local::Service>::open("exec", &p).unwrap();
    let mut exec = Executive::new(truth_config(&p), &bus).unwrap();
    let mut reader = exec.tap(2 * tunnel_executive::tap::MAX_RECORDS_PER_STEP);
    if let Some(w) = wait {
        exec.wait_for_recorder_in_lock_step(w);
    }
    let recorder = std::thread::spawn(move || {
        let mut frames = 0;
        loop {
            match reader.pop() {
                Some(tunnel_executive::tap::TapRecord::Step(s)) => {
                    frames += u64::from(s.kind == tunnel_executive::tap::StepKind::Frame);
                }
                Some(_) => {}
                None if reader.is_abandoned() => return frames,
                None => {}
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    });
    let mut plant = FakePlant::new(&bus);
    for _ in 0..60 {
        plant.publish(offset_scan(), 0.0);
        exec.step_data_triggered();
        plant.assert_answered();
    }
    let dropped = exec.record_dropped_frames();
    drop(exec);
    (dropped, recorder.join().unwrap())
}

#[test]
fn a_lock_step_frame_waits_for_a_slow_recorder_and_loses_no_step() {
    // Without the wait the frames outrun the recorder and drop whole steps.
    let (dropped, _) = frames_with_a_slow_recorder("slow-recorder-lossy", None);
    assert!(dropped > 0, "no step dropped: the recorder was not slow");
    let wait = Some(std::time::Duration::from_secs(1));
    let (dropped, frames) = frames_with_a_slow_recorder("slow-recorder-waited", wait);
    assert_eq!(dropped, 0);
    assert_eq!(frames, 60);
}
