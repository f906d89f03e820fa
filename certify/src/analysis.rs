//! From the executive's frame records and the consumer's samples to the
//! report: one time series per measured quantity, their percentiles, the
//! counters (deadline misses, cycle slips, overruns, stalls) and the checks
//! behind the overall `pass`.
//!
//! A task's budget bounds its CPU time: an execution over it is an overrun
//! and fails the "task executions over budget" check. An execution whose
//! wall time exceeded the budget with its CPU time within is a stall (the
//! platform kept the task from running): shown per task, never a check.
//! Deadlines, the frame budget and the latencies stay wall-clock.

use super::consumer::ConsumerOutput;
use super::cyclictest::CyclictestReport;
use super::error::{CertifyError, Result};
use super::exec_child::ExecOutput;
use super::load::LoadReport;
use super::report::{
    CertifyReport, Check, Files, FramePhase, IpcCounts, JitterRatios, PlantReport, RecordingCost,
    RtSection, Skipped, Verdict,
};
use tunnel_executive::FrameRecord;
use tunnel_timing::{
    HistogramBounds, LatencyHistogram, NS_PER_US, PercentilesUs, TaskSummary, verdict,
};

/// The limits a run is judged against (issue 6's goals by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Criteria {
    /// Largest frame time p99.9, µs.
    pub frame_time_p999_us: f64,
    /// Largest processing latency p99.9, µs.
    pub processing_p999_us: f64,
    /// Largest ratio of our release jitter (average and max) to cyclictest's.
    pub jitter_ratio: f64,
    /// Largest fraction of frames without a fresh scan.
    pub max_stale_fraction: f64,
}

impl Default for Criteria {
    fn default() -> Self {
        Self {
            frame_time_p999_us: 1000.0,
            processing_p999_us: 1500.0,
            jitter_ratio: 1.5,
            max_stale_fraction: 0.1,
        }
    }
}

/// One measured quantity: `(at_ns, value_ns)` per sample, in time order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Series {
    /// Name, also the `.hlog` file name and tag (`release_jitter`, `task_fusion`, ...).
    pub name: String,
    /// What it is, for comments and legends.
    pub label: String,
    /// Samples: CLOCK_MONOTONIC time of the sample and its value, ns.
    pub samples: Vec<(u64, u64)>,
}

impl Series {
    /// The samples as a histogram (values in ns).
    pub fn histogram(&self) -> Result<LatencyHistogram> {
        let mut h = LatencyHistogram::new(HistogramBounds::default())?;
        for &(_, v) in &self.samples {
            h.record(v);
        }
        Ok(h)
    }

    /// Percentiles in µs.
    pub fn percentiles(&self) -> Result<PercentilesUs> {
        Ok(self.histogram()?.summary())
    }
}

/// Every quantity of a run as a time series: release jitter, frame time, scan
/// age, processing latency, IPC latency, then one per task.
pub fn series(exec: &ExecOutput, consumer: &ConsumerOutput) -> Vec<Series> {
    let r = &exec.records;
    let mk = |name: &str, label: &str, samples: Vec<(u64, u64)>| Series {
        name: name.into(),
        label: label.into(),
        samples,
    };
    let mut out = vec![
        mk(
            "release_jitter",
            "release jitter (actual start - scheduled release)",
            r.iter()
                .map(|f| (f.scheduled_ns, f.actual_ns.saturating_sub(f.scheduled_ns)))
                .collect(),
        ),
        mk(
            "frame_time",
            "frame time (receive, tasks, publish)",
            r.iter().map(|f| (f.actual_ns, f.frame_time_ns)).collect(),
        ),
        mk(
            "scan_age",
            "scan age at use (scan stamp -> frame start)",
            r.iter()
                .filter_map(|f| f.scan_age_ns.map(|a| (f.actual_ns, a)))
                .collect(),
        ),
        mk(
            "processing_latency",
            "processing latency (scan received -> command sent)",
            r.iter()
                .filter_map(|f| f.processing_ns.map(|p| (f.actual_ns, p)))
                .collect(),
        ),
        mk(
            "ipc_latency",
            "IPC latency (command sent -> received by the consumer)",
            consumer
                .samples
                .iter()
                .map(|s| (s.published_ns, s.latency_ns))
                .collect(),
        ),
    ];
    for (i, name) in exec.task_names.iter().enumerate() {
        out.push(mk(
            &format!("task_{name}"),
            &format!("task {name} wall time (start to end)"),
            r.iter()
                .filter_map(|f| {
                    f.task_ns
                        .get(i)
                        .copied()
                        .flatten()
                        .map(|t| (f.actual_ns, t))
                })
                .collect(),
        ));
    }
    out
}

/// One task's budget counters over a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BudgetCounts {
    /// Executions whose CPU time exceeded the budget.
    pub overruns: u64,
    /// Executions whose wall time exceeded the budget, CPU time within.
    pub stalls: u64,
    /// Largest CPU time of one execution, ns.
    pub cpu_max_ns: u64,
    /// Longest run of consecutive overrunning executions.
    pub max_consecutive_overruns: u32,
}

/// Counts the overruns and stalls of task `i` (table order) against
/// `budget_ns`. An execution recorded without its CPU time is judged on its
/// wall time (counted as an overrun when over budget, never as a stall).
pub fn budget_counts(records: &[FrameRecord], i: usize, budget_ns: u64) -> BudgetCounts {
    let mut c = BudgetCounts::default();
    let mut run = 0u32;
    for f in records {
        let Some(wall) = f.task_ns.get(i).copied().flatten() else {
            continue;
        };
        let cpu = f.task_cpu_ns.get(i).copied().flatten();
        c.cpu_max_ns = c.cpu_max_ns.max(cpu.unwrap_or(0));
        let cpu_or_wall = cpu.unwrap_or(wall);
        if verdict::overran(cpu_or_wall, budget_ns) {
            c.overruns += 1;
            run = run.saturating_add(1);
            c.max_consecutive_overruns = c.max_consecutive_overruns.max(run);
        } else {
            run = 0;
            c.stalls += u64::from(verdict::stalled(wall, cpu_or_wall, budget_ns));
        }
    }
    c
}

/// Everything the report is made of besides the frame records.
#[derive(Debug, Clone)]
pub struct RunContext {
    /// `--duration`, s.
    pub requested_duration_s: u64,
    /// Frame rate, Hz.
    pub rate_hz: f64,
    /// Frame budget, µs.
    pub frame_budget_us: u32,
    /// `frame.align_to_scan`.
    pub align_to_scan: bool,
    /// `frame.scan_phase_offset_us`.
    pub scan_phase_offset_us: u32,
    /// cyclictest's result, if it ran.
    pub cyclictest: Option<CyclictestReport>,
    /// Why it did not, if it did not.
    pub cyclictest_note: Option<String>,
    /// The OS floor was skipped because the user asked (`--skip-os-floor`).
    pub os_floor_skipped_by_request: bool,
    /// `tunnel noise` on the executive's CPU and priority after cyclictest, if it ran.
    pub platform_noise: Option<tunnel_timing::noise::NoiseFigures>,
    /// Why it did not, if it did not.
    pub platform_noise_note: Option<String>,
    /// The load.
    pub load: LoadReport,
    /// The plant.
    pub plant: PlantReport,
    /// Estimator flown.
    pub estimator: String,
    /// Limits.
    pub criteria: Criteria,
}

/// The checks against cyclictest, as a skipped entry names them.
pub const OS_FLOOR_CHECK: &str = "OS floor: release jitter / cyclictest (avg and max)";

fn check(name: &str, value: f64, limit: f64) -> Check {
    Check {
        name: name.into(),
        value,
        limit,
        pass: value <= limit,
    }
}

/// Builds the report (without its file list) from the run's data.
pub fn analyse(
    exec: &ExecOutput,
    consumer: &ConsumerOutput,
    series: &[Series],
    ctx: RunContext,
) -> Result<CertifyReport> {
    let recs = &exec.records;
    let period = exec.period_ns.max(1);
    let get = |name: &str| -> Result<PercentilesUs> {
        series
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| CertifyError::NoSeries(name.to_string()))?
            .percentiles()
    };
    let counts = FrameCounts::of(recs, period, ctx.frame_budget_us);
    let frames = recs.len() as u64 + exec.dropped_records;
    let tasks = task_summaries(exec, series)?;
    let task_overruns: u64 = tasks.iter().map(|t| t.overruns).sum();
    let stalls: u64 = tasks.iter().map(|t| t.stalls).sum();
    let release_jitter_us = get("release_jitter")?;
    let frame_time_us = get("frame_time")?;
    let processing_latency_us = get("processing_latency")?;
    let fresh_scan_frames = recs.iter().filter(|f| f.scan_stamp_ns.is_some()).count() as u64;
    let frame_phase = frame_phase(recs, period, &ctx, fresh_scan_frames)?;
    let jitter_vs_cyclictest = ctx.cyclictest.as_ref().map(|c| JitterRatios {
        avg_ratio: release_jitter_us.mean / c.avg_us.max(1.0),
        max_ratio: release_jitter_us.max / c.max_us.max(1.0),
    });
    let cr = &ctx.criteria;
    let mut checks = vec![
        check("deadline misses", counts.deadline_misses as f64, 0.0),
        check("cycle slips", counts.cycle_slips as f64, 0.0),
        check("task executions over budget", task_overruns as f64, 0.0),
        check(
            "frames over the frame budget",
            counts.frame_overruns as f64,
            0.0,
        ),
        check(
            "frame time p99.9 [us]",
            frame_time_us.p999,
            cr.frame_time_p999_us,
        ),
        check(
            "processing latency p99.9 [us]",
            processing_latency_us.p999,
            cr.processing_p999_us,
        ),
        check(
            "fraction of frames without a fresh scan",
            1.0 - fresh_scan_frames as f64 / frames.max(1) as f64,
            cr.max_stale_fraction,
        ),
        check(
            "plant ended early",
            f64::from(u8::from(ctx.plant.ended_early)),
            0.0,
        ),
    ];
    let mut skipped = Vec::new();
    match jitter_vs_cyclictest {
        Some(r) => checks.extend([
            check(
                "release jitter avg / cyclictest avg",
                r.avg_ratio,
                cr.jitter_ratio,
            ),
            check(
                "release jitter max / cyclictest max",
                r.max_ratio,
                cr.jitter_ratio,
            ),
        ]),
        None => skipped.push(Skipped {
            check: OS_FLOOR_CHECK.to_string(),
            why: ctx
                .cyclictest_note
                .clone()
                .unwrap_or_else(|| "cyclictest did not run".to_string()),
            by_request: ctx.os_floor_skipped_by_request,
        }),
    }
    let verdict = Verdict::of(&checks, &skipped);
    Ok(CertifyReport {
        duration_s: counts.duration_s,
        requested_duration_s: ctx.requested_duration_s,
        rate_hz: ctx.rate_hz,
        frames,
        expected_frames: (ctx.requested_duration_s as f64 * ctx.rate_hz).round() as u64,
        deadline_misses: counts.deadline_misses,
        cycle_slips: counts.cycle_slips,
        overruns: task_overruns + counts.frame_overruns,
        stalls,
        frame_budget_us: ctx.frame_budget_us,
        frame_overruns: counts.frame_overruns,
        release_jitter_us,
        frame_time_us,
        scan_age_us: get("scan_age")?,
        processing_latency_us,
        ipc_latency_us: get("ipc_latency")?,
        tasks,
        rt: RtSection::from_rt(&exec.rt),
        cyclictest: ctx.cyclictest,
        cyclictest_note: ctx.cyclictest_note,
        recording: recording_cost(recs, exec.summary.record_dropped_frames)?,
        platform_noise: ctx.platform_noise,
        platform_noise_note: ctx.platform_noise_note,
        jitter_vs_cyclictest,
        load: ctx.load,
        ipc: IpcCounts {
            timed: consumer.samples.len() as u64,
            missed: consumer.missed,
            spurious_wakeups: consumer.spurious_wakeups,
            wait_errors: consumer.wait_errors,
            consumer_rt: consumer.rt.clone(),
        },
        frame_phase,
        plant: ctx.plant,
        estimator: ctx.estimator,
        fresh_scan_frames,
        executive_summary: exec.summary.clone(),
        checks,
        skipped,
        verdict,
        pass: verdict == Verdict::Pass,
        files: Files::default(),
    })
}

/// What the frame records say of the frames' timing.
struct FrameCounts {
    /// From the first frame's release to the end of the last one's period, s.
    duration_s: f64,
    /// Frames that ended after their deadline.
    deadline_misses: u64,
    /// Periods released late enough to be skipped.
    cycle_slips: u64,
    /// Frames over the frame budget.
    frame_overruns: u64,
}

impl FrameCounts {
    fn of(recs: &[FrameRecord], period_ns: u64, frame_budget_us: u32) -> Self {
        let duration_s = match (recs.first(), recs.last()) {
            (Some(a), Some(b)) => (b.scheduled_ns + period_ns - a.scheduled_ns) as f64 * 1e-9,
            _ => 0.0,
        };
        let frame_budget_ns = u64::from(frame_budget_us) * NS_PER_US;
        Self {
            duration_s,
            deadline_misses: recs
                .iter()
                .filter(|f| {
                    verdict::deadline_missed(
                        f.scheduled_ns,
                        period_ns,
                        f.actual_ns + f.frame_time_ns,
                    )
                })
                .count() as u64,
            cycle_slips: recs.iter().map(|f| f.missed).sum(),
            frame_overruns: recs
                .iter()
                .filter(|f| f.frame_time_ns > frame_budget_ns)
                .count() as u64,
        }
    }
}

/// Each task's times, budget and overruns, from its series and the records.
fn task_summaries(exec: &ExecOutput, series: &[Series]) -> Result<Vec<TaskSummary>> {
    exec.task_names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let budget_us = exec.task_budgets_us.get(i).copied().unwrap_or(0);
            let s = series
                .iter()
                .find(|s| s.name == format!("task_{name}"))
                .ok_or_else(|| CertifyError::NoTaskSeries(name.clone()))?;
            let c = budget_counts(&exec.records, i, u64::from(budget_us) * NS_PER_US);
            Ok(TaskSummary {
                name: name.clone().into(),
                budget_us,
                time_us: s.percentiles()?,
                cpu_max_us: c.cpu_max_ns as f64 / NS_PER_US as f64,
                overruns: c.overruns,
                stalls: c.stalls,
                max_consecutive_overruns: c.max_consecutive_overruns,
                pass: c.overruns == 0,
            })
        })
        .collect()
}

/// The release phase against the scans, (release − scan stamp) mod period,
/// and the share of frames with a fresh scan released within 1 µs of the
/// configured offset.
fn frame_phase(
    recs: &[FrameRecord],
    period_ns: u64,
    ctx: &RunContext,
    fresh_scan_frames: u64,
) -> Result<FramePhase> {
    let mut phase = LatencyHistogram::new(HistogramBounds::default())?;
    let mut on_phase = 0u64;
    let period = i128::from(period_ns);
    let want = i128::from(ctx.scan_phase_offset_us) * i128::from(NS_PER_US);
    for (f, stamp) in recs.iter().filter_map(|f| f.scan_stamp_ns.map(|s| (f, s))) {
        let p = (i128::from(f.scheduled_ns) - i128::from(stamp)).rem_euclid(period);
        phase.record(p as u64);
        let d = (p - want).rem_euclid(period);
        if d.min(period - d) <= i128::from(NS_PER_US) {
            on_phase += 1;
        }
    }
    Ok(FramePhase {
        align_to_scan: ctx.align_to_scan,
        scan_phase_offset_us: ctx.scan_phase_offset_us,
        release_phase_us: phase.summary(),
        on_phase_fraction: on_phase as f64 / fresh_scan_frames.max(1) as f64,
    })
}

/// The frame times of the recorded frames against the others' (`None`
/// when no frame was recorded: a run without `--record`).
fn recording_cost(recs: &[FrameRecord], dropped_frames: u64) -> Result<Option<RecordingCost>> {
    if !recs.iter().any(|f| f.tapped) {
        return Ok(None);
    }
    let mut with = LatencyHistogram::new(HistogramBounds::default())?;
    let mut without = LatencyHistogram::new(HistogramBounds::default())?;
    for f in recs {
        let h = if f.tapped { &mut with } else { &mut without };
        h.record(f.frame_time_ns);
    }
    let (a, b) = (with.summary(), without.summary());
    Ok(Some(RecordingCost {
        block_frames: super::exec_child::RECORD_BLOCK_FRAMES,
        p999_ratio: a.p999 / b.p999,
        p50_ratio: a.p50 / b.p50,
        recorded_frame_time_us: a,
        unrecorded_frame_time_us: b,
        dropped_frames,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(task0: Option<(u64, u64)>) -> FrameRecord {
        let mut f = FrameRecord::default();
        if let Some((wall, cpu)) = task0 {
            f.task_ns[0] = Some(wall);
            f.task_cpu_ns[0] = Some(cpu);
        }
        f
    }

    #[test]
    fn cpu_time_over_budget_is_an_overrun_wall_time_alone_a_stall() {
        // Budget 200 µs; (wall, cpu) in ns.
        let recs = [
            frame(Some((10_000, 9_000))),    // within
            frame(Some((339_000, 12_000))),  // stall: the vCPU was held
            frame(None),                     // did not run
            frame(Some((250_000, 201_000))), // overrun
            frame(Some((900_000, 600_000))), // overrun (and stalled: still an overrun)
            frame(Some((200_000, 200_000))), // exactly at the budget
        ];
        let c = budget_counts(&recs, 0, 200_000);
        assert_eq!(
            c,
            BudgetCounts {
                overruns: 2,
                stalls: 1,
                cpu_max_ns: 600_000,
                max_consecutive_overruns: 2,
            }
        );
        // Another task index has no executions at all.
        assert_eq!(budget_counts(&recs, 1, 1), BudgetCounts::default());
        // Without its CPU time an execution is judged on its wall time.
        let mut old = FrameRecord::default();
        old.task_ns[0] = Some(300_000);
        let c = budget_counts(&[old], 0, 200_000);
        assert_eq!((c.overruns, c.stalls, c.cpu_max_ns), (1, 0, 0));
    }
}
