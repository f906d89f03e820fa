//! The flight recorder's tap: the frame hands copies of what it took and
//! what it wrote to a recorder thread through a bounded, preallocated,
//! wait-free single-producer single-consumer queue ([`rtrb`]). The frame side
//! never allocates, blocks or does I/O: a step whose records might not all
//! fit is not recorded at all, and counted ([`Tap::dropped_frames`], in the
//! telemetry and the run summary), so every step in a recording is whole.
//!
//! One step (a frame, a lock-step hold, or the run's last Hover) pushes, in
//! order: the sweeps it took from each LiDAR's subscriber, the IMU samples
//! the frame used, a [`StepTap`] (what the frame was handed besides the
//! samples: clocks, lateness, truth, and whether it overran), then the
//! command and (a frame only) the telemetry it wrote. A replay that feeds
//! the same records to the same frame gets the same command and telemetry
//! (`tunnel replay`).
//!
//! ```
//! use tunnel_executive::tap::{StepKind, StepTap, Tap, TapRecord};
//! let (mut tap, mut reader) = Tap::with_capacity(2 * tunnel_executive::tap::MAX_RECORDS_PER_STEP);
//! assert!(tap.begin());
//! tap.push(TapRecord::Step(StepTap::hold(StepKind::Hold, 5)));
//! assert!(matches!(reader.pop(), Some(TapRecord::Step(s)) if s.now_ns == 5));
//! assert!(reader.pop().is_none());
//! ```

use tunnel_ipc::{CommandSample, IMU_TOPIC, ImuSample, LidarSample, Mount, TelemetrySample};
use tunnel_tasks::junction::Branch;
use tunnel_timing::now_ns;

/// How often [`Tap::wait_for_room`] looks again for room.
const ROOM_POLL: core::time::Duration = core::time::Duration::from_micros(200);

/// Most records one step pushes: every sweep both subscribers can hold, the
/// whole IMU batch, the step, the command and the telemetry.
pub const MAX_RECORDS_PER_STEP: usize =
    2 * (tunnel_ipc::SCAN_TOP_TOPIC.buffer + 1) + IMU_TOPIC.buffer + 1 + 3;

/// Records the queue holds by default: about two seconds of frames at
/// 60 Hz (some nine records a frame with a 200 Hz IMU), so a recorder thread
/// held up that long (a slow disk) loses nothing.
pub const DEFAULT_CAPACITY: usize = 1024;

/// What a step was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StepKind {
    /// A frame ran ([`crate::Frame::run`]).
    Frame,
    /// Lock-step without a scan: a Hover command, no task ([`crate::Frame::hold`]).
    Hold,
    /// The run's last command: Hover, STOPPED ([`crate::Executive::stop`]).
    Stop,
}

/// What a step was handed besides the samples: everything a replay needs to
/// build the same [`crate::FrameInput`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepTap {
    /// Frame, hold or stop.
    pub kind: StepKind,
    /// The release mode was lock-step.
    pub lock_step: bool,
    /// Scheduled release, CLOCK_MONOTONIC ns (the frame start in lock-step).
    pub release_ns: u64,
    /// Actual frame start, CLOCK_MONOTONIC ns.
    pub start_ns: u64,
    /// When the sweeps were taken from their subscribers, CLOCK_MONOTONIC ns.
    pub received_ns: u64,
    /// The frame clock the step ran at, ns (a hold's: the last frame's).
    pub now_ns: u64,
    /// The release was judged late.
    pub late_release: bool,
    /// The IMU samples came from a new publisher.
    pub imu_restarted: bool,
    /// The flight-controller bridge's newest report said the autopilot link is lost
    /// (absent in recordings made before the `fc/link` input: false).
    #[serde(default)]
    pub fc_link_lost: bool,
    /// The newest branch command handed to the frame (absent in recordings
    /// made before the `branch` input: none).
    #[serde(default)]
    pub branch: Option<Branch>,
    /// The ground truth ψd handed to the frame, rad.
    pub truth_psi_rad: Option<f32>,
    /// The watchdog saw this frame overrun.
    pub overrun: bool,
    /// Steps not recorded since the previous recorded one (a full queue).
    pub dropped_before: u64,
}

impl StepTap {
    /// A hold or stop at frame clock `now_ns` (no frame ran; the caller
    /// sets `received_ns` to the host's clock and `lock_step` to the run's
    /// release mode).
    pub fn hold(kind: StepKind, now_ns: u64) -> Self {
        Self {
            kind,
            lock_step: true,
            release_ns: now_ns,
            start_ns: now_ns,
            received_ns: now_ns,
            now_ns,
            late_release: false,
            imu_restarted: false,
            fc_link_lost: false,
            branch: None,
            truth_psi_rad: None,
            overrun: false,
            dropped_before: 0,
        }
    }
}

/// One record of the tap (copies: the frame keeps its samples). Every slot
/// of the queue is as large as a sweep: boxing the sweep would allocate on
/// the frame path, and the queue is allocated once.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy)]
pub enum TapRecord {
    /// A sweep taken from `mount`'s subscriber.
    Sweep(Mount, LidarSample),
    /// An IMU sample the frame used.
    Imu(ImuSample),
    /// The step the records before it (since the last step) belong to.
    Step(StepTap),
    /// The command the step wrote.
    Command(CommandSample),
    /// The telemetry the frame wrote.
    Telemetry(TelemetrySample),
}

/// The frame side of the tap.
pub struct Tap {
    producer: rtrb::Producer<TapRecord>,
    open: bool,
    paused: bool,
    dropped_frames: u64,
    dropped_since: u64,
}

/// The recorder side of the tap.
pub struct TapReader {
    consumer: rtrb::Consumer<TapRecord>,
}

impl Tap {
    /// A tap of `capacity` records (allocated here; at least two steps' worth).
    pub fn with_capacity(capacity: usize) -> (Tap, TapReader) {
        let (producer, consumer) = rtrb::RingBuffer::new(capacity.max(2 * MAX_RECORDS_PER_STEP));
        let tap = Tap {
            producer,
            open: false,
            paused: false,
            dropped_frames: 0,
            dropped_since: 0,
        };
        (tap, TapReader { consumer })
    }

    /// Starts a step: whether it is recorded (room for
    /// [`MAX_RECORDS_PER_STEP`] records). A step that is not is counted.
    pub fn begin(&mut self) -> bool {
        if self.paused {
            self.open = false;
            self.dropped_since += 1;
            return false;
        }
        self.open = self.has_room();
        if !self.open {
            self.dropped_frames += 1;
            self.dropped_since += 1;
        }
        self.open
    }

    /// Pushes `record` if the current step is recorded (never blocks; the
    /// room was checked by [`Tap::begin`]).
    pub fn push(&mut self, record: TapRecord) {
        if !self.open {
            return;
        }
        let record = match record {
            TapRecord::Step(mut s) => {
                s.dropped_before = core::mem::take(&mut self.dropped_since);
                TapRecord::Step(s)
            }
            r => r,
        };
        if self.producer.push(record).is_err() {
            // Not reached: `begin` made room for the whole step.
            self.dropped_frames += 1;
            self.open = false;
        }
    }

    /// Pauses recording (or resumes it): a paused step is not recorded and
    /// not counted as dropped, though the next recorded step says a gap came
    /// before it (certification measures the tap's cost this way, in
    /// alternating blocks of frames).
    pub fn set_paused(&mut self, paused: bool) {
        self.paused = paused;
    }

    /// The queue has room for a whole step ([`MAX_RECORDS_PER_STEP`] records).
    pub fn has_room(&self) -> bool {
        self.producer.slots() >= MAX_RECORDS_PER_STEP
    }

    /// Waits until the queue has room for a whole step, polling every
    /// [`ROOM_POLL`], for at most `wait` (wall time, however long each sleep
    /// overslept). Blocks: lock-step only, never a time-triggered frame.
    pub fn wait_for_room(&self, wait: core::time::Duration) {
        let deadline_ns = now_ns().saturating_add(wait.as_nanos() as u64);
        let polls = wait.as_nanos() / ROOM_POLL.as_nanos();
        for _ in 0..polls {
            if self.has_room() || now_ns() >= deadline_ns {
                return;
            }
            std::thread::sleep(ROOM_POLL);
        }
    }

    /// The current step is being recorded.
    pub fn is_open(&self) -> bool {
        self.open
    }

    /// Steps not recorded so far because the queue was full.
    pub fn dropped_frames(&self) -> u64 {
        self.dropped_frames
    }
}

impl TapReader {
    /// The oldest record not yet taken.
    pub fn pop(&mut self) -> Option<TapRecord> {
        self.consumer.pop().ok()
    }

    /// The frame side is gone (the executive was dropped): once empty, no
    /// record will come.
    pub fn is_abandoned(&self) -> bool {
        self.consumer.is_abandoned()
    }
}

impl core::fmt::Debug for Tap {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Tap")
            .field("dropped_frames", &self.dropped_frames)
            .finish_non_exhaustive()
    }
}

impl core::fmt::Debug for TapReader {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("TapReader").finish_non_exhaustive()
    }
}
