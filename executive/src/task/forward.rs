//! The forward task: the ψd chosen for this scan is held against the heading
//! of travel (`tunnel_tasks::forward`), with the gyro's integrated yaw and the
//! distance flown since the previous scan (the forward speed sent times the
//! time between the scans' stamps). A refused ψd is replaced by the one along
//! that heading, and the frame flies Degraded (`HEADING_HELD`).

use super::{Build, FrameTask, Step};
use crate::frame_error::FrameError;
use tunnel_tasks::forward::ForwardGuard;

/// Longest time between two scans counted as flight, s: after a longer gap
/// (a stalled source) the distance is not guessed.
const MAX_SCAN_GAP_S: f32 = 0.5;

/// ψd → ψd kept forward, in frames with a new scan.
pub struct ForwardTask {
    guard: ForwardGuard,
    last_scan_stamp_ns: Option<u64>,
}

impl FrameTask for ForwardTask {
    fn new(b: &mut Build<'_>) -> Result<Self, FrameError> {
        Ok(Self {
            guard: ForwardGuard::new(b.config.forward),
            last_scan_stamp_ns: None,
        })
    }

    fn process(&mut self, step: &mut Step<'_, '_>) {
        if std::mem::take(&mut step.data.gyro_yaw_restarted) {
            self.guard.reset();
        }
        let stamp_ns = step.input.scan_stamp_ns;
        let gap_s = self
            .last_scan_stamp_ns
            .map_or(0.0, |t| stamp_ns.saturating_sub(t) as f32 * 1e-9);
        self.last_scan_stamp_ns = Some(stamp_ns);
        let d = &mut *step.data;
        let travelled_m = if gap_s <= MAX_SCAN_GAP_S {
            d.sent_vx_mps * gap_s
        } else {
            0.0
        };
        let e = &mut d.estimate;
        let kept = self
            .guard
            .step(e.attitude.gyro_yaw_rad, e.psi_d_rad, travelled_m);
        e.psi_d_rad = kept.psi_d_rad;
        e.forward_deviation_rad = kept.deviation_rad;
        e.forward_held = kept.held;
    }
}
