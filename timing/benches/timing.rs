//! Cost of the frame-path timing primitives: clock reads (monotonic and thread CPU time),
//! histogram record, budget start+stop (both clocks), stopwatch.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use tunnel_timing::{
    BudgetTable, ExecutionTimer, HistogramBounds, LatencyHistogram, Stopwatch, now_ns,
    thread_cpu_ns,
};

fn clock(c: &mut Criterion) {
    c.bench_function("now_ns (clock_gettime MONOTONIC)", |b| {
        b.iter(|| black_box(now_ns()))
    });
    c.bench_function("thread_cpu_ns (clock_gettime THREAD_CPUTIME_ID)", |b| {
        b.iter(|| black_box(thread_cpu_ns()))
    });
    c.bench_function("stopwatch start+elapsed", |b| {
        b.iter(|| black_box(Stopwatch::start().elapsed_ns()))
    });
    c.bench_function("ExecutionTimer start+stop (wall + CPU)", |b| {
        b.iter(|| black_box(ExecutionTimer::start().stop()))
    });
}

fn histogram(c: &mut Criterion) {
    let mut h = LatencyHistogram::new(HistogramBounds::default()).unwrap();
    let mut x: u64 = 1;
    c.bench_function("LatencyHistogram::record (1ns..10s, 3 digits)", |b| {
        b.iter(|| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            h.record(black_box(x >> 40));
        })
    });
    c.bench_function("LatencyHistogram::summary (7 quantiles)", |b| {
        b.iter(|| black_box(h.summary()))
    });
}

fn budget(c: &mut Criterion) {
    let mut t = BudgetTable::new(HistogramBounds::default());
    let id = t.add("task", 100).unwrap();
    c.bench_function("BudgetTable start+stop", |b| {
        b.iter(|| {
            let timer = t.start(id);
            black_box(t.stop(timer).unwrap())
        })
    });
}

criterion_group!(benches, clock, histogram, budget);
criterion_main!(benches);
