//! The client of one SCIP 2.0 LiDAR over TCP.
//!
//! Connection: connect (with a timeout), `QT` (stop whatever a previous client
//! started), `RS` (laser off, timer zeroed), `VV`, `PP`, `II` to identify the
//! sensor and check its parameters against the configured mount — a
//! contradiction is refused with [`DriverError::Mount`], which names the field
//! and both values, and is not retried — then `TM0`, a few `TM1`, `TM2` to
//! synchronise the clocks ([`crate::stamp`]), then continuous acquisition with
//! `MD` over the full field of view (AMIN..=AMAX, 3-character values).
//!
//! Acquisition: each verified sweep is converted to metres, stamped and handed
//! to the caller's [`ScanSink`]. A lost connection, a stall (no sweep for
//! `stall_periods` periods) or a reset sensor counter ends the connection; the
//! [`Driver::run`] loop reports it and reconnects after an exponential backoff.
//! In steady state [`Driver::poll`] reads into a preallocated buffer, decodes
//! into preallocated arrays and does not allocate.
//!
//! ```no_run
//! use std::sync::atomic::AtomicBool;
//! use tunnel_lidar::{DecodedScan, Driver, DriverConfig, ScanSink, SensorParams};
//! struct Print;
//! impl ScanSink for Print {
//!     fn scan(&mut self, s: &DecodedScan) { println!("{} beams at {} ns", s.beam_count, s.stamp_ns); }
//! }
//! let geometry = SensorParams::ust10lx().geometry(45f64.to_radians(), [0.0, 0.0, 0.1]);
//! let cfg = DriverConfig::new("192.168.0.10:10940".parse().unwrap(), geometry, 40.0);
//! let stop = AtomicBool::new(false);
//! Driver::new(cfg).unwrap().run(&mut Print, &stop).unwrap();
//! ```

mod link;
mod scan;

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use tunnel_ipc::wire_tap::WireTap;
use tunnel_ipc::{LidarGeometry, LidarGeometryError};
use tunnel_timing::now_ns;

use crate::params::{MountMismatch, ParamsError, SensorParams, SensorStatus, VersionInfo};
use crate::scip::{
    Command, CommandError, CommandKind, Event, ParseError, RangeEcho, ReplyParser, ScanRequest,
};
use crate::stamp::{SensorReset, StampConfig, StampFilter, TmSample};
use link::Link;
pub use link::READ_BUFFER;
pub use scan::{DecodedScan, DriverStats};

/// Where the sweeps go.
pub trait ScanSink {
    /// One verified, stamped sweep (borrowed until the call returns).
    fn scan(&mut self, scan: &DecodedScan);
    /// A sensor was identified and streams.
    fn connected(&mut self, _sensor: &SensorIdentity) {}
    /// The connection ended (or could not be made); the driver retries.
    fn lost(&mut self, _error: &DriverError) {}
    /// The driver's statistics, about once per [`STATS_PERIOD`] while it runs.
    fn stats(&mut self, _stats: &DriverStats) {}
}

/// How often [`Driver::run`] reports its statistics to the sink.
pub const STATS_PERIOD: Duration = Duration::from_secs(1);

/// What the sensor said about itself at connection.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorIdentity {
    /// VV.
    pub version: VersionInfo,
    /// PP.
    pub params: SensorParams,
    /// II.
    pub status: SensorStatus,
}

/// Timeouts, stall detection and backoff of a [`Driver`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverConfig {
    /// Sensor address (a UST-10LX defaults to 192.168.0.10:10940).
    pub addr: SocketAddr,
    /// The configured mount; the sensor's PP must agree with it.
    pub geometry: LidarGeometry,
    /// Configured sweep rate, Hz.
    pub rate_hz: f64,
    /// TCP connection timeout.
    pub connect_timeout: Duration,
    /// Time allowed for each set-up reply.
    pub reply_timeout: Duration,
    /// Sweep periods without a sweep that count as a stall.
    pub stall_periods: u32,
    /// First reconnection delay, doubled per failure up to `backoff_max`.
    pub backoff_min: Duration,
    /// Longest reconnection delay.
    pub backoff_max: Duration,
    /// TM1 exchanges of the clock synchronisation.
    pub tm_samples: u32,
}

impl DriverConfig {
    /// Defaults: 1 s connect and reply timeouts, stall after 8 periods, backoff
    /// 100 ms … 5 s, 8 TM1 exchanges.
    pub fn new(addr: SocketAddr, geometry: LidarGeometry, rate_hz: f64) -> DriverConfig {
        DriverConfig {
            addr,
            geometry,
            rate_hz,
            connect_timeout: Duration::from_secs(1),
            reply_timeout: Duration::from_secs(1),
            stall_periods: 8,
            backoff_min: Duration::from_millis(100),
            backoff_max: Duration::from_secs(5),
            tm_samples: 8,
        }
    }

    fn period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.rate_hz.clamp(0.1, 1000.0))
    }
}

/// Why a connection ended or could not be made.
#[derive(Debug, thiserror::Error)]
pub enum DriverError {
    /// The configured geometry is unusable (not retried).
    #[error("configured lidar geometry: {0}")]
    Geometry(#[from] LidarGeometryError),
    /// The configured rate is not a positive number (not retried).
    #[error("configured lidar rate {0} Hz is not positive")]
    Rate(f64),
    /// The sensor contradicts the configured mount (not retried).
    #[error("lidar refused: {0}")]
    Mount(#[from] MountMismatch),
    /// The sensor's steps cannot be requested (not retried).
    #[error("lidar scan request: {0}")]
    Command(#[from] CommandError),
    /// A socket operation failed.
    #[error("lidar connection: {0}")]
    Io(#[from] std::io::Error),
    /// The sensor closed the connection.
    #[error("lidar closed the connection")]
    Closed,
    /// No reply to a set-up command in time.
    #[error("lidar did not answer {command} in time")]
    Timeout {
        /// The command.
        command: &'static str,
    },
    /// A command was answered with an error status.
    #[error("lidar answered {command} with status {status}")]
    Status {
        /// The command.
        command: &'static str,
        /// The status characters.
        status: String,
    },
    /// A VV/PP/II reply was unusable.
    #[error("lidar parameters: {0}")]
    Params(#[from] ParamsError),
    /// No sweep for too long.
    #[error("lidar stalled: no sweep for {silent_ms} ms")]
    Stall {
        /// Time since the last sweep (or the MD acknowledgement), ms.
        silent_ms: u64,
    },
    /// The sensor's counter was reset.
    #[error("lidar reset: {0}")]
    SensorReset(#[from] SensorReset),
}

impl DriverError {
    /// Whether retrying cannot help (configuration or mount mismatch).
    pub fn is_fatal(&self) -> bool {
        matches!(
            self,
            DriverError::Geometry(_)
                | DriverError::Rate(_)
                | DriverError::Mount(_)
                | DriverError::Command(_)
        )
    }
}

/// The driver of one sensor (see the module doc).
pub struct Driver {
    cfg: DriverConfig,
    link: Option<Link>,
    parser: ReplyParser,
    stamp: StampFilter,
    scan: Box<DecodedScan>,
    stats: DriverStats,
    request: Option<RangeEcho>,
    step_ns: f64,
    last_scan_ns: u64,
    failures: u32,
    setup_errors: u64,
    /// The wire tap while no link holds it.
    tap: Option<WireTap>,
}

impl Driver {
    /// A driver for `cfg`, not yet connected; refuses an unusable geometry.
    pub fn new(cfg: DriverConfig) -> Result<Driver, DriverError> {
        cfg.geometry.validate()?;
        if !(cfg.rate_hz.is_finite() && cfg.rate_hz > 0.0) {
            return Err(DriverError::Rate(cfg.rate_hz));
        }
        let g = &cfg.geometry;
        let step_ns = g.angle_increment_rad.abs() / std::f64::consts::TAU * 1e9 / cfg.rate_hz;
        let sweep_ns = (step_ns * f64::from(g.beam_count.saturating_sub(1))) as u64;
        Ok(Driver {
            parser: ReplyParser::new(g.beams()),
            stamp: StampFilter::new(StampConfig::for_rate(cfg.rate_hz, sweep_ns)),
            scan: Box::new(DecodedScan::new()),
            stats: DriverStats::default(),
            request: None,
            step_ns,
            last_scan_ns: 0,
            failures: 0,
            setup_errors: 0,
            tap: None,
            link: None,
            cfg,
        })
    }

    /// Hands every byte read from and written to the sensor to `tap` (a recorder's),
    /// from the next connection on.
    pub fn with_wire_tap(mut self, tap: WireTap) -> Driver {
        self.tap = Some(tap);
        self
    }

    /// Reads and writes the wire tap had no room for, so far.
    pub fn wire_dropped(&self) -> u64 {
        let linked = self.link.as_ref().and_then(Link::tap);
        linked.or(self.tap.as_ref()).map_or(0, WireTap::dropped)
    }

    /// The statistics so far.
    pub fn stats(&self) -> DriverStats {
        let mut s = self.stats;
        s.stamp_offset_ns = self.stamp.offset_ns();
        s.skew_ppm = self.stamp.skew_ppm();
        s.latency_ns = self.stamp.latency_ns();
        s.clamped_stamps = self.stamp.clamped();
        s.connected = self.link.is_some() && self.request.is_some();
        s
    }

    /// Whether a sensor is streaming.
    pub fn is_connected(&self) -> bool {
        self.link.is_some() && self.request.is_some()
    }

    /// Connects, identifies and checks the sensor, synchronises the clocks and
    /// starts MD acquisition.
    pub fn connect(&mut self) -> Result<SensorIdentity, DriverError> {
        self.disconnect();
        let read_timeout = self.cfg.period().min(Duration::from_millis(25));
        let stream = Link::open(&self.cfg.addr, self.cfg.connect_timeout, read_timeout)?;
        let mut link = Link::new(stream, self.tap.take());
        match self.set_up(&mut link) {
            Ok(identity) => {
                self.link = Some(link);
                Ok(identity)
            }
            Err(e) => {
                self.tap = link.into_tap();
                Err(e)
            }
        }
    }

    /// Identifies and checks the sensor on `link`, synchronises the clocks and starts MD
    /// acquisition.
    fn set_up(&mut self, link: &mut Link) -> Result<SensorIdentity, DriverError> {
        self.parser.reset();
        let t = self.cfg.reply_timeout;
        let errs = &mut self.setup_errors;
        let p = &mut self.parser;
        link.request(p, &Command::qt(), t, errs)?;
        expect_ok("RS", &link.request(p, &Command::rs(), t, errs)?.reply)?;
        let vv = link.request(p, &Command::vv(), t, errs)?;
        expect_ok("VV", &vv.reply)?;
        let pp = link.request(p, &Command::pp(), t, errs)?;
        expect_ok("PP", &pp.reply)?;
        let params = SensorParams::parse(&pp.lines)?;
        params.check_against(&self.cfg.geometry, self.cfg.rate_hz)?;
        let ii = link.request(p, &Command::ii(), t, errs)?;
        expect_ok("II", &ii.reply)?;
        let identity = SensorIdentity {
            version: VersionInfo::parse(&vv.lines)?,
            status: SensorStatus::parse(&ii.lines)?,
            params,
        };
        self.sync_time(link)?;
        let req = ScanRequest {
            start_step: u16::try_from(identity.params.amin).unwrap_or(u16::MAX),
            end_step: u16::try_from(identity.params.amax).unwrap_or(u16::MAX),
            cluster: 1,
            interval: 0,
            count: 0,
        };
        let md = Command::md(req)?;
        let ack = link.request(&mut self.parser, &md, t, &mut self.setup_errors)?;
        expect_ok("MD", &ack.reply)?;
        self.request = RangeEcho::parse(CommandKind::Md, md.echo());
        self.last_scan_ns = now_ns();
        tracing::info!(addr = %self.cfg.addr, model = %identity.params.model, serial = %identity.version.serial, "lidar streaming");
        Ok(identity)
    }

    fn sync_time(&mut self, link: &mut Link) -> Result<(), DriverError> {
        let t = self.cfg.reply_timeout;
        let p = &mut self.parser;
        let errs = &mut self.setup_errors;
        let enter = link.request(p, &Command::tm(0)?, t, errs)?.reply;
        if !(enter.ok() || &enter.status == b"02") {
            return Err(status_error("TM", &enter.status));
        }
        let tm1 = Command::tm(1)?;
        let mut samples = [TmSample {
            host_send_ns: 0,
            host_recv_ns: 0,
            sensor_ms: 0,
        }; 16];
        let n = (self.cfg.tm_samples as usize).clamp(1, samples.len());
        for slot in samples.iter_mut().take(n) {
            let send = now_ns();
            let r = link.request(p, &tm1, t, errs)?.reply;
            let recv = now_ns();
            let Some(sensor_ms) = r.time_ms().filter(|_| r.ok()) else {
                return Err(status_error("TM", &r.status));
            };
            *slot = TmSample {
                host_send_ns: send,
                host_recv_ns: recv,
                sensor_ms,
            };
        }
        let leave = link.request(p, &Command::tm(2)?, t, errs)?.reply;
        if !(leave.ok() || &leave.status == b"03") {
            return Err(status_error("TM", &leave.status));
        }
        self.stamp.sync(samples.get(..n).unwrap_or(&[]));
        Ok(())
    }

    /// Stops the stream (QT, best effort) and closes the connection.
    pub fn disconnect(&mut self) {
        if let Some(mut link) = self.link.take() {
            let _ = link.send(&Command::qt());
            self.tap = link.into_tap();
        }
        self.request = None;
    }

    /// Reads once (waiting at most one period) and hands every complete sweep
    /// to `sink`; returns how many. An error ends the connection.
    pub fn poll(&mut self, sink: &mut dyn ScanSink) -> Result<usize, DriverError> {
        let result = self.poll_inner(sink);
        if result.is_err() {
            self.disconnect();
        }
        result
    }

    fn poll_inner(&mut self, sink: &mut dyn ScanSink) -> Result<usize, DriverError> {
        let Driver {
            link,
            parser,
            stamp,
            scan,
            stats,
            request,
            cfg,
            ..
        } = self;
        let (Some(link), Some(want)) = (link.as_mut(), request.as_ref()) else {
            return Err(DriverError::Closed);
        };
        link.fill()?;
        let rx_ns = now_ns();
        let mut delivered = 0;
        while let Some(ev) = link.next_event(parser) {
            match ev {
                Event::Scan(view) => {
                    let ok = view.reply.kind == CommandKind::Md
                        && view.request.same_request(want)
                        && &view.reply.status == b"99";
                    if !ok {
                        stats.dropped += 1;
                        continue;
                    }
                    let st = stamp.on_scan(view.timestamp_ms, rx_ns)?;
                    scan.fill_ranges(view.ranges_mm, &cfg.geometry);
                    scan.sweep_duration_ns =
                        (self.step_ns * view.ranges_mm.len().saturating_sub(1) as f64) as u64;
                    // The sensor stamps a sweep as it sends it, after its last
                    // beam: the first beam was one sweep earlier.
                    scan.stamp_ns = st.stamp_ns.saturating_sub(scan.sweep_duration_ns);
                    scan.sensor_counter_ms = view.timestamp_ms;
                    scan.sensor_time_ms = st.sensor_ms;
                    scan.receive_ns = rx_ns;
                    scan.seq = stats.scans;
                    stats.scans += 1;
                    delivered += 1;
                    self.last_scan_ns = rx_ns;
                    sink.scan(scan);
                }
                Event::Error(e) => {
                    stats.dropped += 1;
                    if matches!(e, ParseError::Checksum(_)) {
                        stats.checksum_errors += 1;
                    }
                }
                Event::Reply(r) if r.kind == CommandKind::Md && !r.ok() => {
                    return Err(status_error("MD", &r.status));
                }
                Event::Reply(_) | Event::Info { .. } => {}
            }
        }
        let silent_ns = rx_ns.saturating_sub(self.last_scan_ns);
        let limit_ns = cfg.period().as_nanos() as u64 * u64::from(cfg.stall_periods.max(1));
        if silent_ns > limit_ns {
            stats.stalls += 1;
            return Err(DriverError::Stall {
                silent_ms: silent_ns / 1_000_000,
            });
        }
        Ok(delivered)
    }

    /// Connects, streams into `sink` and reconnects after each loss (with
    /// backoff) until `stop` is set; returns the statistics then, or the first
    /// error retrying cannot help ([`DriverError::is_fatal`]).
    pub fn run(
        &mut self,
        sink: &mut dyn ScanSink,
        stop: &AtomicBool,
    ) -> Result<DriverStats, DriverError> {
        let mut reported = std::time::Instant::now();
        while !stop.load(Ordering::Relaxed) {
            if reported.elapsed() >= STATS_PERIOD {
                reported = std::time::Instant::now();
                sink.stats(&self.stats());
            }
            if let Err(e) = self.step(sink) {
                if e.is_fatal() {
                    tracing::error!("{e}");
                    self.disconnect();
                    return Err(e);
                }
                self.backoff(stop);
            }
        }
        self.disconnect();
        Ok(self.stats())
    }

    /// One step of [`Driver::run`]: connects if needed, else polls. Errors are
    /// reported to `sink` (and counted) before they are returned.
    pub fn step(&mut self, sink: &mut dyn ScanSink) -> Result<usize, DriverError> {
        let result = if self.is_connected() {
            self.poll(sink)
        } else {
            self.connect().map(|id| {
                sink.connected(&id);
                0
            })
        };
        match &result {
            Ok(n) if *n > 0 => self.failures = 0,
            Ok(_) => {}
            Err(e) => {
                if matches!(e, DriverError::SensorReset(_)) {
                    self.stats.sensor_resets += 1;
                }
                if !e.is_fatal() {
                    self.stats.reconnects += 1;
                }
                tracing::warn!(addr = %self.cfg.addr, "{e}");
                sink.lost(e);
            }
        }
        result
    }

    /// The delay before the next attempt: backoff_min · 2^failures, at most
    /// backoff_max.
    pub fn backoff_delay(&self) -> Duration {
        let factor = 1u32 << self.failures.min(16);
        (self.cfg.backoff_min * factor).min(self.cfg.backoff_max)
    }

    fn backoff(&mut self, stop: &AtomicBool) {
        let until = std::time::Instant::now() + self.backoff_delay();
        self.failures = self.failures.saturating_add(1);
        // Bounded by the delay; wakes every 10 ms to see `stop`.
        while std::time::Instant::now() < until && !stop.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

fn status_error(command: &'static str, status: &[u8; 2]) -> DriverError {
    DriverError::Status {
        command,
        status: String::from_utf8_lossy(status).into_owned(),
    }
}

fn expect_ok(command: &'static str, r: &crate::scip::Reply) -> Result<(), DriverError> {
    if r.ok() {
        Ok(())
    } else {
        Err(status_error(command, &r.status))
    }
}

#[cfg(test)]
mod tests;
