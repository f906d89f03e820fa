//! What a flight produced: the plant's record of one flight ([`FlightRecord`]), and the
//! executive's latest circle C and ψd as the rows quote them ([`LatestEstimate`]).

use crate::ended_by::EndedBy;
use crate::row::Row;
use tunnel_ipc::{Mode, TelemetrySample};
use tunnel_timing::{HistogramBounds, HistogramCreateError, LatencyHistogram};

/// What a flight produced.
#[derive(Debug, Clone)]
pub struct FlightRecord {
    /// One row per scan.
    pub rows: Vec<Row>,
    /// The end condition was met.
    pub completed: bool,
    /// Crash position and time, if the airframe touched a wall.
    pub crash: Option<([f64; 3], f64)>,
    /// Laps completed (closed circuits).
    pub laps: u32,
    /// Lock-step: wall time of scan published → its command received by the
    /// plant. Real time: scan stamp → command sent (the command's stamp), so
    /// it includes the scan's wait for the executive's next frame.
    pub latency: LatencyHistogram,
    /// Scans the executive did not answer in time.
    pub unanswered: u64,
    /// Simulated seconds per wall second.
    pub speedup: f64,
    /// Commands received.
    pub commands: u64,
    /// Telemetry samples read (one per executive frame in lock-step).
    pub telemetry: u64,
    /// Telemetry frames in Hover.
    pub hover_frames: u64,
    /// Telemetry frames in Degraded.
    pub degraded_frames: u64,
    /// Telemetry frames with a junction in view.
    pub junction_frames: u64,
    /// Every health reason in the telemetry read (a `Reason` bit set).
    pub reasons: u32,
    /// Largest frame time the executive reported, µs.
    pub max_frame_time_us: f32,
    /// The plant's watchdog held position for this long, s.
    pub plant_held_s: f64,
    /// Why the flight ended.
    pub ended_by: EndedBy,
    /// The emulated autopilot's counts and what it flew (`--mavlink` only).
    pub autopilot: Option<crate::autopilot::AutopilotReport>,
}

impl FlightRecord {
    /// An empty record that will hold `rows`.
    pub fn new(rows: Vec<Row>) -> Result<Self, HistogramCreateError> {
        Ok(Self {
            rows,
            completed: false,
            crash: None,
            laps: 0,
            latency: LatencyHistogram::new(HistogramBounds::default())?,
            unanswered: 0,
            speedup: 0.0,
            commands: 0,
            telemetry: 0,
            hover_frames: 0,
            degraded_frames: 0,
            junction_frames: 0,
            reasons: 0,
            max_frame_time_us: 0.0,
            plant_held_s: 0.0,
            ended_by: EndedBy::TimeLimit,
            autopilot: None,
        })
    }

    /// Counts one new telemetry sample: its mode, health reasons and frame time.
    pub fn take_telemetry(&mut self, t: &TelemetrySample) {
        self.telemetry += 1;
        self.reasons |= t.reason;
        self.junction_frames += u64::from(t.junction == 1);
        match Mode::from_code(t.mode) {
            Some(Mode::Hover) => self.hover_frames += 1,
            Some(Mode::Degraded) => self.degraded_frames += 1,
            _ => {}
        }
        self.max_frame_time_us = self.max_frame_time_us.max(t.frame_time_us);
    }
}

/// The true ψd at the plant's recent sweep instants, to judge the estimates made on them.
#[derive(Debug, Clone)]
pub struct TruthRing {
    entries: [(u64, f32); TRUTH_RING_LEN],
    next: usize,
}

/// Sweep instants kept: far more turns than an answer can be late.
pub const TRUTH_RING_LEN: usize = 32;

impl Default for TruthRing {
    fn default() -> Self {
        Self {
            entries: [(0, f32::NAN); TRUTH_RING_LEN],
            next: 0,
        }
    }
}

impl TruthRing {
    /// Keeps the true ψd at plant stamp `stamp_ns`.
    pub fn push(&mut self, stamp_ns: u64, psi_d_rad: f32) {
        self.entries[self.next] = (stamp_ns, psi_d_rad);
        self.next = (self.next + 1) % TRUTH_RING_LEN;
    }

    /// The true ψd at `stamp_ns`, if it is one of the instants kept.
    pub fn at(&self, stamp_ns: u64) -> Option<f32> {
        self.entries
            .iter()
            .find(|(s, p)| *s == stamp_ns && stamp_ns > 0 && p.is_finite())
            .map(|(_, p)| *p)
    }
}

/// The executive's newest estimate as its telemetry reported it: circle C's radius rc and
/// the ψd it flew with, for the sweeps they were computed on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatestEstimate {
    /// Newest beam of the sweeps the estimate was computed on, ns.
    pub scan_stamp_ns: u64,
    /// Radius rc of circle C, m (NaN if none).
    pub rc_m: f32,
    /// ψd the executive used, rad (NaN if none).
    pub psi_d_rad: f32,
    /// `psi_d_rad` minus the true ψd at `scan_stamp_ns`, rad (NaN if unknown).
    pub psi_error_rad: f32,
    /// The CNN's ψd (steering or not) minus the true ψd at `scan_stamp_ns`, rad (NaN if
    /// unknown or no CNN ran).
    pub psi_cnn_error_rad: f32,
}

impl Default for LatestEstimate {
    fn default() -> Self {
        Self {
            scan_stamp_ns: 0,
            rc_m: f32::NAN,
            psi_d_rad: f32::NAN,
            psi_error_rad: f32::NAN,
            psi_cnn_error_rad: f32::NAN,
        }
    }
}

impl LatestEstimate {
    /// Takes a telemetry sample's estimate (the ψd flown and the CNN's) unless it is of
    /// older sweeps; `truth_psi_rad` is the true ψd at `scan_stamp_ns`, if known.
    pub fn update(
        &mut self,
        scan_stamp_ns: u64,
        rc_m: f32,
        [psi_d_rad, psi_cnn_rad]: [f32; 2],
        truth_psi_rad: Option<f32>,
    ) {
        if scan_stamp_ns >= self.scan_stamp_ns {
            let error = |psi: f32| {
                truth_psi_rad.map_or(f32::NAN, |t| {
                    tunnel_sim::vehicle::wrap_pi(f64::from(psi - t)) as f32
                })
            };
            *self = Self {
                scan_stamp_ns,
                rc_m,
                psi_d_rad,
                psi_error_rad: error(psi_d_rad),
                psi_cnn_error_rad: error(psi_cnn_rad),
            };
        }
    }

    /// rc as a row shows it: NaN when the estimate is of sweeps older than
    /// `oldest_stamp_ns` (the previous turn's).
    pub fn rc_m_for(&self, oldest_stamp_ns: u64) -> f32 {
        if self.scan_stamp_ns >= oldest_stamp_ns {
            self.rc_m
        } else {
            f32::NAN
        }
    }
}
