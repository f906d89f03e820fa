//! The counter sees what it must: a deliberate allocation inside the counted
//! region, on the calling thread and on another one.

use tunnel_test_support::{
    CountingAllocator, assert_counting, count_allocations, process_allocations, thread_allocations,
};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn a_deliberate_allocation_is_counted() {
    assert_counting();
    let (v, seen) = count_allocations(|| std::hint::black_box(Vec::<u8>::with_capacity(16)));
    assert!(seen.thread >= 1 && seen.process >= 1, "{seen:?}");
    let (_, grown) = count_allocations(|| {
        let mut v = v;
        v.reserve_exact(4096);
        std::hint::black_box(v)
    });
    assert!(grown.thread >= 1, "a reallocation is counted: {grown:?}");
}

#[test]
fn work_without_allocation_counts_zero_on_this_thread() {
    let mut buffer = [0u64; 128];
    let ((), seen) = count_allocations(|| {
        for (i, v) in buffer.iter_mut().enumerate() {
            *v = std::hint::black_box(i as u64 * 3);
        }
    });
    assert_eq!(seen.thread, 0);
    assert_eq!(buffer[127], 381);
}

#[test]
fn another_threads_allocation_is_counted_there_and_in_the_process() {
    let before = process_allocations();
    let handle = std::thread::spawn(|| {
        let (v, seen) = count_allocations(|| std::hint::black_box(vec![0u8; 64]));
        drop(v);
        seen.thread
    });
    assert!(handle.join().unwrap() >= 1, "counted on the spawned thread");
    assert!(process_allocations() > before);
    assert!(
        thread_allocations() >= 1,
        "spawning allocated on this thread"
    );
}
