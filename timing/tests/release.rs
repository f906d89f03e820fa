//! Periodic release: the schedule stays on its grid, late frames count slips. Timing asserts
//! are generous (this VM wakes up to ~8 ms late); the logic asserts are exact.

use tunnel_timing::{NS_PER_MS, PeriodicRelease, now_ns};

#[test]
fn scheduled_times_are_exactly_on_the_grid() {
    let period = 2 * NS_PER_MS;
    let first = now_ns() + period;
    let mut rel = PeriodicRelease::new(period, first).unwrap();
    let mut k = 0u64;
    let mut prev_actual = 0;
    for _ in 0..25 {
        let r = rel.wait_next();
        // Skipped grid points (a VM hiccup) are accounted for, never shift the grid.
        assert_eq!(r.index, k);
        assert_eq!(r.scheduled_ns, first + k * period);
        assert!(r.actual_ns >= r.scheduled_ns, "woke early: {r:?}");
        assert!(!r.interrupted);
        assert!(r.actual_ns >= prev_actual);
        assert!(rel.next_release_ns() > r.actual_ns);
        // Generous: a wake-up more than 200 ms late would be a real bug, not VM noise.
        assert!(r.jitter_ns() < 200 * NS_PER_MS, "{r:?}");
        prev_actual = r.actual_ns;
        k += 1 + r.missed;
    }
    assert_eq!(rel.releases(), 25);
    assert_eq!(rel.next_release_ns(), first + k * period);
}

#[test]
fn a_late_frame_counts_slips_and_the_next_release_stays_on_the_grid() {
    let period = 2 * NS_PER_MS;
    let first = now_ns() + period;
    let mut rel = PeriodicRelease::new(period, first).unwrap();
    let r0 = rel.wait_next();
    // The frame overruns: 3.5 periods of work.
    std::thread::sleep(std::time::Duration::from_micros(7_000));
    let r1 = rel.wait_next();
    assert!(r1.called_late, "{r1:?}");
    assert_eq!(r1.scheduled_ns, r0.scheduled_ns + (1 + r0.missed) * period);
    // At least 3.5 periods after r0's release: grid points r0+2, r0+3 (and r0+1 is r1 itself).
    assert!(r1.missed >= 2, "{r1:?}");
    assert!(r1.jitter_ns() >= 5 * NS_PER_MS);
    let r2 = rel.wait_next();
    assert_eq!(r2.scheduled_ns, r1.scheduled_ns + (1 + r1.missed) * period);
    assert_eq!((r2.scheduled_ns - first) % period, 0);
    assert!(r2.scheduled_ns > r1.actual_ns);
    assert_eq!(rel.total_missed(), r0.missed + r1.missed + r2.missed);
}

#[test]
fn align_to_puts_releases_on_the_sensor_phase() {
    let period = 2 * NS_PER_MS;
    let mut rel = PeriodicRelease::starting_now(period).unwrap();
    let sensor_stamp = now_ns() + 777_777; // arbitrary phase of a sensor
    rel.align_to(sensor_stamp);
    for _ in 0..3 {
        let r = rel.wait_next();
        assert_eq!(r.scheduled_ns % period, sensor_stamp % period);
    }
}
