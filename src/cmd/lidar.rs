//! `tunnel lidar`: the driver process of one Hokuyo SCIP 2.0 LiDAR. It checks
//! the sensor against the configured mount (`[lidar.top]` or
//! `[lidar.bottom]`), streams its sweeps and publishes each, stamped on this
//! host's CLOCK_MONOTONIC, on the mount's own service as that service's only
//! writer; its health goes out once a second on `{prefix}/scan/{mount}/stats`
//! and into its log.

use anyhow::{Context, Result, bail};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;
use tunnel_ipc::{Bus, LidarDriverStats, LidarGeometry, LidarSample, Mount, Zeroed};
use tunnel_lidar::driver::{DecodedScan, Driver, DriverConfig, DriverError, DriverStats, ScanSink};
use tunnel_recorder::wire::WireInfo;
use tunnel_timing::{HistogramBounds, LatencyHistogram, now_ns, signals, thread_cpu_ns};

/// Arguments of `tunnel lidar`.
#[derive(Debug, clap::Args)]
pub struct LidarArgs {
    /// The sensor's address (each UST-10LX has its own IP).
    #[arg(long, default_value = "192.168.0.10:10940")]
    pub addr: String,
    /// Which LiDAR this is: its mount in the configuration and its service.
    #[arg(long)]
    pub mount: Mount,
    /// Configuration file (TOML): `[lidar.<mount>]` and `[ipc]`; defaults apply without it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override `ipc.prefix`.
    #[arg(long)]
    pub prefix: Option<String>,
    /// Record every byte read from and written to the sensor here (MCAP, `wire/rx` and
    /// `wire/tx`, encoding `scip2.0`).
    #[arg(long)]
    pub record: Option<PathBuf>,
}

/// Publishes each verified sweep in a loaned sample, and the statistics.
struct Publish {
    mount: Mount,
    geometry: LidarGeometry,
    sweeps: Publisher<ipc::Service, LidarSample, ()>,
    stats: Publisher<ipc::Service, LidarDriverStats, ()>,
    send_errors: u64,
    /// The sweep's last bytes read → its sample sent, ns.
    latency: LatencyHistogram,
}

impl ScanSink for Publish {
    fn scan(&mut self, scan: &DecodedScan) {
        let Ok(mut loan) = self.sweeps.loan_uninit() else {
            self.send_errors += 1;
            return;
        };
        let sample = LidarSample::zeroed_in_place(loan.payload_mut());
        sample.seq = scan.seq;
        sample.sweep_ns = scan.sweep_duration_ns;
        sample.scan.stamp_ns = scan.stamp_ns;
        sample.scan.geometry = self.geometry;
        let n = scan.ranges().len().min(sample.scan.ranges_m.len());
        sample.scan.ranges_m[..n].copy_from_slice(&scan.ranges()[..n]);
        // SAFETY: zeroed, then filled.
        let loan = unsafe { loan.assume_init() };
        if loan.send().is_err() {
            self.send_errors += 1;
        }
        self.latency
            .record(now_ns().saturating_sub(scan.receive_ns));
    }

    fn connected(&mut self, sensor: &tunnel_lidar::driver::SensorIdentity) {
        tracing::info!(
            lidar = self.mount.name(),
            "sensor streaming: {:?}",
            sensor.version
        );
    }

    fn lost(&mut self, error: &DriverError) {
        tracing::warn!(lidar = self.mount.name(), "connection lost: {error}");
    }

    fn stats(&mut self, s: &DriverStats) {
        let mut out = LidarDriverStats::zeroed();
        out.stamp_ns = now_ns();
        out.scans = s.scans;
        out.dropped = s.dropped;
        out.checksum_errors = s.checksum_errors;
        out.reconnects = s.reconnects;
        out.sensor_resets = s.sensor_resets;
        out.stamp_offset_ns = s.stamp_offset_ns;
        out.latency_ns = s.latency_ns;
        out.connected = u8::from(s.connected);
        if self.stats.send_copy(out).is_err() {
            self.send_errors += 1;
        }
        tracing::info!(
            lidar = self.mount.name(),
            scans = s.scans,
            dropped = s.dropped,
            checksum_errors = s.checksum_errors,
            reconnects = s.reconnects,
            stamp_offset_ns = s.stamp_offset_ns,
            "driver statistics"
        );
    }
}

fn resolve(addr: &str) -> Result<SocketAddr> {
    addr.to_socket_addrs()
        .with_context(|| format!("--addr {addr:?} is not HOST:PORT"))?
        .next()
        .with_context(|| format!("--addr {addr:?} resolves to no address"))
}

/// Runs the driver until SIGINT/SIGTERM, or a sensor that contradicts the mount.
pub fn run(args: &LidarArgs) -> Result<()> {
    signals::install_termination_handler();
    let cfg = super::exec::config_with_prefix(args.config.as_deref(), args.prefix.as_deref())?;
    cfg.validate()?;
    super::outputs::check_files(&[("--record", args.record.as_deref())])?;
    let addr = resolve(&args.addr)?;
    let mount = match args.mount {
        Mount::Top => cfg.lidar.top,
        Mount::Bottom => cfg.lidar.bottom,
    };
    let node = format!("tunnel-lidar-{}", args.mount);
    let bus = Bus::<ipc::Service>::open_at(&node, &cfg.ipc.prefix, cfg.ipc.root_path.as_deref())?;
    let mut sink = Publish {
        mount: args.mount,
        geometry: mount.geometry(),
        sweeps: bus.publisher(&args.mount.topic())?,
        stats: bus.publisher(&args.mount.stats_topic())?,
        send_errors: 0,
        latency: LatencyHistogram::new(HistogramBounds::default())?,
    };
    let driver_cfg = DriverConfig::new(addr, mount.geometry(), f64::from(mount.rate_hz));
    let mut driver = Driver::new(driver_cfg)?;
    let info = WireInfo::new(
        &format!("tunnel lidar {}", args.mount),
        &args.addr,
        "scip2.0",
    );
    let recorder = match super::wire_record::start(args.record.as_deref(), &info)? {
        Some((tap, recorder)) => {
            driver = driver.with_wire_tap(tap);
            Some(recorder)
        }
        None => None,
    };
    let cpu_start_ns = thread_cpu_ns();
    let stats = driver.run(&mut sink, signals::stop_flag());
    let cpu_ns = thread_cpu_ns().saturating_sub(cpu_start_ns);
    let who = format!("lidar {}", args.mount);
    super::wire_record::finish(recorder, &who, driver.wire_dropped())?;
    match stats {
        Ok(s) => {
            let l = sink.latency.summary();
            eprintln!(
                "lidar {}: {} sweeps, {} dropped, {} checksum errors, {} reconnects, {} not published",
                args.mount, s.scans, s.dropped, s.checksum_errors, s.reconnects, sink.send_errors
            );
            if s.scans > 0 {
                eprintln!(
                    "lidar {}: last byte read → sample sent p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs; CPU {:.1} µs per sweep",
                    args.mount,
                    l.p50,
                    l.p99,
                    l.max,
                    cpu_ns as f64 * 1e-3 / s.scans as f64
                );
            }
            Ok(())
        }
        Err(e) => bail!("lidar {} at {addr}: {e}", args.mount),
    }
}
