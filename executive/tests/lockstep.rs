//! The executive in lock-step over a process-local bus: it answers every scan
//! with one command for that scan, flies toward the centre, and falls back to
//! hover when the data goes bad or stops.

mod common;

use common::*;
use iceoryx2::prelude::*;
use tunnel_executive::Executive;
use tunnel_ipc::*;

/// An executive and a fake plant on a local bus, after 60 good frames (Nominal).
fn flying_nominal(
    prefix: &str,
) -> (
    Bus<local::Service>,
    Executive<local::Service>,
    FakePlant<local::Service>,
) {
    let bus = Bus::<local::Service>::open("exec", prefix).unwrap();
    let mut exec = Executive::new(truth_config(prefix), &bus).unwrap();
    let mut plant = FakePlant::new(&bus);
    for _ in 0..60 {
        plant.publish(offset_scan(), 0.0);
        exec.step_data_triggered();
    }
    assert_eq!(plant.newest_command().unwrap().mode(), Some(Mode::Nominal));
    (bus, exec, plant)
}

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
        assert_eq!(c.scan_seq, plant.seq);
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
    assert_eq!(s.tasks.len(), 9);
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
    let (_bus, mut exec, mut plant) = flying_nominal(&p);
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
fn a_silent_plant_makes_the_executive_hover_within_two_frames() {
    let p = prefix("silent");
    let (_bus, mut exec, plant) = flying_nominal(&p);
    // No more scans: each step times out after one period and runs a frame.
    exec.step_data_triggered();
    exec.step_data_triggered();
    let c = plant.newest_command().unwrap();
    assert_eq!(c.mode(), Some(Mode::Hover));
    assert!(c.reason().contains(Reason::STALE_SCAN));
}

#[test]
fn a_lidar_slower_than_the_frame_does_not_trip_the_watchdog() {
    // A 40 Hz LiDAR under 60 Hz frames: every third frame has no new scan.
    let p = prefix("slow");
    let bus = Bus::<local::Service>::open("exec", &p).unwrap();
    let mut cfg = truth_config(&p);
    cfg.frame.data_timeout_periods = 0.5;
    let mut exec = Executive::new(cfg, &bus).unwrap();
    let mut plant = FakePlant::new(&bus);
    for k in 0..180 {
        if k % 3 != 2 {
            plant.publish(offset_scan(), 0.0);
        }
        exec.step_data_triggered();
        if k > 30 {
            let c = plant.newest_command().unwrap();
            assert_eq!(c.mode(), Some(Mode::Nominal), "frame {k}: {}", c.reason());
        }
    }
}
