//! The command consumer of a certification run: a thread (in the certifying
//! process, so in another process than the executive) that waits on the
//! command event listener, reads the newest command from the output board
//! when woken, and records the IPC latency `now − stamp_ns` (the executive
//! stamps each command just before publishing it in time-triggered mode).
//!
//! It plays the flight-controller bridge: with the executive's SCHED_FIFO
//! priority when the configuration asks for one (not pinned), so its wake-up
//! is what a real-time consumer would see.

use super::error::{CertifyError, Result};
use core::time::Duration;
use iceoryx2::prelude::*;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use tunnel_ipc::{Bus, COMMAND, OutputReader};
use tunnel_timing::now_ns;
use tunnel_timing::rt::RtConfig;

/// One received command: when it was published and how long it took to reach
/// the consumer, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IpcSample {
    /// The command's publish stamp, CLOCK_MONOTONIC ns.
    pub published_ns: u64,
    /// Received − published, ns.
    pub latency_ns: u64,
}

/// What the consumer saw.
#[derive(Debug, Clone)]
pub struct ConsumerOutput {
    /// One sample per command read (in order).
    pub samples: Vec<IpcSample>,
    /// Commands skipped: a newer one was already on the board when woken.
    pub missed: u64,
    /// Wake-ups that found no new command.
    pub spurious_wakeups: u64,
    /// Waits on the listener that failed or were interrupted.
    pub wait_errors: u64,
    /// Real-time setup of the consumer thread (`RtReport` as JSON).
    pub rt: serde_json::Value,
}

/// A running consumer; [`Consumer::stop`] ends it and returns its samples.
pub struct Consumer {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<Result<ConsumerOutput>>,
}

impl Consumer {
    /// Starts the consumer on `prefix` with room for `capacity` samples
    /// (allocated before the first command), at `priority` (SCHED_FIFO) if given.
    pub fn spawn(prefix: &str, capacity: usize, priority: Option<u8>) -> Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let prefix = prefix.to_string();
        let handle = std::thread::Builder::new()
            .name("certify-consumer".into())
            .spawn(move || consume(&prefix, capacity, priority, &flag))?;
        Ok(Self { stop, handle })
    }

    /// Stops the consumer and returns what it recorded.
    pub fn stop(self) -> Result<ConsumerOutput> {
        self.stop.store(true, Ordering::SeqCst);
        self.handle
            .join()
            .map_err(|_| CertifyError::ConsumerPanicked)?
    }
}

fn consume(
    prefix: &str,
    capacity: usize,
    priority: Option<u8>,
    stop: &AtomicBool,
) -> Result<ConsumerOutput> {
    let rt = tunnel_timing::rt::apply(&RtConfig {
        priority,
        cpu: None,
        mlockall: false,
        required: false,
    })?;
    let bus = Bus::<ipc::Service>::open("tunnel-certify-consumer", prefix)?;
    let listener = bus.listener(COMMAND)?;
    let mut board: Option<OutputReader<ipc::Service>> = None;
    let mut out = ConsumerOutput {
        samples: Vec::with_capacity(capacity),
        missed: 0,
        spurious_wakeups: 0,
        wait_errors: 0,
        rt: serde_json::to_value(&rt)?,
    };
    let mut last_seq = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let mut woke = false;
        if listener
            .timed_wait(|_| woke = true, Duration::from_millis(50))
            .is_err()
        {
            // Interrupted or failed: counted, and no busy loop.
            out.wait_errors += 1;
            std::thread::sleep(Duration::from_millis(1));
        }
        let now = now_ns();
        // Consume further queued wake-ups so the next wait really waits.
        let _ = listener.try_wait(|_| {});
        if board.is_none() {
            board = bus.open_output_board().ok();
        }
        let Some(b) = &board else { continue };
        let c = b.command();
        if c.seq > last_seq {
            if last_seq > 0 {
                out.missed += c.seq - last_seq - 1;
            }
            last_seq = c.seq;
            // Only commands whose wake-up we waited for are timed (the first
            // one may predate the board being opened).
            if woke && c.stamp_ns > 0 && out.samples.len() < out.samples.capacity() {
                out.samples.push(IpcSample {
                    published_ns: c.stamp_ns,
                    latency_ns: now.saturating_sub(c.stamp_ns),
                });
            }
        } else if woke {
            out.spurious_wakeups += 1;
        }
    }
    Ok(out)
}
