//! Zero heap allocations per frame: 10 000 lock-step frames of the whole
//! executive (IPC receive, every task, board loan, write in place, publish) over
//! inter-process iceoryx2 shared memory, counted by a global allocator.

mod common;

use common::*;
use iceoryx2::prelude::*;
use tunnel_executive::Executive;
use tunnel_ipc::*;
use tunnel_test_support::{Allocations, CountingAllocator, assert_counting, count_allocations};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn ten_thousand_frames_allocate_nothing() {
    assert_counting();
    let p = prefix("alloc");
    let bus = Bus::<ipc::Service>::open("exec", &p).unwrap();
    let mut exec = Executive::new(truth_config(&p), &bus).unwrap();
    // Certification's per-frame records are on the frame path too.
    exec.record_frames(20_000);
    let mut plant = FakePlant::new(&bus);
    let good = offset_scan();
    let mut nan = good;
    nan.top.ranges_m = [f32::NAN; MAX_BEAMS];
    nan.bottom.ranges_m = [f32::NAN; MAX_BEAMS];
    // Warm up: first frames, a hover and a recovery (every path once).
    for k in 0..200 {
        plant.publish(if (100..110).contains(&k) { nan } else { good }, 0.05);
        exec.step_data_triggered();
        plant.assert_answered();
    }
    // And a wait without a scan (the Hover of a stalled plant).
    exec.step_data_triggered();
    let mut frames = 0;
    let mut holds = 0;
    let mut modes = [0u32; 3];
    let mut seen = Allocations::default();
    for k in 0..10_000u32 {
        // Every 1000 frames: a burst of bad scans, so Hover, Degraded and
        // Nominal frames are all counted.
        let scan = if k % 1000 < 5 { nan } else { good };
        if k % 1000 == 500 {
            // The plant stalls once: the executive hovers meanwhile.
            let (d, n) = count_allocations(|| exec.step_data_triggered());
            seen += n;
            assert_eq!(d.mode, Mode::Hover);
            holds += 1;
        }
        plant.publish(scan, 0.05);
        let (d, n) = count_allocations(|| exec.step_data_triggered());
        seen += n;
        modes[d.mode as usize] += 1;
        plant.assert_answered();
        frames += 1;
    }
    assert_eq!(frames, 10_000);
    assert_eq!(exec.summary().data_timeouts, 1 + holds);
    assert!(
        modes.iter().all(|m| *m > 0),
        "every mode was exercised: {modes:?}"
    );
    assert_eq!(
        seen.process, 0,
        "heap allocations (any thread) in 10 000 frames and {holds} waits without a scan"
    );
    assert_eq!(
        exec.frame_records().len(),
        10_200,
        "every frame was recorded"
    );
    assert!(
        exec.frame_records().iter().all(|r| r.task_ns[0].is_some()),
        "attitude runs every frame"
    );
    assert!(
        exec.frame_records().iter().all(|r| r
            .task_ns
            .iter()
            .zip(&r.task_cpu_ns)
            .all(|(wall, cpu)| wall.is_some() == cpu.is_some())),
        "each task that ran has both its wall and its CPU time"
    );
}
