//! Deterministic replay: the executive's frames re-run, in order, on a
//! recording's inputs, through the runner's own pairing and frame clock
//! ([`FrameClock`]) and [`Frame::run`] / [`Frame::hold`], and every command
//! and telemetry field compared with the recording, bit for bit.
//!
//! What the runner takes from the wall clock is taken from the recording:
//! the release and start instants, when the sweeps were taken, the release
//! lateness and whether the frame overran (the one wall-time input of a
//! decision; [`tunnel_executive::FrameInput::replayed_overrun`]); the run's
//! epoch and the recorder's drop count are copied, and the task and frame
//! times (`telemetry.frame_time_us`, `telemetry.task_time_us`) are the
//! recording's — they are measurements, not decisions. Everything else must
//! come out the same.
//!
//! With another configuration or other weights the replay does not stop at
//! a difference: [`DecisionDiff`] says how the decisions differ.
//!
//! Only the steps before a recording's first damaged record are replayed
//! ([`Recording::continuous_steps`]): the executive's state after a lost
//! chunk is unknown. The report carries the damage, how the file ends and,
//! when its summary lists them, how many of its frames were not replayed.

use crate::diff::{FieldDifference, command_difference, telemetry_difference};
use crate::read::{Listed, Recording, Step};
use crate::scan::{Damage, End};
use tunnel_executive::frame_clock::FrameClock;
use tunnel_executive::tap::StepKind;
use tunnel_executive::{Config, Frame, FrameInput};
use tunnel_ipc::{CommandSample, LidarSample, Mode, Reason, TelemetrySample, Zeroed};

/// The first difference of a replay.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Difference {
    /// Index of the step in the recording (0 first).
    pub step: usize,
    /// Frame number of the recorded telemetry (frames run before, holds excluded).
    pub frame: u64,
    /// The field and both values.
    #[serde(flatten)]
    pub field: FieldDifference,
}

/// The largest difference of one commanded value.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Largest {
    /// |replayed − recorded| (a NaN on one side only counts as infinite).
    pub difference: f32,
    /// Frame where it is largest.
    pub frame: u64,
    /// The recorded value there.
    pub recorded: f32,
    /// The replayed value there.
    pub replayed: f32,
}

/// How the replay's decisions differ from the recording's.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct DecisionDiff {
    /// Commands whose mode, reasons, velocities or yaw rate differ.
    pub differing_commands: u64,
    /// First frame whose command differs.
    pub first_frame: Option<u64>,
    /// Frames in Nominal, Degraded, Hover as recorded.
    pub recorded_modes: [u64; 3],
    /// Frames in Nominal, Degraded, Hover as replayed.
    pub replayed_modes: [u64; 3],
    /// Frames whose mode differs.
    pub differing_modes: u64,
    /// Largest differences of vx, vy, vz and the yaw rate.
    pub vx_mps: Largest,
    /// See `vx_mps`.
    pub vy_mps: Largest,
    /// See `vx_mps`.
    pub vz_mps: Largest,
    /// See `vx_mps`.
    pub yaw_rate_radps: Largest,
    /// Largest difference of the ψd flown on.
    pub psi_d_rad: Largest,
}

/// A replay's verdict, as its exit status gives it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Every frame the recording lists was replayed, every command and
    /// telemetry field the same.
    #[default]
    Identical,
    /// A field differs (an error of a bit-for-bit replay; what a replay with
    /// another configuration or weights reports).
    Differs,
    /// A record is damaged, or frames the recording lists were not replayed.
    Corrupt,
    /// The file ends where its writer stopped (killed): every frame it holds
    /// was replayed, each the same.
    CutShort,
}

/// What a replay found.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct ReplayReport {
    /// The verdict.
    pub outcome: Outcome,
    /// Steps replayed (frames, holds and the stop).
    pub steps: u64,
    /// Frames replayed.
    pub frames: u64,
    /// The recording ended before its summary (a killed writer).
    pub truncated: bool,
    /// How the file ends.
    pub end: Option<End>,
    /// What its summary lists (`None`: no summary).
    pub listed: Option<Listed>,
    /// Frames the file lists (or holds) after its first damaged record: not
    /// replayed.
    pub frames_not_replayed: u64,
    /// Records that fail their checks.
    pub damage: Vec<Damage>,
    /// Every frame the recording lists (cut short by a killed writer: holds)
    /// was replayed, every command and telemetry field the same, bit for bit;
    /// false for a damaged recording, however many of its frames agree.
    pub identical: bool,
    /// The first field that differs.
    pub first_difference: Option<Difference>,
    /// How decisions differ.
    pub decisions: DecisionDiff,
}

/// Why a recording cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The recording holds no frame to replay.
    #[error("the recording holds no frames{}: nothing to compare", if *.truncated { " (it was cut short before its first chunk closed)" } else { "" })]
    Empty {
        /// The file ended before its summary (a killed writer).
        truncated: bool,
    },
    /// The recorder's queue was full: steps are missing before this one.
    #[error(
        "the recording lost {dropped} steps before step {step} (the recorder's queue was full): it cannot be replayed past them"
    )]
    Gap {
        /// The step after the gap.
        step: usize,
        /// Steps missing.
        dropped: u64,
    },
}

/// Replays `rec` on `frame` (built from `config`); `stop_at_first` ends at
/// the first difference (the bit-for-bit check), otherwise every step runs
/// and the decisions are compared.
pub fn replay(
    rec: &Recording,
    config: &Config,
    frame: &mut Frame,
    stop_at_first: bool,
) -> Result<ReplayReport, ReplayError> {
    if rec.continuous_frames() == 0 && rec.damage.is_empty() {
        return Err(ReplayError::Empty {
            truncated: rec.truncated,
        });
    }
    let mut run = Run {
        clock: FrameClock::new(config),
        newest: [None, None],
        report: ReplayReport {
            truncated: rec.truncated,
            end: Some(rec.end),
            listed: rec.listed,
            damage: rec.damage.clone(),
            ..ReplayReport::default()
        },
    };
    for (i, step) in rec.steps[..rec.continuous_steps].iter().enumerate() {
        if step.tap.dropped_before > 0 {
            return Err(ReplayError::Gap {
                step: i,
                dropped: step.tap.dropped_before,
            });
        }
        let diff = run.step(frame, step, i);
        run.report.steps += 1;
        if run.report.first_difference.is_none() {
            run.report.first_difference = diff;
            if stop_at_first && run.report.first_difference.is_some() {
                break;
            }
        }
    }
    let r = &mut run.report;
    // What the file lists (or, without a summary, holds) past the damage;
    // a stop at the first difference is not counted.
    let known = r.listed.map_or(0, |l| l.frames).max(rec.frames() as u64);
    r.frames_not_replayed = known.saturating_sub(rec.continuous_frames() as u64);
    r.outcome = outcome(r);
    r.identical = matches!(r.outcome, Outcome::Identical | Outcome::CutShort);
    Ok(run.report)
}

/// The verdict: damage first (never a replay difference), then a
/// difference, then how the file ends.
fn outcome(r: &ReplayReport) -> Outcome {
    if !r.damage.is_empty() || r.frames_not_replayed > 0 {
        Outcome::Corrupt
    } else if r.first_difference.is_some() {
        Outcome::Differs
    } else if r.truncated {
        Outcome::CutShort
    } else {
        Outcome::Identical
    }
}

/// A replay in progress.
struct Run {
    clock: FrameClock,
    newest: [Option<LidarSample>; 2],
    report: ReplayReport,
}

impl Run {
    /// Replays one step; its first field difference.
    fn step(&mut self, frame: &mut Frame, step: &Step, i: usize) -> Option<Difference> {
        let recorded_cmd = step.command.unwrap_or_else(CommandSample::zeroed);
        let mut cmd = CommandSample::zeroed();
        let frame_no = step.telemetry.map_or(frame.frames(), |t| t.seq);
        let mut difference = match step.tap.kind {
            StepKind::Frame => self.frame(frame, step, &mut cmd),
            StepKind::Hold | StepKind::Stop => {
                frame.hold(self.clock.now_ns(), &mut cmd);
                if step.tap.kind == StepKind::Stop {
                    cmd.reason = Reason::STOPPED.0;
                }
                None
            }
        };
        cmd.epoch = recorded_cmd.epoch;
        if !step.tap.lock_step && step.tap.kind == StepKind::Frame {
            // Time-triggered: stamped as published.
            cmd.stamp_ns = recorded_cmd.stamp_ns;
        }
        let c = command_difference(&recorded_cmd, &cmd);
        if step.tap.kind == StepKind::Frame {
            self.compare_decisions(&recorded_cmd, &cmd, frame_no);
        }
        difference = c.or(difference);
        difference.map(|field| Difference {
            step: i,
            frame: frame_no,
            field,
        })
    }

    /// Runs one frame as the runner did; the telemetry's first difference.
    fn frame(
        &mut self,
        frame: &mut Frame,
        step: &Step,
        cmd: &mut CommandSample,
    ) -> Option<FieldDifference> {
        let tap = &step.tap;
        for (mount, s) in &step.sweeps {
            self.newest[mount.index()] = Some(*s);
        }
        let sweeps = self.newest.each_ref().map(Option::as_ref);
        let p = self.clock.advance(sweeps, tap.lock_step, tap.start_ns);
        let input = FrameInput {
            late_release: tap.late_release,
            truth_psi_rad: tap.truth_psi_rad,
            imu_restarted: tap.imu_restarted,
            fc_link_lost: tap.fc_link_lost,
            branch: tap.branch,
            replayed_overrun: Some(tap.overrun),
            ..self
                .clock
                .input(sweeps, &p, tap.lock_step, tap.release_ns, tap.received_ns)
        };
        let mut tel = TelemetrySample::zeroed();
        frame.run(&input, &mut step.imu.iter().copied(), cmd, &mut tel);
        self.report.frames += 1;
        let recorded = step.telemetry.unwrap_or_else(TelemetrySample::zeroed);
        tel.epoch = recorded.epoch;
        tel.record_dropped_frames = recorded.record_dropped_frames;
        tel.frame_time_us = recorded.frame_time_us;
        tel.task_time_us = recorded.task_time_us;
        if tel.psi_d_rad.to_bits() != recorded.psi_d_rad.to_bits() {
            note(
                &mut self.report.decisions.psi_d_rad,
                recorded.psi_d_rad,
                tel.psi_d_rad,
                recorded.seq,
            );
        }
        telemetry_difference(&recorded, &tel)
    }

    /// Counts how the command's decision differs.
    fn compare_decisions(&mut self, a: &CommandSample, b: &CommandSample, frame_no: u64) {
        let d = &mut self.report.decisions;
        let mode = |c: &CommandSample| c.mode().unwrap_or(Mode::Hover) as usize;
        d.recorded_modes[mode(a)] += 1;
        d.replayed_modes[mode(b)] += 1;
        d.differing_modes += u64::from(a.mode != b.mode);
        let values = |c: &CommandSample| [c.vx_mps, c.vy_mps, c.vz_mps, c.yaw_rate_radps];
        let (va, vb) = (values(a), values(b));
        let differs = a.mode != b.mode
            || a.reason != b.reason
            || va.iter().zip(&vb).any(|(x, y)| x.to_bits() != y.to_bits());
        if differs {
            d.differing_commands += 1;
            d.first_frame.get_or_insert(frame_no);
        }
        let largest = [
            &mut d.vx_mps,
            &mut d.vy_mps,
            &mut d.vz_mps,
            &mut d.yaw_rate_radps,
        ];
        for ((l, x), y) in largest.into_iter().zip(va).zip(vb) {
            note(l, x, y, frame_no);
        }
    }
}

/// Keeps the larger of `l` and |y − x| at `frame`.
fn note(l: &mut Largest, x: f32, y: f32, frame: u64) {
    let diff = if x.is_nan() != y.is_nan() {
        f32::INFINITY
    } else if x.is_nan() {
        0.0
    } else {
        (y - x).abs()
    };
    if diff > l.difference {
        *l = Largest {
            difference: diff,
            frame,
            recorded: x,
            replayed: y,
        };
    }
}
