//! The certification report (`--report FILE.json`): what was measured, what
//! the real-time setup obtained and what it could not apply, the OS floor,
//! and the checks behind the overall `pass`.

use super::cyclictest::CyclictestReport;
use super::load::LoadReport;
use serde::{Deserialize, Serialize};
use tunnel_timing::{PercentilesUs, RtReport, StepStatus, TaskSummary};

/// A real-time step that could not be applied.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct NotApplied {
    /// "scheduling", "affinity", "memory_lock" or "timer_slack".
    pub step: String,
    /// Why (e.g. no privilege for SCHED_FIFO).
    pub reason: String,
}

/// The real-time setup the executive obtained (its `tunnel_timing::RtReport`,
/// flattened into the JSON) and the list of what could not be applied.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RtSection {
    /// What the executive's `rt::apply` read back.
    #[serde(flatten)]
    pub setup: RtReport,
    /// Every step that was asked for and could not be applied.
    #[serde(default)]
    pub not_applied: Vec<NotApplied>,
}

impl core::ops::Deref for RtSection {
    type Target = RtReport;
    fn deref(&self) -> &RtReport {
        &self.setup
    }
}

impl RtSection {
    /// The executive's `RtReport` with the list of the steps that failed.
    pub fn from_rt(setup: &RtReport) -> Self {
        let r = setup;
        let not_applied = [
            ("scheduling", &r.scheduling),
            ("affinity", &r.affinity),
            ("memory_lock", &r.memory_lock),
            ("timer_slack", &r.timer_slack),
        ]
        .into_iter()
        .filter_map(|(step, st)| match st {
            StepStatus::Failed { reason } => Some(NotApplied {
                step: step.into(),
                reason: reason.clone(),
            }),
            _ => None,
        })
        .collect();
        Self {
            setup: setup.clone(),
            not_applied,
        }
    }
}

/// Our release jitter relative to cyclictest's wake-up latency.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct JitterRatios {
    /// Our mean release jitter / cyclictest's average.
    pub avg_ratio: f64,
    /// Our largest release jitter / cyclictest's max.
    pub max_ratio: f64,
}

/// Where the frame clock lies against the sensor's scans.
#[derive(Debug, Clone, Serialize)]
pub struct FramePhase {
    /// The configuration asked to align the frame clock to the scans.
    pub align_to_scan: bool,
    /// Wanted delay from scan stamp to release, µs.
    pub scan_phase_offset_us: u32,
    /// (scheduled release − scan stamp) modulo the period, µs, over frames with a fresh scan.
    pub release_phase_us: PercentilesUs,
    /// Fraction of those frames released within 1 µs of the wanted phase.
    pub on_phase_fraction: f64,
}

/// Commands seen by the consumer.
#[derive(Debug, Clone, Serialize)]
pub struct IpcCounts {
    /// Commands timed (woken by their event).
    pub timed: u64,
    /// Commands not seen because a newer one was on the board when woken.
    pub missed: u64,
    /// Wake-ups without a new command.
    pub spurious_wakeups: u64,
    /// Failed or interrupted waits.
    pub wait_errors: u64,
    /// Real-time setup of the consumer thread (`RtReport` as JSON).
    pub consumer_rt: serde_json::Value,
}

/// The plant's process.
#[derive(Debug, Clone, Serialize)]
pub struct PlantReport {
    /// Scenario flown.
    pub scenario: String,
    /// The plant exited before the executive's frames were done.
    pub ended_early: bool,
    /// Its exit status.
    pub status: String,
    /// Its scheduling policy, read back after start: SCHED_FIFO below the
    /// executive's priority when the executive has one (a sensor driver's
    /// place), else SCHED_OTHER.
    pub policy: String,
    /// Its static priority (0 for SCHED_OTHER).
    pub priority: i32,
}

/// One pass/fail criterion.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// What is checked.
    pub name: String,
    /// Measured value.
    pub value: f64,
    /// Limit (the check passes when `value <= limit`, or `>=` for minimums).
    pub limit: f64,
    /// Passed.
    pub pass: bool,
}

/// Files written by the run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Files {
    /// The JSON report.
    pub report: Option<String>,
    /// The Markdown report.
    pub markdown: Option<String>,
    /// The percentile plot.
    pub plot: Option<String>,
    /// The `.hlog` files.
    pub hlog: Vec<String>,
}

/// The verdict of a certification run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "UPPERCASE")]
pub enum Verdict {
    /// Every check ran and passed (checks skipped on request are listed).
    Pass,
    /// A check failed.
    Fail,
    /// No check failed, but one was skipped without being asked to (e.g.
    /// cyclictest is not installed): not a pass.
    Incomplete,
}

impl Verdict {
    /// As the report prints it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Pass => "PASS",
            Self::Fail => "FAIL",
            Self::Incomplete => "INCOMPLETE",
        }
    }

    /// The verdict of checks that all ran or not: a failure first, then a
    /// skip that was not asked for.
    pub fn of(checks: &[Check], skipped: &[Skipped]) -> Self {
        if checks.iter().any(|c| !c.pass) {
            Self::Fail
        } else if skipped.iter().any(|s| !s.by_request) {
            Self::Incomplete
        } else {
            Self::Pass
        }
    }
}

/// A check the run did not make.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Skipped {
    /// The check (or group of checks).
    pub check: String,
    /// Why it did not run.
    pub why: String,
    /// The user asked for the skip (`--skip-os-floor`).
    pub by_request: bool,
}

/// What the flight recorder costs the frame, measured in one run: frames
/// in alternate blocks with and without the tap and its recorder thread.
#[derive(Debug, Clone, Serialize)]
pub struct RecordingCost {
    /// Frames per block.
    pub block_frames: u64,
    /// Whole frame time of the frames that were recorded, µs.
    pub recorded_frame_time_us: PercentilesUs,
    /// Whole frame time of the frames that were not, µs.
    pub unrecorded_frame_time_us: PercentilesUs,
    /// p99.9 recorded / p99.9 not recorded.
    pub p999_ratio: f64,
    /// p50 recorded / p50 not recorded.
    pub p50_ratio: f64,
    /// Frames the recorder's full queue dropped.
    pub dropped_frames: u64,
}

/// The whole certification report.
#[derive(Debug, Clone, Serialize)]
pub struct CertifyReport {
    /// Measured length of the run: first release to one period after the
    /// last, s (frames plus cycle slips periods, plus the one-time shift of
    /// less than a period when the frame clock is aligned to the scans).
    pub duration_s: f64,
    /// `--duration`, s.
    pub requested_duration_s: u64,
    /// Frame rate, Hz.
    pub rate_hz: f64,
    /// Frames run.
    pub frames: u64,
    /// Frames asked for (duration × rate).
    pub expected_frames: u64,
    /// Frames that did not finish before their deadline (the next release):
    /// released late by more than a period, or running past it.
    pub deadline_misses: u64,
    /// Releases skipped because a frame ran past them.
    pub cycle_slips: u64,
    /// Budget overruns: task executions whose CPU time exceeded their budget plus frames whose
    /// wall time exceeded the frame budget.
    pub overruns: u64,
    /// Task executions over their budget in wall time only (platform stalls; shown, not a
    /// check).
    pub stalls: u64,
    /// Frame budget, µs.
    pub frame_budget_us: u32,
    /// Frames over the frame budget.
    pub frame_overruns: u64,
    /// Actual start − scheduled release, µs.
    pub release_jitter_us: PercentilesUs,
    /// Whole frame (receive, tasks, publish), µs.
    pub frame_time_us: PercentilesUs,
    /// Scan stamp → frame start, µs.
    pub scan_age_us: PercentilesUs,
    /// Scan received by the executive → command sent, µs.
    pub processing_latency_us: PercentilesUs,
    /// Command sent → received by the consumer, µs.
    pub ipc_latency_us: PercentilesUs,
    /// Per task: wall-time percentiles, largest CPU time, budget, overruns, stalls, pass.
    pub tasks: Vec<TaskSummary>,
    /// What the real-time setup obtained.
    pub rt: RtSection,
    /// cyclictest under the same conditions, or null when not installed / not run.
    pub cyclictest: Option<CyclictestReport>,
    /// Why cyclictest is null, when it is.
    pub cyclictest_note: Option<String>,
    /// The flight recorder's cost (`--record`): every other block of
    /// frames recorded, those frames' time against the others'.
    pub recording: Option<RecordingCost>,
    /// Platform noise (`tunnel noise`) on the executive's CPU and priority,
    /// under the same load, right after cyclictest: evidence, not a check.
    pub platform_noise: Option<tunnel_timing::noise::NoiseFigures>,
    /// Why `platform_noise` is null, when it is.
    pub platform_noise_note: Option<String>,
    /// Our release jitter as ratios to cyclictest's, when it ran.
    pub jitter_vs_cyclictest: Option<JitterRatios>,
    /// The background load.
    pub load: LoadReport,
    /// The consumer's counts.
    pub ipc: IpcCounts,
    /// Frame phase against the sensor.
    pub frame_phase: FramePhase,
    /// The plant.
    pub plant: PlantReport,
    /// ψd estimator flown.
    pub estimator: String,
    /// Frames with a fresh scan.
    pub fresh_scan_frames: u64,
    /// The executive's own summary (its histograms and counters).
    pub executive_summary: tunnel_executive::RunSummary,
    /// Every criterion behind `pass`.
    pub checks: Vec<Check>,
    /// Checks that did not run, and whether that was asked for.
    pub skipped: Vec<Skipped>,
    /// PASS, FAIL or INCOMPLETE ([`Verdict::of`]).
    pub verdict: Verdict,
    /// The verdict is PASS: every check ran (or was skipped on request) and passed.
    pub pass: bool,
    /// Files written.
    pub files: Files,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(pass: bool) -> Check {
        Check {
            name: "c".into(),
            value: 0.0,
            limit: 0.0,
            pass,
        }
    }

    fn skipped(by_request: bool) -> Skipped {
        Skipped {
            check: "OS floor".into(),
            why: "not installed".into(),
            by_request,
        }
    }

    #[test]
    fn a_skip_not_asked_for_is_incomplete_and_a_failure_is_a_failure() {
        let ok = [check(true), check(true)];
        let bad = [check(true), check(false)];
        assert_eq!(Verdict::of(&ok, &[]), Verdict::Pass);
        assert_eq!(Verdict::of(&ok, &[skipped(true)]), Verdict::Pass);
        assert_eq!(Verdict::of(&ok, &[skipped(false)]), Verdict::Incomplete);
        assert_eq!(Verdict::of(&bad, &[skipped(false)]), Verdict::Fail);
        assert_eq!(Verdict::of(&bad, &[]), Verdict::Fail);
        assert_eq!(
            serde_json::to_string(&Verdict::Incomplete).unwrap(),
            "\"INCOMPLETE\""
        );
    }
}
