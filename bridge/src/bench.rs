//! The bridge's own latency and CPU, measured: a writer plays the executive (a command on
//! a real output board at `rate_hz`, stamped as it is published, then the `command`
//! event), a real bridge forwards it over loopback UDP to a socket that only counts the
//! datagrams (it drains them every 20 ms, so no thread is woken by a send). The latency is the bridge's: board command stamp → setpoint datagram sent
//! (after `send` returned), and the CPU is the bridge thread's, for each forwarded
//! command and in total.

use crate::link::{Bridge, BridgeError, BridgeOptions};
use crate::{Autopilot, BridgeConfig, BridgeStats};
use iceoryx2::prelude::*;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use tunnel_ipc::{Bus, BusError, COMMAND, CommandSample, Mode};
use tunnel_timing::now_ns;

/// Why the measurement could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The bus or the board could not be made.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// The loopback socket could not be made.
    #[error("loopback UDP socket: {0}")]
    Socket(#[from] std::io::Error),
    /// The bridge failed to start.
    #[error(transparent)]
    Bridge(#[from] BridgeError),
    /// The bridge thread panicked.
    #[error("the bridge thread panicked")]
    Panicked,
}

/// The measured figures.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BenchReport {
    /// Commands the bench wrote to the board (after the board's initial
    /// Hover, which the bridge forwards too).
    pub commands_written: u64,
    /// Datagrams the loopback socket received.
    pub datagrams_received: u64,
    /// The bridge's statistics (latency and CPU among them).
    pub bridge: BridgeStats,
    /// The bridge thread's CPU share over the run, % of one core.
    pub cpu_percent: f64,
}

/// SCHED_FIFO `priority` for the calling thread, when given; a refusal is only warned of.
pub fn set_priority(priority: Option<u8>) {
    let cfg = tunnel_timing::RtConfig {
        priority,
        cpu: None,
        mlockall: false,
        required: false,
    };
    match tunnel_timing::rt::apply(&cfg) {
        Ok(r) => r
            .warnings
            .iter()
            .for_each(|w| tracing::warn!("real-time setup: {w}")),
        Err(e) => tracing::warn!("real-time setup: {e}"),
    }
}

/// Runs the measurement for `duration_s` at `rate_hz` commands per second, the writer
/// and the bridge at SCHED_FIFO `priority` when given.
pub fn measure(
    duration_s: f64,
    rate_hz: f64,
    priority: Option<u8>,
) -> Result<BenchReport, BenchError> {
    let sink = std::net::UdpSocket::bind("127.0.0.1:0")?;
    // Drained every 20 ms without blocking: no thread waits on the socket, so a send
    // wakes nobody (as a send to a serial port or another machine would not).
    sink.set_nonblocking(true)?;
    let port = sink.local_addr()?.port();
    let stop = Arc::new(AtomicBool::new(false));
    let received = Arc::new(AtomicU64::new(0));
    let counter = {
        let (stop, received) = (stop.clone(), received.clone());
        std::thread::spawn(move || {
            let mut buf = [0u8; 512];
            while !stop.load(Ordering::Relaxed) {
                std::thread::sleep(core::time::Duration::from_millis(20));
                while sink.recv(&mut buf).is_ok() {
                    received.fetch_add(1, Ordering::Relaxed);
                }
            }
        })
    };
    let prefix = format!("bridge-bench/{}/{}", std::process::id(), now_ns());
    let bus = Bus::<ipc::Service>::open("tunnel-bridge-bench", &prefix)?;
    let epoch = tunnel_ipc::random_epoch();
    let mut board = bus.create_output_board(epoch)?;
    let notifier = bus.notifier(COMMAND)?;
    let opts = BridgeOptions {
        fc_url: format!("udpout:127.0.0.1:{port}"),
        autopilot: Autopilot::Px4,
        prefix,
        root: None,
        config: BridgeConfig::default(),
        set_mode: false,
    };
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let bridge = {
        let stop = stop.clone();
        std::thread::spawn(move || -> Result<BridgeStats, BridgeError> {
            set_priority(priority);
            let mut b = Bridge::open(opts)?;
            let _ = ready_tx.send(());
            Ok(b.run(&|| stop.load(Ordering::Relaxed)))
        })
    };
    set_priority(priority);
    // Let the bridge open the board before the clock starts.
    let _ = ready_rx.recv_timeout(core::time::Duration::from_secs(5));
    std::thread::sleep(core::time::Duration::from_millis(300));
    let period_ns = (1e9 / rate_hz) as u64;
    let n = (duration_s * rate_hz) as u64;
    let start = now_ns();
    for seq in 1..=n {
        let due = start + seq * period_ns;
        while now_ns() < due {
            std::thread::sleep(core::time::Duration::from_nanos(due - now_ns()));
        }
        let mut c = CommandSample::hover(seq, 0, [seq, seq], 0).with_epoch(epoch);
        c.mode = Mode::Nominal as u8;
        c.vx_mps = 1.0;
        c.stamp_ns = now_ns();
        if board.write_command(&c) {
            let _ = notifier.notify();
        }
    }
    std::thread::sleep(core::time::Duration::from_millis(50));
    stop.store(true, Ordering::Relaxed);
    let stats = bridge.join().map_err(|_| BenchError::Panicked)??;
    let _ = counter.join();
    let cpu_percent = 100.0 * stats.cpu_total_ns as f64 / stats.wall_ns.max(1) as f64;
    Ok(BenchReport {
        commands_written: n,
        datagrams_received: received.load(Ordering::Relaxed),
        bridge: stats,
        cpu_percent,
    })
}
