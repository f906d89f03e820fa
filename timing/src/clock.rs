//! The monotonic clock every stamp of the project is read from.
//!
//! Time stamps are `u64` nanoseconds of `CLOCK_MONOTONIC` (docs/DESIGN.md): the same clock the
//! periodic release sleeps on, so a release time and a stamp can be subtracted directly.
//!
//! ```
//! let t0 = tunnel_timing::now_ns();
//! let t1 = tunnel_timing::now_ns();
//! assert!(t1 >= t0);
//! ```

/// Nanoseconds in one microsecond.
pub const NS_PER_US: u64 = 1_000;
/// Nanoseconds in one millisecond.
pub const NS_PER_MS: u64 = 1_000_000;
/// Nanoseconds in one second.
pub const NS_PER_S: u64 = 1_000_000_000;

/// Reads `CLOCK_MONOTONIC` and returns it in nanoseconds.
///
/// Never allocates and never panics. `clock_gettime(CLOCK_MONOTONIC)` cannot fail on Linux
/// with a valid pointer; if it ever did, this returns 0 rather than panicking.
#[inline]
pub fn now_ns() -> u64 {
    read_clock_ns(libc::CLOCK_MONOTONIC)
}

/// Reads `clock` with `clock_gettime`, ns; 0 if the call fails (it cannot on Linux for the
/// clocks this crate reads, with a valid pointer). Never allocates, never panics.
#[inline]
pub(crate) fn read_clock_ns(clock: libc::clockid_t) -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec for the duration of the call.
    let rc = unsafe { libc::clock_gettime(clock, &mut ts) };
    if rc != 0 {
        return 0;
    }
    timespec_to_ns(&ts)
}

/// Converts a `timespec` (non-negative, as CLOCK_MONOTONIC gives) to nanoseconds, saturating.
#[inline]
pub(crate) fn timespec_to_ns(ts: &libc::timespec) -> u64 {
    let secs = u64::try_from(ts.tv_sec).unwrap_or(0);
    let nanos = u64::try_from(ts.tv_nsec).unwrap_or(0);
    secs.saturating_mul(NS_PER_S).saturating_add(nanos)
}

/// Converts nanoseconds to a `timespec` for `clock_nanosleep`.
#[inline]
pub(crate) fn ns_to_timespec(t_ns: u64) -> libc::timespec {
    // Seconds of a u64 ns value fit in i64; tv_nsec < 1e9 fits in c_long.
    libc::timespec {
        tv_sec: libc::time_t::try_from(t_ns / NS_PER_S).unwrap_or(libc::time_t::MAX),
        tv_nsec: libc::c_long::try_from(t_ns % NS_PER_S).unwrap_or(0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timespec_round_trip() {
        for t in [0, 1, 999_999_999, 1_000_000_000, 123_456_789_012_345] {
            assert_eq!(timespec_to_ns(&ns_to_timespec(t)), t);
        }
    }

    #[test]
    fn clock_is_monotonic_and_advances() {
        let mut prev = now_ns();
        assert!(prev > 0);
        for _ in 0..1000 {
            let t = now_ns();
            assert!(t >= prev);
            prev = t;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
        assert!(now_ns() >= prev + 2 * NS_PER_MS);
    }
}
