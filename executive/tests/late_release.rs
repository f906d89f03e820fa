//! A time-triggered executive that is held off its CPU hovers: a frame
//! released later than `health.max_release_lateness_periods` is Hover (OVERRUN) at
//! once, and Hover holds until `recovery_frames` frames in a row were
//! released on time. Judged only when the runner is told its thread runs
//! SCHED_FIFO (`Executive::judge_release_lateness`).

mod common;

use common::*;
use iceoryx2::prelude::*;
use std::time::Duration;
use tunnel_executive::Executive;
use tunnel_executive::config::ReleaseMode;
use tunnel_ipc::*;

/// 20 Hz with a 40 ms lateness bound (0.8 periods), so an unloaded test thread is never
/// late by chance, and a 120 ms hold-off always is.
fn executive(test: &str, judge: bool) -> Bench {
    let p = prefix(test);
    let mut config = truth_config(&p);
    config.frame.release = ReleaseMode::Time;
    config.frame.rate_hz = 20.0;
    config.health.max_release_lateness_periods = 0.8;
    let period_ns = config.frame.period_ns();
    let bus = Bus::<local::Service>::open("exec", &p).unwrap();
    let mut exec = Executive::new(config, &bus).unwrap();
    exec.judge_release_lateness(judge);
    let mut plant = FakePlant::new(&bus);
    plant.wall_clock = true;
    plant.period_ns = period_ns;
    (exec, plant, bus)
}

/// The executive, its fake plant and the bus they share.
type Bench = (
    Executive<local::Service>,
    FakePlant<local::Service>,
    Bus<local::Service>,
);

/// Runs `n` time-triggered frames, a fresh scan before each; the last decision.
fn fly(
    exec: &mut Executive<local::Service>,
    plant: &mut FakePlant<local::Service>,
    trigger: &mut tunnel_executive::runner::TimeTrigger,
    n: usize,
) -> Vec<tunnel_executive::health::Decision> {
    (0..n)
        .map(|_| {
            plant.publish(offset_scan(), 0.0);
            exec.step_time_triggered(trigger)
        })
        .collect()
}

#[test]
fn a_frame_held_off_its_cpu_hovers_until_frames_are_on_time_again() {
    let (mut exec, mut plant, _bus) = executive("late", true);
    let mut trigger = exec.time_trigger().unwrap();
    let d = fly(&mut exec, &mut plant, &mut trigger, 15);
    assert_eq!(d.last().unwrap().mode, Mode::Nominal, "{d:?}");
    // Held off for 120 ms: the next frame is released 3 periods late.
    std::thread::sleep(Duration::from_millis(120));
    let d = fly(&mut exec, &mut plant, &mut trigger, 1)[0];
    assert_eq!((d.mode, d.reason), (Mode::Hover, Reason::OVERRUN));
    let recovery = tunnel_executive::Config::default().health.recovery_frames as usize;
    let d = fly(&mut exec, &mut plant, &mut trigger, recovery - 1);
    assert!(d.iter().all(|d| d.mode == Mode::Hover), "{d:?}");
    let d = fly(&mut exec, &mut plant, &mut trigger, 1)[0];
    assert_eq!((d.mode, d.reason), (Mode::Degraded, Reason::RECOVERING));
    assert_eq!(exec.summary().late_releases, 1);
}

#[test]
fn lateness_is_not_judged_unless_the_thread_runs_sched_fifo() {
    let (mut exec, mut plant, _bus) = executive("not-judged", false);
    let mut trigger = exec.time_trigger().unwrap();
    fly(&mut exec, &mut plant, &mut trigger, 15);
    std::thread::sleep(Duration::from_millis(120));
    let d = fly(&mut exec, &mut plant, &mut trigger, 1)[0];
    assert_eq!(d.mode, Mode::Nominal);
    assert_eq!(exec.summary().late_releases, 0);
}
