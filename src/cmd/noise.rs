//! `tunnel noise`: measures the platform noise a task on this machine sees — how often a busy
//! thread is held off the CPU and how much of that is charged to its CPU time (see
//! `tunnel_timing::noise`) — under the executive's real-time setup, to qualify a companion
//! board or a bench VM before flights and certification runs.

use anyhow::{Context, Result};
use tunnel_timing::noise::{NoiseConfig, measure};
use tunnel_timing::rt::RtConfig;

/// Arguments of `tunnel noise`.
#[derive(Debug, clap::Args)]
pub struct NoiseArgs {
    /// Run time, s.
    #[arg(long, default_value_t = 30.0)]
    pub duration: f64,
    /// Spinning per 60 Hz frame, ms (the rest of the 16.7 ms frame is slept).
    #[arg(long, default_value_t = 2.0)]
    pub busy_ms: f64,
    /// SCHED_FIFO priority (the executive's default bench setting is 80).
    #[arg(long)]
    pub priority: Option<u8>,
    /// Pin to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Write the figures as JSON here.
    #[arg(long)]
    pub report: Option<std::path::PathBuf>,
}

/// Thresholds reported, µs.
const THRESHOLDS_US: [u64; 5] = [50, 100, 200, 500, 1000];

/// Runs `tunnel noise`.
pub fn run(a: &NoiseArgs) -> Result<()> {
    let ms = |v: f64, name: &str| -> Result<u64> {
        anyhow::ensure!(
            v.is_finite() && v > 0.0,
            "--{name} must be a positive number"
        );
        Ok((v * 1e6) as u64)
    };
    let cfg = NoiseConfig {
        duration_ns: ms(a.duration * 1e3, "duration")?,
        busy_ns: ms(a.busy_ms, "busy-ms")?,
        period_ns: 16_666_667,
        threshold_ns: 20_000,
    };
    anyhow::ensure!(
        cfg.busy_ns <= cfg.period_ns,
        "--busy-ms must be at most one 60 Hz frame (16.7 ms)"
    );
    let rt = tunnel_timing::rt::apply(&RtConfig {
        priority: a.priority,
        cpu: a.cpu,
        mlockall: true,
        required: false,
    })?;
    for w in &rt.warnings {
        tracing::warn!("real-time setup: {w}");
    }
    let r = measure(&cfg).context("measuring platform noise")?;
    println!(
        "platform noise on CPUs {:?} ({} priority {}), {:.1} s busy of {:.0} s, kernel {}:",
        rt.cpus,
        rt.policy,
        rt.priority,
        r.busy_ns as f64 * 1e-9,
        a.duration,
        rt.kernel_release
    );
    println!(
        "{:>10} {:>22} {:>26}",
        "longer than", "interruptions / busy s", "charged to the thread / busy s"
    );
    let mut rows = Vec::new();
    for us in THRESHOLDS_US {
        let (wall, charged) = r.rate_above_us(us);
        println!("{:>8} µs {wall:>22.2} {charged:>26.2}", us);
        rows.push(serde_json::json!({"above_us": us, "interruptions_per_busy_s": wall, "charged_per_busy_s": charged}));
    }
    let max_us = |h: &tunnel_timing::LatencyHistogram| h.max_ns() as f64 * 1e-3;
    println!(
        "longest interruption {:.0} µs; most charged to the thread at once {:.0} µs",
        max_us(&r.interruptions),
        max_us(&r.charged)
    );
    if let Some(path) = &a.report {
        let json = serde_json::json!({
            "busy_s": r.busy_ns as f64 * 1e-9,
            "duration_s": a.duration,
            "cpus": rt.cpus,
            "policy": rt.policy,
            "priority": rt.priority,
            "kernel": rt.kernel_release,
            "rates": rows,
            "max_interruption_us": max_us(&r.interruptions),
            "max_charged_us": max_us(&r.charged),
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
