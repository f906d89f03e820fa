//! `tunnel noise`: measures the platform noise a task on this machine sees — how often a busy
//! thread is held off the CPU and how much of that is charged to its CPU time (see
//! `tunnel_timing::noise`) — under the executive's real-time setup, to qualify a companion
//! board or a bench VM before flights and certification runs.

use anyhow::{Context, Result};
use tunnel_timing::noise::{NoiseConfig, measure_until};
use tunnel_timing::noise_report::NoiseFile;
use tunnel_timing::rt::RtConfig;
use tunnel_timing::signals;
use tunnel_timing::tracefs::{self, Attribution, IrqTrace, attribute};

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
    /// Record the guest kernel's interrupt handlers on `--cpu` (tracefs, root) and show how
    /// much of each of the longest charged interruptions they account for.
    #[arg(long, requires = "cpu")]
    pub trace_irqs: bool,
}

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
    // A measurement under other conditions than asked would mislead: the
    // asked priority and CPU must exist (privilege is still only warned of).
    if let Some(p) = a.priority {
        anyhow::ensure!(
            (1..=99).contains(&p),
            "--priority {p}: SCHED_FIFO priorities are 1..=99"
        );
    }
    if let Some(c) = a.cpu {
        let online = std::thread::available_parallelism().map_or(1, |n| n.get());
        anyhow::ensure!(
            c < online,
            "--cpu {c}: this machine has {online} CPUs, 0 to {}",
            online.saturating_sub(1)
        );
    }
    super::outputs::check_files(&[("--report", a.report.as_deref())])?;
    signals::install_termination_handler();
    let rt = tunnel_timing::rt::apply(&RtConfig {
        priority: a.priority,
        cpu: a.cpu,
        mlockall: true,
        required: false,
    })?;
    for w in &rt.warnings {
        tracing::warn!("real-time setup: {w}");
    }
    let trace = match (a.trace_irqs, a.cpu) {
        (true, Some(cpu)) => Some(IrqTrace::start(cpu)?),
        _ => None,
    };
    let report =
        measure_until(&cfg, signals::termination_requested).context("measuring platform noise")?;
    let attribution = match trace {
        Some(t) => {
            let (handlers, lost) = t.finish()?;
            if lost > 0 {
                tracing::warn!(
                    "the trace buffer lost {lost} events: the earliest interruptions may show \
                     less guest interrupt time than they had (raise {}/buffer_size_kb)",
                    tracefs::TRACEFS
                );
            }
            Some(attribute(report.longest.as_slice(), &handlers))
        }
        None => None,
    };
    // Tracing is restored by now; a signal ends the run without figures.
    anyhow::ensure!(
        !signals::termination_requested(),
        "stopped by a signal before the end of the run"
    );
    let f = report.figures();
    println!(
        "platform noise on CPUs {:?} ({} priority {}), {:.1} s busy of {:.0} s, kernel {}:",
        rt.cpus, rt.policy, rt.priority, f.busy_s, a.duration, rt.kernel_release
    );
    println!(
        "{:>10} {:>22} {:>26}",
        "longer than", "interruptions / busy s", "charged to the thread / busy s"
    );
    for r in &f.rates {
        println!(
            "{:>8} µs {:>22.2} {:>26.2}",
            r.above_us, r.interruptions_per_busy_s, r.charged_per_busy_s
        );
    }
    println!(
        "longest interruption {:.0} µs; most charged to the thread at once {:.0} µs",
        f.max_interruption_us, f.max_charged_us
    );
    if let Some(att) = &attribution {
        print_attribution(att);
    }
    if let Some(path) = &a.report {
        let json = NoiseFile {
            duration_s: a.duration,
            cpus: rt.cpus.clone(),
            policy: rt.policy.clone(),
            priority: rt.priority,
            kernel: rt.kernel_release.clone(),
            figures: f,
            attribution,
        };
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn print_attribution(att: &[Attribution]) {
    let charged: u64 = att.iter().map(|a| a.interruption.charged_ns).sum();
    let guest: u64 = att
        .iter()
        .map(|a| a.guest_irq_ns.min(a.interruption.charged_ns))
        .sum();
    println!(
        "the {} most charged interruptions: {:.0} µs charged, of which guest interrupt handlers ran {:.0} µs ({:.0} %)",
        att.len(),
        charged as f64 * 1e-3,
        guest as f64 * 1e-3,
        if charged > 0 {
            100.0 * guest as f64 / charged as f64
        } else {
            0.0
        }
    );
    println!(
        "{:>10} {:>10} {:>12}  handlers inside",
        "wall µs", "charged µs", "guest irq µs"
    );
    for a in att.iter().take(10) {
        let i = &a.interruption;
        println!(
            "{:>10.0} {:>10.0} {:>12.0}  {}",
            i.wall_ns as f64 * 1e-3,
            i.charged_ns as f64 * 1e-3,
            a.guest_irq_ns as f64 * 1e-3,
            if a.handlers.is_empty() {
                "none".to_string()
            } else {
                a.handlers.join(" ")
            }
        );
    }
}
