//! `tunnel preflight`: checks the board before a flight, with the executive's
//! configuration — each check on one line, PASS or FAIL (WARN for a recommended
//! one), with what it found and, when it fails, the fix; exit status 1 when a
//! required check fails.
//!
//! Required: the PREEMPT_RT kernel, SCHED_FIFO at `rt.priority` and `mlockall`
//! obtainable, the weights' hash against their manifest (when the CNN flies), both
//! LiDARs and the autopilot reachable. Recommended: `rt.cpu` isolated with no device
//! interrupt delivered to it, the CPU's own clock source, and `tunnel noise` on the
//! executive's CPU. Run it as the executive's service runs (user, capabilities and
//! limits), e.g. with the packaged `tunnel-preflight.service`.

use anyhow::Result;
use std::path::PathBuf;

use super::preflight_checks::{self as check, Outcome};

/// Arguments of `tunnel preflight`.
#[derive(Debug, clap::Args)]
pub struct PreflightArgs {
    /// The executive's configuration file (TOML); defaults apply without it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The top LiDAR's HOST:PORT (default: $TUNNEL_LIDAR_TOP, as in /etc/default/tunnel).
    #[arg(long)]
    pub lidar_top: Option<String>,
    /// The bottom LiDAR's HOST:PORT (default: $TUNNEL_LIDAR_BOTTOM).
    #[arg(long)]
    pub lidar_bottom: Option<String>,
    /// The autopilot's MAVLink URL, as `tunnel bridge --fc` (default: $TUNNEL_FC).
    #[arg(long)]
    pub fc: Option<String>,
    /// How long `tunnel noise` runs on the executive's CPU, s.
    #[arg(long, default_value_t = 3.0)]
    pub noise_s: f64,
}

/// One check's name, whether it is required, and its outcome.
struct Line {
    name: &'static str,
    required: bool,
    outcome: Outcome,
}

/// Runs `tunnel preflight`; an error when a required check fails.
pub fn run(a: &PreflightArgs) -> Result<()> {
    anyhow::ensure!(
        a.noise_s.is_finite() && a.noise_s > 0.0 && a.noise_s <= 600.0,
        "--noise-s must be within (0, 600]"
    );
    let cfg = match &a.config {
        Some(p) => tunnel_executive::config::Config::from_file(p)?,
        None => tunnel_executive::config::Config::default(),
    };
    cfg.validate()?;
    let env = |arg: &Option<String>, var: &str| arg.clone().or_else(|| std::env::var(var).ok());
    let (top, bottom) = (
        env(&a.lidar_top, "TUNNEL_LIDAR_TOP"),
        env(&a.lidar_bottom, "TUNNEL_LIDAR_BOTTOM"),
    );
    let fc = env(&a.fc, "TUNNEL_FC");
    let lines = [
        Line {
            name: "kernel",
            required: true,
            outcome: check::kernel(),
        },
        Line {
            name: "isolated-cpu",
            required: false,
            outcome: check::isolated_cpu(&cfg),
        },
        Line {
            name: "irq-affinity",
            required: false,
            outcome: check::irq_affinity(&cfg),
        },
        Line {
            name: "rt-priority",
            required: true,
            outcome: check::rt_priority(&cfg),
        },
        Line {
            name: "memlock",
            required: true,
            outcome: check::memlock(&cfg),
        },
        Line {
            name: "clock-source",
            required: false,
            outcome: check::clock_source(),
        },
        Line {
            name: "weights",
            required: cfg.estimator.uses_cnn(),
            outcome: check::weights(&cfg),
        },
        Line {
            name: "lidar-top",
            required: true,
            outcome: check::lidar(top.as_deref(), "top"),
        },
        Line {
            name: "lidar-bottom",
            required: true,
            outcome: check::lidar(bottom.as_deref(), "bottom"),
        },
        Line {
            name: "autopilot",
            required: true,
            outcome: check::autopilot(fc.as_deref()),
        },
        Line {
            name: "bus-root",
            required: true,
            outcome: check::bus_root(&cfg),
        },
        Line {
            name: "noise",
            required: false,
            outcome: check::noise(&cfg, a.noise_s),
        },
    ];
    let mut failed = Vec::new();
    for l in &lines {
        let (status, kind) = match (l.outcome.pass, l.required) {
            (true, r) => ("PASS", if r { "required" } else { "recommended" }),
            (false, true) => ("FAIL", "required"),
            (false, false) => ("WARN", "recommended"),
        };
        println!("{status} {:<13} {kind:<11} {}", l.name, l.outcome.detail);
        if !l.outcome.pass {
            println!("     {:<13} {:<11} fix: {}", "", "", l.outcome.fix);
        }
        if status == "FAIL" {
            failed.push(l.name);
        }
    }
    anyhow::ensure!(
        failed.is_empty(),
        "preflight: required checks failed: {}",
        failed.join(", ")
    );
    println!("preflight: every required check passed");
    Ok(())
}
