//! Proves that the frame-path operations of tunnel-timing never allocate: a counting global
//! allocator (`tunnel-test-support`) wraps the system one, and every frame-path call runs
//! between two readings of its process-wide count.

use tunnel_timing::{
    BudgetTable, ExecutionTime, ExecutionTimer, HistogramBounds, IntervalSeries, LatencyHistogram,
    NS_PER_MS, NS_PER_S, PeriodicRelease, Stopwatch, now_ns, thread_cpu_ns,
};

use tunnel_test_support::{CountingAllocator, assert_counting, process_allocations};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// One test only, so no other test thread allocates while we count.
#[test]
fn frame_path_never_allocates() {
    assert_counting();
    // Setup (allocates).
    let bounds = HistogramBounds::default();
    let mut hist = LatencyHistogram::new(bounds).unwrap();
    let small = HistogramBounds {
        lowest_ns: 1,
        highest_ns: 1_000,
        sigfig: 3,
    };
    let mut saturating = LatencyHistogram::new(small).unwrap();
    let mut other = LatencyHistogram::new(bounds).unwrap();
    other.record(123);
    let mut table = BudgetTable::new(bounds);
    let a = table.add("fusion", 200).unwrap();
    let b = table.add("control", 1).unwrap();
    let start = now_ns();
    let mut series = IntervalSeries::new(bounds, start, NS_PER_MS, 4).unwrap();
    let mut release = PeriodicRelease::new(NS_PER_MS / 4, now_ns()).unwrap();

    let before = process_allocations();
    let mut x: u64 = 1;
    let mut slips = 0;
    let (mut cpu_sum, mut last_cpu) = (0u64, 0u64);
    for i in 0..20_000u64 {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let v = x >> 20; // up to ~1.7e13 ns: exercises saturation above 10 s
        hist.record(v);
        saturating.record(v);
        series.record(start + i * 1_000, v);
        let sw = Stopwatch::start();
        let both = ExecutionTimer::start();
        let t = table.start(a);
        let _ = table.stop(t).unwrap();
        let _ = table.time(a, || x.count_ones()).unwrap();
        // control (1 µs budget): alternately an overrun (CPU) and a stall (wall only).
        let cpu_ns = if i % 2 == 0 { v % 5_000 } else { 0 };
        let _ = table
            .record(
                b,
                ExecutionTime {
                    wall_ns: v % 5_000,
                    cpu_ns,
                },
            )
            .unwrap();
        let _ = table.over_budget_for(3);
        let _ = sw.elapsed_ns();
        cpu_sum = cpu_sum.wrapping_add(both.stop().cpu_ns);
        last_cpu = thread_cpu_ns();
        if i % 2_000 == 0 {
            // A few real sleeps on the absolute-deadline clock (kept short).
            slips += release.wait_next().missed;
        }
    }
    let s = hist.summary();
    let _ = table.summary(a);
    let _ = (table.total_overruns(), table.total_stalls());
    hist.add(&other);
    hist.reset();
    let after = process_allocations();

    assert_eq!(
        after - before,
        0,
        "frame path allocated {} times",
        after - before
    );
    // The work really happened.
    assert_eq!(s.count, 20_000);
    assert!(
        s.saturated > 0,
        "no value exceeded 10 s; saturation untested"
    );
    assert_eq!(saturating.count(), 20_000);
    assert_eq!(series.total().count(), 20_000);
    assert_eq!(table.stats(a).unwrap().histogram.count(), 40_000);
    assert!(table.stats(b).unwrap().overruns > 0);
    assert!(table.stats(b).unwrap().stalls > 0);
    assert!(cpu_sum > 0 && last_cpu > 0, "the CPU clock was read");
    let _ = slips;
    let _ = NS_PER_S;
}
