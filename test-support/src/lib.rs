//! Test helpers shared by the workspace's crates (a dev-dependency only).
//!
//! [`CountingAllocator`] wraps the system allocator and counts every
//! allocation and reallocation, per thread and for the whole process; a
//! zero-allocation test installs it as its binary's global allocator, runs
//! the frame path inside [`count_allocations`] and asserts nothing was
//! counted. [`assert_counting`] is the positive control: it allocates on
//! purpose inside a counted region and fails if the counter did not see it
//! (say, because the test binary forgot to install the allocator), so a
//! zero count always means "no allocation", never "nothing was watching".
//!
//! ```no_run
//! use tunnel_test_support::{CountingAllocator, assert_counting, count_allocations};
//!
//! #[global_allocator]
//! static GLOBAL: CountingAllocator = CountingAllocator;
//!
//! assert_counting();
//! let mut buffer = [0u32; 64];
//! let ((), seen) = count_allocations(|| buffer.iter_mut().for_each(|v| *v += 1));
//! assert_eq!(seen.thread, 0);
//! ```

#![warn(missing_docs)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

/// Allocations and reallocations by every thread since the process started.
static PROCESS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    /// Allocations and reallocations by this thread (const-initialised and
    /// without a destructor, so reading it never allocates).
    static THREAD: Cell<u64> = const { Cell::new(0) };
}

/// A global allocator that forwards to [`System`] and counts each `alloc`,
/// `alloc_zeroed` and `realloc` (frees are not counted).
pub struct CountingAllocator;

fn record() {
    PROCESS.fetch_add(1, Ordering::Relaxed);
    // A thread being torn down has no thread-local left; only the process
    // count sees its allocations.
    let _ = THREAD.try_with(|n| n.set(n.get() + 1));
}

// SAFETY: every method forwards to the system allocator with the caller's
// arguments; counting touches only an atomic and a const thread-local.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        record();
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        record();
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        record();
        // SAFETY: the caller's contract, passed on.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Allocations counted so far on the calling thread.
pub fn thread_allocations() -> u64 {
    THREAD.with(Cell::get)
}

/// Allocations counted so far on every thread.
pub fn process_allocations() -> u64 {
    PROCESS.load(Ordering::SeqCst)
}

/// What [`count_allocations`] saw while its closure ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Allocations {
    /// Made by the calling thread (immune to other threads of the harness).
    pub thread: u64,
    /// Made by any thread of the process meanwhile.
    pub process: u64,
}

impl core::ops::AddAssign for Allocations {
    fn add_assign(&mut self, other: Self) {
        self.thread += other.thread;
        self.process += other.process;
    }
}

/// Runs `f` and returns its result with the allocations made meanwhile.
/// Counts only if [`CountingAllocator`] is the global allocator.
pub fn count_allocations<R>(f: impl FnOnce() -> R) -> (R, Allocations) {
    let (thread, process) = (thread_allocations(), process_allocations());
    let r = f();
    let seen = Allocations {
        thread: thread_allocations() - thread,
        process: process_allocations() - process,
    };
    (r, seen)
}

/// The positive control: allocates on purpose inside [`count_allocations`]
/// and panics unless both counts saw it.
pub fn assert_counting() {
    let (v, seen) = count_allocations(|| std::hint::black_box(vec![1u64, 2, 3]));
    drop(v);
    assert!(
        seen.thread >= 1 && seen.process >= 1,
        "a deliberate allocation was not counted ({seen:?}): is CountingAllocator \
         this test binary's #[global_allocator]?"
    );
}
