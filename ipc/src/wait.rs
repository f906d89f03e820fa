//! A listener wait that always ends: iceoryx2 0.10's `Listener::timed_wait` sets its timeout
//! as the socket's receive timeout in whole microseconds, and a receive timeout of zero means
//! *no* timeout. A wait of less than a microsecond — the last sliver of a deadline — would
//! therefore block until the next event, for ever if the other side is dead. [`wait_at_most`]
//! makes such a wait a non-blocking look instead.
//!
//! ```
//! use core::time::Duration;
//! use tunnel_ipc::wait::{MIN_TIMED_WAIT, effective_wait};
//! assert_eq!(effective_wait(Duration::from_nanos(999)), None);
//! assert_eq!(effective_wait(MIN_TIMED_WAIT), Some(MIN_TIMED_WAIT));
//! ```

use core::time::Duration;
use iceoryx2::port::EventActivation;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::service::Service;

/// The shortest wait handed to `timed_wait`: one microsecond, the socket timeout's unit.
pub const MIN_TIMED_WAIT: Duration = Duration::from_micros(1);

/// The timeout `timed_wait` gets for a wait of `timeout`; `None`: look without waiting.
pub fn effective_wait(timeout: Duration) -> Option<Duration> {
    (timeout >= MIN_TIMED_WAIT).then_some(timeout)
}

/// Waits for events on `listener` for at most `timeout` (`callback` for each), and returns
/// within it whatever the timeout; how many notifications it took.
pub fn wait_at_most<S: Service, F: FnMut(EventActivation)>(
    listener: &Listener<S>,
    callback: F,
    timeout: Duration,
) -> Result<u64, ListenerWaitError> {
    match effective_wait(timeout) {
        Some(t) => listener.timed_wait(callback, t),
        None => listener.try_wait(callback),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Bus;
    use std::sync::mpsc;
    use std::time::Instant;

    /// Every wait from 0 to a few microseconds on a silent listener returns at once (on a
    /// thread, so a wait that blocks fails the test instead of hanging it).
    #[test]
    fn waits_shorter_than_a_microsecond_end() {
        let (done, finished) = mpsc::channel();
        std::thread::spawn(move || {
            let prefix = format!("wait-test/{}", std::process::id());
            let bus = Bus::<iceoryx2::prelude::ipc::Service>::open("wait-test", &prefix).unwrap();
            let listener = bus.listener("silent").unwrap();
            let start = Instant::now();
            for ns in [0, 1, 500, 999, 1_000, 2_500] {
                wait_at_most(&listener, |_| {}, Duration::from_nanos(ns)).unwrap();
            }
            done.send(start.elapsed()).unwrap();
        });
        let took = finished
            .recv_timeout(Duration::from_secs(10))
            .expect("a sub-microsecond wait blocked");
        assert!(took < Duration::from_secs(1), "{took:?}");
    }
}
