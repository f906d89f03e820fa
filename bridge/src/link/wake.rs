//! The bridge's wait between turns: until the board's `command` event or a datagram from
//! the autopilot arrives, or a slice of time has passed.
//!
//! One `ppoll(2)` on the listener's file descriptor and, where the link has one (a
//! `udpout:` socket), the link's: either wakes the loop at once. Its timeout is a
//! high-resolution timer; `Listener::timed_wait` rests on a socket receive timeout, which
//! the kernel counts in scheduler ticks (4–8 ms seen here for a 1 ms wait), long enough
//! to delay the autopilot's IMU and TIMESYNC replies by a tick.

use std::os::fd::{AsRawFd, OwnedFd, RawFd};

/// The descriptors waited on.
pub struct Wake {
    fds: [libc::pollfd; 2],
    count: usize,
    /// Keeps the link's duplicate descriptor open while it is polled.
    _link: Option<OwnedFd>,
}

impl Wake {
    /// Waits on `listener_fd` and, if given, on the link's (duplicated) socket.
    pub fn new(listener_fd: RawFd, link: Option<OwnedFd>) -> Self {
        let poll = |fd| libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        };
        let link_fd = link.as_ref().map(AsRawFd::as_raw_fd);
        Self {
            fds: [poll(listener_fd), poll(link_fd.unwrap_or(-1))],
            count: 1 + usize::from(link_fd.is_some()),
            _link: link,
        }
    }

    /// Blocks until a descriptor is readable or `timeout_ns` has passed; true when one
    /// is readable. An interrupted or failed wait returns false at once: the loop turns
    /// again and reads whatever is there.
    pub fn wait(&mut self, timeout_ns: u64) -> bool {
        let ts = libc::timespec {
            tv_sec: (timeout_ns / 1_000_000_000) as libc::time_t,
            tv_nsec: (timeout_ns % 1_000_000_000) as libc::c_long,
        };
        // SAFETY: `fds` holds `count` initialised pollfd entries, `ts` outlives the
        // call, and no signal mask is passed.
        let n = unsafe {
            libc::ppoll(
                self.fds.as_mut_ptr(),
                self.count as libc::nfds_t,
                &ts,
                core::ptr::null(),
            )
        };
        n > 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::UdpSocket;

    #[test]
    fn a_datagram_wakes_the_wait_and_silence_times_out() {
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let link = OwnedFd::from(rx.try_clone().unwrap());
        // The listener's place is taken by a second socket that never receives.
        let idle = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut w = Wake::new(idle.as_raw_fd(), Some(link));
        let t = std::time::Instant::now();
        assert!(!w.wait(2_000_000));
        let waited = t.elapsed();
        assert!(waited >= std::time::Duration::from_millis(2), "{waited:?}");
        tx.send_to(b"x", rx.local_addr().unwrap()).unwrap();
        assert!(w.wait(1_000_000_000));
    }
}
