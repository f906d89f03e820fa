//! `--markdown FILE.md`: the certification report for a reviewer — verdict,
//! conditions (kernel, real-time setup obtained and what was not applied,
//! load), the measured distributions, the tasks against their budgets, the
//! comparison with cyclictest and every check.

use super::report::CertifyReport;
use std::fmt::Write;
use tunnel_timing::PercentilesUs;
use tunnel_timing::StepStatus;

fn step(s: &StepStatus) -> String {
    match s {
        StepStatus::NotRequested => "not requested".into(),
        StepStatus::Applied => "applied".into(),
        StepStatus::Failed { reason } => format!("**NOT APPLIED**: {reason}"),
    }
}

fn row(out: &mut String, name: &str, p: &PercentilesUs) {
    let _ = writeln!(
        out,
        "| {name} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
        p.count, p.mean, p.p50, p.p99, p.p999, p.p9999, p.max
    );
}

/// Renders the report as Markdown, one section after the other.
pub fn render(r: &CertifyReport) -> String {
    let mut o = String::new();
    for section in [
        verdict,
        conditions,
        circumstances,
        distributions,
        tasks,
        os_floor,
        recording,
        platform_noise,
        evidence_files,
    ] {
        section(&mut o, r);
    }
    o
}

/// The title, the run in one line and every check.
fn verdict(o: &mut String, r: &CertifyReport) {
    let verdict = r.verdict.name();
    let _ = writeln!(o, "# Jitter and latency certification: {verdict}\n");
    let _ = writeln!(
        o,
        "{} frames at {} Hz over {:.1} s (asked {} s), estimator `{}`, plant scenario `{}`.\n",
        r.frames, r.rate_hz, r.duration_s, r.requested_duration_s, r.estimator, r.plant.scenario
    );
    let _ = writeln!(o, "## Verdict\n");
    let _ = writeln!(o, "| check | value | limit | result |\n|---|---:|---:|---|");
    for c in &r.checks {
        let _ = writeln!(
            o,
            "| {} | {:.3} | {:.3} | {} |",
            c.name,
            c.value,
            c.limit,
            if c.pass { "pass" } else { "**FAIL**" }
        );
    }
    for s in &r.skipped {
        let how = if s.by_request {
            "skipped by request"
        } else {
            "**not run: the verdict is INCOMPLETE**"
        };
        let _ = writeln!(o, "| {} | — | — | {how} ({}) |", s.check, s.why);
    }
    let _ = writeln!(
        o,
        "\nDeadline misses {}, cycle slips {}, budget overruns {} (of which frames over the {} µs frame budget: {}); task stalls {} (wall time over budget, CPU time within: not a failure).\n",
        r.deadline_misses, r.cycle_slips, r.overruns, r.frame_budget_us, r.frame_overruns, r.stalls
    );
}

/// The kernel and the real-time setup obtained, with what could not be applied.
fn conditions(o: &mut String, r: &CertifyReport) {
    let rt = &r.rt;
    let _ = writeln!(o, "## Conditions\n");
    let _ = writeln!(
        o,
        "- kernel `{}` (`{}`), PREEMPT_RT: {}",
        rt.kernel_release,
        rt.kernel_version,
        if rt.preempt_rt { "yes" } else { "no" }
    );
    let _ = writeln!(
        o,
        "- scheduling obtained: {} priority {} (asked {}); {}",
        rt.policy,
        rt.priority,
        rt.requested_priority
            .map_or("none".into(), |p| p.to_string()),
        step(&rt.scheduling)
    );
    let _ = writeln!(
        o,
        "- affinity: CPUs {:?} of {} online; {}",
        rt.cpus,
        rt.cpus_online,
        step(&rt.affinity)
    );
    let _ = writeln!(o, "- mlockall: {}; {}", rt.mlockall, step(&rt.memory_lock));
    let _ = writeln!(
        o,
        "- timer slack: {} ns; {}",
        rt.timer_slack_ns.map_or("?".into(), |n| n.to_string()),
        step(&rt.timer_slack)
    );
    if rt.not_applied.is_empty() {
        let _ = writeln!(o, "- every real-time step asked for was applied");
    } else {
        for n in &rt.not_applied {
            let _ = writeln!(o, "- **could not apply {}**: {}", n.step, n.reason);
        }
    }
}

/// The background load, the frame phase against the scans and the plant.
fn circumstances(o: &mut String, r: &CertifyReport) {
    let l = &r.load;
    let _ = writeln!(
        o,
        "- background load: {:?} by {} ({} worker(s) on CPUs {:?}){}",
        l.kind,
        l.tool,
        l.workers,
        l.cpus,
        l.command
            .as_ref()
            .map_or(String::new(), |c| format!(", `{c}`"))
    );
    let _ = writeln!(
        o,
        "- frame phase: align_to_scan = {}, offset {} µs; release − scan stamp (mod period) p50 {:.1} µs, on phase in {:.1} % of frames with a fresh scan",
        r.frame_phase.align_to_scan,
        r.frame_phase.scan_phase_offset_us,
        r.frame_phase.release_phase_us.p50,
        100.0 * r.frame_phase.on_phase_fraction
    );
    let _ = writeln!(
        o,
        "- frames with a fresh scan: {} of {}; plant ({} priority {}) {}",
        r.fresh_scan_frames,
        r.frames,
        r.plant.policy,
        r.plant.priority,
        if r.plant.ended_early {
            format!("ENDED EARLY ({})", r.plant.status)
        } else {
            "ran throughout".into()
        }
    );
}

/// The measured distributions and the consumer's IPC counts.
fn distributions(o: &mut String, r: &CertifyReport) {
    let _ = writeln!(o, "\n## Distributions (µs)\n");
    let _ = writeln!(
        o,
        "| quantity | n | mean | p50 | p99 | p99.9 | p99.99 | max |\n|---|---:|---:|---:|---:|---:|---:|---:|"
    );
    row(o, "release jitter", &r.release_jitter_us);
    row(o, "frame time", &r.frame_time_us);
    row(o, "scan age at use", &r.scan_age_us);
    row(o, "processing latency", &r.processing_latency_us);
    row(o, "IPC latency", &r.ipc_latency_us);
    let _ = writeln!(
        o,
        "\nIPC: {} commands timed, {} missed (a newer one was already on the board), {} spurious wake-ups.",
        r.ipc.timed, r.ipc.missed, r.ipc.spurious_wakeups
    );
}

/// The tasks against their budgets.
fn tasks(o: &mut String, r: &CertifyReport) {
    let _ = writeln!(o, "\n## Tasks (µs)\n");
    let _ = writeln!(
        o,
        "Budgets bound each task's CPU time (execution time). Percentiles are wall time (response time). An overrun is CPU time over budget; a stall is wall time over budget with CPU time within (the platform kept the task from running), shown as evidence, not a failure.\n"
    );
    let _ = writeln!(
        o,
        "| task | budget | runs | p50 | p99 | p99.9 | p99.99 | max | cpu max | overruns | stalls | result |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"
    );
    for t in &r.tasks {
        let p = &t.time_us;
        let _ = writeln!(
            o,
            "| {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {} | {} |",
            t.name,
            t.budget_us,
            p.count,
            p.p50,
            p.p99,
            p.p999,
            p.p9999,
            p.max,
            t.cpu_max_us,
            t.overruns,
            t.stalls,
            if t.pass { "pass" } else { "**FAIL**" }
        );
    }
}

/// cyclictest under the same conditions, and our jitter against it.
fn os_floor(o: &mut String, r: &CertifyReport) {
    let _ = writeln!(o, "\n## OS floor (cyclictest)\n");
    match (&r.cyclictest, &r.jitter_vs_cyclictest) {
        (Some(c), Some(q)) => {
            let _ = writeln!(
                o,
                "`{}` — {} at priority {}, {} loops: min {:.0} µs, avg {:.1} µs, max {:.0} µs.\n",
                c.command, c.policy, c.priority, c.cycles, c.min_us, c.avg_us, c.max_us
            );
            let _ = writeln!(
                o,
                "Our release jitter: avg {:.1} µs = **{:.2}×** cyclictest's avg, max {:.0} µs = **{:.2}×** cyclictest's max.",
                r.release_jitter_us.mean, q.avg_ratio, r.release_jitter_us.max, q.max_ratio
            );
        }
        _ => {
            let _ = writeln!(
                o,
                "not run: {}",
                r.cyclictest_note.as_deref().unwrap_or("unknown reason")
            );
        }
    }
}

/// The platform noise measured under the same load.
fn platform_noise(o: &mut String, r: &CertifyReport) {
    let _ = writeln!(o, "\n## Platform noise (`tunnel noise`)\n");
    match &r.platform_noise {
        Some(n) => {
            let _ = writeln!(
                o,
                "A thread at the executive's priority on its CPU, spinning 2 ms of every 60 Hz frame under the same load ({:.1} s busy): how often it was held off the CPU, and how often that time was charged to its own CPU time (what a task's CPU-time budget cannot tell from the task's work).\n",
                n.busy_s
            );
            let _ = writeln!(
                o,
                "| longer than | interruptions / busy s | charged to the thread / busy s |\n|---:|---:|---:|"
            );
            for q in &n.rates {
                let _ = writeln!(
                    o,
                    "| {} µs | {:.2} | {:.2} |",
                    q.above_us, q.interruptions_per_busy_s, q.charged_per_busy_s
                );
            }
            let _ = writeln!(
                o,
                "\nLongest interruption {:.0} µs; most charged at once {:.0} µs.",
                n.max_interruption_us, n.max_charged_us
            );
        }
        None => {
            let _ = writeln!(
                o,
                "not run: {}",
                r.platform_noise_note.as_deref().unwrap_or("unknown reason")
            );
        }
    }
}

/// The flight recorder's cost, when `--record` was given.
fn recording(o: &mut String, r: &CertifyReport) {
    let Some(c) = &r.recording else { return };
    let _ = writeln!(
        o,
        "\n## Flight recorder (`--record`)\n\nFrames in alternate blocks of {} with and without the recorder, in this run; {} frames dropped by a full queue.\n",
        c.block_frames, c.dropped_frames
    );
    let _ = writeln!(
        o,
        "| frame time | frames | mean µs | p50 µs | p99 µs | p99.9 µs | p99.99 µs | max µs |\n|---|---:|---:|---:|---:|---:|---:|---:|"
    );
    row(o, "recorded", &c.recorded_frame_time_us);
    row(o, "not recorded", &c.unrecorded_frame_time_us);
    let _ = writeln!(
        o,
        "\np99.9 recorded / not recorded: {:.3}; p50: {:.3}.",
        c.p999_ratio, c.p50_ratio
    );
}

/// The plot and interval logs written.
fn evidence_files(o: &mut String, r: &CertifyReport) {
    if !r.files.hlog.is_empty() || r.files.plot.is_some() {
        let _ = writeln!(o, "\n## Evidence files\n");
        if let Some(p) = &r.files.plot {
            let _ = writeln!(o, "- percentile plot: `{p}`");
        }
        for h in &r.files.hlog {
            let _ = writeln!(o, "- interval log: `{h}`");
        }
    }
}
