//! The autopilot's time since boot mapped onto the companion's `CLOCK_MONOTONIC`.
//!
//! ATTITUDE and HIGHRES_IMU carry the autopilot's time since boot (ms, µs). The bridge
//! stamps each sample at `autopilot time + offset`, where the offset is estimated against
//! the receive time: the smallest `receive − autopilot` seen is the one with the least
//! transport delay, so a smaller one is taken at once, and a larger one (the two clocks
//! drift apart) only slowly, at most [`SLEW_PPM`] of the autopilot time elapsed. Every
//! stamp is bounded: never after its receive time, never more than `max_lag_ns` before
//! it, and strictly after the previous stamp. An autopilot time that goes back (a reboot)
//! starts the estimate again. Once the autopilot answers TIMESYNC
//! ([`timesync`](super::timesync)) its round-trip offset replaces the one-way estimate
//! ([`BootClock::set_sync_offset`]): a constant transport delay then no longer makes every
//! stamp late by that delay.
//!
//! ```
//! use tunnel_bridge::convert::clock::BootClock;
//! let mut c = BootClock::new(20_000_000);
//! // Sent at autopilot time 1 s, received 2 ms later at companion time 50 s.
//! assert_eq!(c.stamp_ns(1_000_000_000, 50_002_000_000), 50_002_000_000);
//! // A faster delivery lowers the offset: 1.01 s arrived after 1 ms.
//! assert_eq!(c.stamp_ns(1_010_000_000, 50_011_000_000), 50_011_000_000);
//! // A slower one raises it by the slew only (200 ppm of 10 ms).
//! assert_eq!(c.stamp_ns(1_020_000_000, 50_025_000_000), 50_021_000_000 + 2_000);
//! ```

/// How fast the offset may grow, parts per million of the autopilot time elapsed (two
/// crystal clocks drift apart by well under this).
pub const SLEW_PPM: u64 = 200;

/// The offset estimate and the last stamp given.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BootClock {
    max_lag_ns: u64,
    offset_ns: Option<i128>,
    sync_offset_ns: Option<i128>,
    last_fc_ns: u64,
    last_stamp_ns: u64,
    restarts: u64,
}

impl BootClock {
    /// A clock that stamps at most `max_lag_ns` before the receive time.
    pub const fn new(max_lag_ns: u64) -> Self {
        Self {
            max_lag_ns,
            offset_ns: None,
            sync_offset_ns: None,
            last_fc_ns: 0,
            last_stamp_ns: 0,
            restarts: 0,
        }
    }

    /// The companion time of a sample taken at autopilot time `fc_ns` (since its boot)
    /// and received at companion time `recv_ns`.
    pub fn stamp_ns(&mut self, fc_ns: u64, recv_ns: u64) -> u64 {
        let candidate = i128::from(recv_ns) - i128::from(fc_ns);
        let offset = match (self.sync_offset_ns, self.offset_ns) {
            (Some(sync), _) => sync,
            (None, one_way) => self.one_way_offset(one_way, candidate, fc_ns),
        };
        let earliest = recv_ns.saturating_sub(self.max_lag_ns);
        let raw = (i128::from(fc_ns) + offset).clamp(i128::from(earliest), i128::from(recv_ns));
        // The clamp keeps `raw` within u64.
        let stamp = u64::try_from(raw)
            .unwrap_or(recv_ns)
            .max(self.last_stamp_ns.saturating_add(1));
        self.offset_ns = Some(i128::from(stamp) - i128::from(fc_ns));
        self.last_fc_ns = fc_ns;
        self.last_stamp_ns = stamp;
        stamp
    }

    /// Takes the TIMESYNC estimate (companion minus autopilot, ns) from now on.
    pub fn set_sync_offset(&mut self, offset_ns: i128) {
        self.sync_offset_ns = Some(offset_ns);
    }

    /// The one-way estimate: the least-delayed `candidate` at once, a larger one slowly.
    fn one_way_offset(&mut self, previous: Option<i128>, candidate: i128, fc_ns: u64) -> i128 {
        match previous {
            Some(o) if fc_ns >= self.last_fc_ns => {
                let slew = i128::from((fc_ns - self.last_fc_ns) / 1_000_000 * SLEW_PPM)
                    + i128::from(SLEW_PPM * ((fc_ns - self.last_fc_ns) % 1_000_000) / 1_000_000);
                candidate.min(o + slew)
            }
            Some(_) => {
                self.restarts += 1;
                candidate
            }
            None => candidate,
        }
    }

    /// How often the autopilot's time went back (a reboot) and the estimate restarted.
    pub fn restarts(&self) -> u64 {
        self.restarts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn stamps_follow_the_least_delayed_sample_and_stay_monotonic() {
        let mut c = BootClock::new(20 * MS);
        let mut last = 0;
        // 10 ms apart, delays jittering 1..5 ms.
        for (i, delay_ms) in [5u64, 3, 1, 4, 2, 5, 1].iter().enumerate() {
            let fc = 10 * MS * i as u64;
            let recv = 100_000 * MS + fc + delay_ms * MS;
            let s = c.stamp_ns(fc, recv);
            assert!(
                s > last && s <= recv,
                "sample {i}: {s} after {last}, at most {recv}"
            );
            last = s;
            if i >= 2 {
                // Once a 1 ms delivery was seen, stamps are 1 ms (plus slew) after the send.
                let sent = 100_000 * MS + fc;
                assert!(
                    s >= sent + MS && s < sent + MS + 20_000,
                    "sample {i}: {}",
                    s - sent
                );
            }
        }
    }

    #[test]
    fn stamps_are_bounded_by_the_receive_time_and_the_lag() {
        let mut c = BootClock::new(20 * MS);
        c.stamp_ns(0, 1_000 * MS);
        // An autopilot time that jumps ahead is never stamped after its arrival.
        let s = c.stamp_ns(2_000 * MS, 1_010 * MS);
        assert_eq!(s, 1_010 * MS);
        // A sample delivered 500 ms late is stamped at most 20 ms before its arrival.
        let s = c.stamp_ns(2_010 * MS, 1_520 * MS);
        assert_eq!(s, 1_500 * MS);
    }

    #[test]
    fn a_timesync_offset_removes_the_transport_delay() {
        // Every message takes 3 ms: the one-way estimate stamps 3 ms late, the round-trip
        // offset (autopilot 1000 s behind) stamps each at its send time.
        let (mut one_way, mut synced) = (BootClock::new(20 * MS), BootClock::new(20 * MS));
        synced.set_sync_offset(i128::from(1_000_000 * MS));
        for i in 0..10u64 {
            let fc = 10 * MS * i;
            let sent = 1_000_000 * MS + fc;
            assert_eq!(one_way.stamp_ns(fc, sent + 3 * MS), sent + 3 * MS);
            assert_eq!(synced.stamp_ns(fc, sent + 3 * MS), sent);
        }
    }

    #[test]
    fn a_reboot_restarts_the_estimate_without_going_back() {
        let mut c = BootClock::new(20 * MS);
        let a = c.stamp_ns(60_000 * MS, 1_000 * MS);
        let b = c.stamp_ns(5 * MS, 1_010 * MS);
        assert_eq!(c.restarts(), 1);
        assert!(b > a && b <= 1_010 * MS);
        let d = c.stamp_ns(15 * MS, 1_020 * MS);
        assert_eq!(
            d - b,
            10 * MS,
            "the new boot's time advances the stamps 1:1"
        );
    }
}
