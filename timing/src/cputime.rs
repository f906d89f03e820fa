//! Execution time: the calling thread's CPU-time clock and a timer that reads it together
//! with the monotonic clock.
//!
//! A task's budget bounds its *execution time* — the CPU time its thread consumed
//! (`CLOCK_THREAD_CPUTIME_ID`, POSIX execution-time clocks; AUTOSAR OS timing protection) —
//! while the wall time between its start and end (`CLOCK_MONOTONIC`) is its response time.
//! The two differ by the time the thread was not running: preempted, blocked, or, on a
//! virtual machine, stalled by the hypervisor (steal time, which Linux with
//! `CONFIG_PARAVIRT_TIME_ACCOUNTING` does not charge to the thread). [`ExecutionTimer`]
//! captures both clocks at start and returns both at stop, so a report can tell a task that
//! ran too long from a task the platform kept from running.
//!
//! The CPU-time interval is read inside the wall-time interval (wall first at start, CPU
//! first at stop), so `cpu_ns <= wall_ns` up to the two clocks' resolution.
//!
//! ```
//! use tunnel_timing::{ExecutionTimer, thread_cpu_ns};
//! let timer = ExecutionTimer::start();
//! std::thread::sleep(std::time::Duration::from_micros(200)); // waits, does not execute
//! let t = timer.stop();
//! assert!(t.wall_ns >= 200_000);
//! assert!(t.cpu_ns < t.wall_ns);
//! assert!(t.not_running_ns() > 0);
//! assert!(thread_cpu_ns() > 0);
//! ```

use crate::clock::{now_ns, read_clock_ns};

/// Reads the calling thread's CPU-time clock (`CLOCK_THREAD_CPUTIME_ID`), ns: the CPU time
/// this thread has consumed since it started (user + system, without steal time).
///
/// A system call (not in the vDSO), a few hundred ns. Never allocates and never panics:
/// `clock_gettime` cannot fail for this clock on Linux with a valid pointer; if it ever did,
/// this returns 0, so an interval measured across the failure reads 0 (saturating), never a
/// spurious overrun.
#[inline]
pub fn thread_cpu_ns() -> u64 {
    read_clock_ns(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// Wall time and CPU time of one measured execution, ns.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ExecutionTime {
    /// `CLOCK_MONOTONIC` from start to stop (response time), ns.
    pub wall_ns: u64,
    /// The thread's CPU time from start to stop (execution time), ns.
    pub cpu_ns: u64,
}

impl ExecutionTime {
    /// Wall time during which the thread did not run (preempted, blocked or stalled by the
    /// platform), ns: `wall_ns − cpu_ns`, 0 if the CPU time reads longer.
    #[inline]
    pub fn not_running_ns(&self) -> u64 {
        self.wall_ns.saturating_sub(self.cpu_ns)
    }
}

/// A running measurement of both clocks of the calling thread, from [`ExecutionTimer::start`].
/// Copy, no allocation; stop it on the thread that started it (the CPU clock is per thread).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[must_use = "call stop() to read the execution time"]
pub struct ExecutionTimer {
    start_wall_ns: u64,
    start_cpu_ns: u64,
}

impl ExecutionTimer {
    /// Starts measuring now: reads `CLOCK_MONOTONIC`, then the thread's CPU clock.
    #[inline]
    pub fn start() -> Self {
        let start_wall_ns = now_ns();
        let start_cpu_ns = thread_cpu_ns();
        Self {
            start_wall_ns,
            start_cpu_ns,
        }
    }

    /// The monotonic time at which the measurement started, ns.
    #[inline]
    pub fn started_at_ns(&self) -> u64 {
        self.start_wall_ns
    }

    /// Wall and CPU time since the start (reads the CPU clock, then `CLOCK_MONOTONIC`;
    /// each saturates at 0). Never allocates, never panics.
    #[inline]
    pub fn stop(&self) -> ExecutionTime {
        let cpu = thread_cpu_ns();
        let wall = now_ns();
        ExecutionTime {
            wall_ns: wall.saturating_sub(self.start_wall_ns),
            cpu_ns: cpu.saturating_sub(self.start_cpu_ns),
        }
    }
}

/// Spins until this thread has consumed `cpu_ns` of CPU time (bounded by 10 s of wall), for
/// tests that need a task that really executes.
#[cfg(test)]
pub(crate) fn spin_cpu(cpu_ns: u64) {
    let (c0, w0) = (thread_cpu_ns(), now_ns());
    while thread_cpu_ns().saturating_sub(c0) < cpu_ns
        && now_ns().saturating_sub(w0) < 10 * crate::clock::NS_PER_S
    {
        std::hint::spin_loop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_cpu_clock_advances_when_spinning_not_when_sleeping() {
        let c0 = thread_cpu_ns();
        assert!(c0 > 0);
        std::thread::sleep(std::time::Duration::from_millis(5));
        let slept = thread_cpu_ns() - c0;
        assert!(slept < 2_000_000, "sleeping 5 ms cost {slept} ns of CPU");
        let c1 = thread_cpu_ns();
        spin_cpu(2_000_000);
        assert!(thread_cpu_ns() - c1 >= 2_000_000);
    }

    #[test]
    fn cpu_interval_lies_inside_the_wall_interval() {
        for _ in 0..100 {
            let t = ExecutionTimer::start();
            spin_cpu(20_000);
            let e = t.stop();
            assert!(e.cpu_ns >= 20_000, "{e:?}");
            // Both clocks count ns; allow 1 µs for their different resolutions.
            assert!(e.cpu_ns <= e.wall_ns + 1_000, "{e:?}");
            assert_eq!(e.not_running_ns(), e.wall_ns.saturating_sub(e.cpu_ns));
        }
    }

    #[test]
    fn the_cpu_clock_is_per_thread() {
        let c0 = thread_cpu_ns();
        // Another thread spins 20 ms while this one waits for it.
        std::thread::spawn(|| spin_cpu(20_000_000)).join().unwrap();
        assert!(thread_cpu_ns() - c0 < 10_000_000);
    }
}
