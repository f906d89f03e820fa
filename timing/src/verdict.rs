//! The two timing verdicts every report counts, each defined once: an **overrun** (a task's
//! CPU time over its budget: the task itself ran too long) and a **deadline miss** (a frame
//! that had not finished by its deadline, the next release). A **stall** — wall time over
//! budget with the CPU time within it — is the platform's doing, not the task's.
//!
//! The budget table, the executive's frame records and certification's analysis all call
//! these, so the counters they report agree by construction.
//!
//! ```
//! use tunnel_timing::verdict::{deadline_missed, overran, stalled};
//!
//! // Budget 500 µs: 600 µs of CPU time overran; 600 µs of wall time with 400 µs of CPU stalled.
//! assert!(overran(600_000, 500_000));
//! assert!(stalled(600_000, 400_000, 500_000) && !overran(400_000, 500_000));
//! // A 60 Hz frame released at 0 that ends at 17 ms missed its deadline; one that ends
//! // exactly at the next release missed it too (that release cannot start on time).
//! assert!(deadline_missed(0, 16_666_667, 17_000_000));
//! assert!(deadline_missed(0, 16_666_667, 16_666_667));
//! assert!(!deadline_missed(0, 16_666_667, 16_666_666));
//! ```

/// True when an execution's CPU time exceeded its budget (an overrun).
#[inline]
pub fn overran(cpu_ns: u64, budget_ns: u64) -> bool {
    cpu_ns > budget_ns
}

/// True when an execution's wall time exceeded its budget while its CPU time stayed within
/// it (a stall: the platform kept the task from running).
#[inline]
pub fn stalled(wall_ns: u64, cpu_ns: u64, budget_ns: u64) -> bool {
    !overran(cpu_ns, budget_ns) && wall_ns > budget_ns
}

/// True when a frame released for `scheduled_ns` was still running at its deadline, the
/// next release `scheduled_ns + period_ns`, having finished at `finished_ns` (at or after
/// it; all CLOCK_MONOTONIC ns). The release side sees the same event as
/// [`crate::Release::called_late`]: the next `wait_next` came at or after its release.
#[inline]
pub fn deadline_missed(scheduled_ns: u64, period_ns: u64, finished_ns: u64) -> bool {
    past_deadline(scheduled_ns.saturating_add(period_ns), finished_ns)
}

/// True when `now_ns` is at or after `deadline_ns` (CLOCK_MONOTONIC ns): what was due then
/// is late. [`deadline_missed`] and the periodic release's `called_late` are this test.
#[inline]
pub fn past_deadline(deadline_ns: u64, now_ns: u64) -> bool {
    now_ns >= deadline_ns
}
