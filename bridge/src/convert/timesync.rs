//! MAVLink TIMESYNC: the offset of the autopilot's clock from the companion's, measured
//! by round trips.
//!
//! The bridge sends `TIMESYNC { tc1: 0, ts1: t_send }` (companion `CLOCK_MONOTONIC`, ns);
//! the autopilot answers `{ tc1: its time since boot, ns; ts1: t_send }`. Received at
//! `t_recv`, the round trip is `rtt = t_recv − t_send`, and the autopilot read its clock
//! at about the midpoint, so `offset = (t_send + t_recv) / 2 − tc1` (companion minus
//! autopilot) with an error of at most `rtt / 2`. Replies slower than `max_rtt_ns` are
//! dropped; of the last [`WINDOW`] kept, the one with the shortest round trip gives the
//! estimate. An offset that moves by more than [`JUMP_NS`] (the autopilot rebooted, or its
//! clock was set) starts the window again. Pure: times are passed in.
//!
//! ```
//! use tunnel_bridge::convert::timesync::TimeSync;
//! let mut s = TimeSync::new(10_000_000);
//! // Sent at 5.000 s, the autopilot read 1.001 s, back at 5.002 s: offset 4 s.
//! assert!(s.on_reply(1_001_000_000, 5_000_000_000, 5_002_000_000));
//! assert_eq!(s.offset_ns(), Some(4_000_000_000));
//! // A round trip slower than 10 ms says little and is dropped.
//! assert!(!s.on_reply(1_101_000_000, 5_100_000_000, 5_150_000_000));
//! ```

/// Replies the estimate is chosen from.
pub const WINDOW: usize = 8;

/// An offset change larger than this restarts the estimate, ns.
pub const JUMP_NS: i128 = 100_000_000;

/// One round trip: its offset and how long it took.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Trip {
    offset_ns: i128,
    rtt_ns: u64,
}

/// The round trips kept and the estimate they give.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimeSync {
    max_rtt_ns: u64,
    trips: [Option<Trip>; WINDOW],
    next: usize,
    restarts: u64,
}

impl TimeSync {
    /// Keeps replies whose round trip is at most `max_rtt_ns`.
    pub const fn new(max_rtt_ns: u64) -> Self {
        Self {
            max_rtt_ns,
            trips: [None; WINDOW],
            next: 0,
            restarts: 0,
        }
    }

    /// A reply `tc1_ns` (the autopilot's clock) to the request sent at `ts1_ns`, received
    /// at `recv_ns`; true when it was kept. Untrusted: a reply to no request of ours (an
    /// echo from the future, or older than the round trip allows) is dropped.
    pub fn on_reply(&mut self, tc1_ns: i64, ts1_ns: i64, recv_ns: u64) -> bool {
        let (Ok(sent), Ok(tc1)) = (u64::try_from(ts1_ns), u64::try_from(tc1_ns)) else {
            return false;
        };
        if tc1 == 0 || sent > recv_ns || recv_ns - sent > self.max_rtt_ns {
            return false;
        }
        let rtt_ns = recv_ns - sent;
        let offset_ns = (i128::from(sent) + i128::from(recv_ns)) / 2 - i128::from(tc1);
        if self
            .offset_ns()
            .is_some_and(|o| (o - offset_ns).abs() > JUMP_NS)
        {
            self.trips = [None; WINDOW];
            self.restarts += 1;
        }
        self.trips[self.next] = Some(Trip { offset_ns, rtt_ns });
        self.next = (self.next + 1) % WINDOW;
        true
    }

    /// Companion time minus autopilot time, ns, from the fastest round trip kept.
    pub fn offset_ns(&self) -> Option<i128> {
        self.fastest().map(|t| t.offset_ns)
    }

    /// The round trip of the estimate, ns: twice its largest error.
    pub fn rtt_ns(&self) -> Option<u64> {
        self.fastest().map(|t| t.rtt_ns)
    }

    /// How often the offset jumped and the estimate restarted.
    pub fn restarts(&self) -> u64 {
        self.restarts
    }

    fn fastest(&self) -> Option<Trip> {
        self.trips
            .iter()
            .flatten()
            .min_by_key(|t| t.rtt_ns)
            .copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    /// A reply to a request sent at `sent` with the autopilot `offset` behind, `up` ms
    /// on the way there and `down` ms back.
    fn trip(s: &mut TimeSync, sent: u64, offset: u64, up: u64, down: u64) -> bool {
        let tc1 = sent + up * MS - offset;
        s.on_reply(tc1 as i64, sent as i64, sent + (up + down) * MS)
    }

    #[test]
    fn the_fastest_round_trip_gives_the_estimate() {
        let mut s = TimeSync::new(20 * MS);
        let offset = 7_000 * MS;
        assert!(trip(&mut s, 10_000 * MS, offset, 4, 6));
        assert!(trip(&mut s, 10_100 * MS, offset, 1, 1));
        assert!(trip(&mut s, 10_200 * MS, offset, 3, 9));
        assert_eq!(s.rtt_ns(), Some(2 * MS));
        assert_eq!(s.offset_ns(), Some(i128::from(offset)));
    }

    #[test]
    fn an_asymmetric_trip_errs_by_at_most_half_its_round_trip() {
        let mut s = TimeSync::new(20 * MS);
        trip(&mut s, 10_000 * MS, 3_000 * MS, 8, 0);
        let err = s.offset_ns().unwrap() - i128::from(3_000 * MS);
        assert_eq!(err.unsigned_abs(), u128::from(4 * MS));
    }

    #[test]
    fn replies_to_no_request_of_ours_are_dropped() {
        let mut s = TimeSync::new(20 * MS);
        // Echoed time after its receipt, a zero clock, negative times, a stale echo.
        assert!(!s.on_reply(5, 2_000, 1_000));
        assert!(!s.on_reply(0, 1_000, 2_000));
        assert!(!s.on_reply(-5, 1_000, 2_000));
        assert!(!s.on_reply(5, -1, 2_000));
        assert!(!s.on_reply(5, 1_000, 1_000 + 21 * MS));
        assert_eq!(s.offset_ns(), None);
    }

    #[test]
    fn a_reboot_restarts_the_estimate() {
        let mut s = TimeSync::new(20 * MS);
        trip(&mut s, 100_000 * MS, 40_000 * MS, 1, 1);
        // The autopilot booted again: its clock is near zero at companion time 100.5 s.
        trip(&mut s, 100_500 * MS, 100_490 * MS, 3, 3);
        assert_eq!(s.restarts(), 1);
        assert_eq!(s.offset_ns(), Some(i128::from(100_490 * MS)));
    }

    #[test]
    fn the_window_forgets_the_oldest_trip() {
        let mut s = TimeSync::new(20 * MS);
        trip(&mut s, 1_000 * MS, 500 * MS, 1, 1);
        for i in 0..WINDOW as u64 {
            trip(&mut s, (2_000 + 100 * i) * MS, 500 * MS + 10_000, 2, 2);
        }
        assert_eq!(s.rtt_ns(), Some(4 * MS));
        assert_eq!(s.offset_ns(), Some(i128::from(500 * MS + 10_000)));
    }
}
