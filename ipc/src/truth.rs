//! `TruthSample`: ground truth published by the simulator plant, for the
//! bench's `truth` estimator and for reports. Never produced on a real UAV.

use iceoryx2::prelude::*;

/// The plant's true state at the time of a scan.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("tunnel::TruthSample/v1")]
pub struct TruthSample {
    /// `seq` of the scan this truth belongs to.
    pub scan_seq: u64,
    /// Simulation time, CLOCK_MONOTONIC-like nanoseconds of the plant.
    pub stamp_ns: u64,
    /// Position in the world frame, m.
    pub position_m: [f32; 3],
    /// Roll, pitch, yaw in the world frame, rad.
    pub attitude_rad: [f32; 3],
    /// True ψd (body heading minus axis tangent heading), rad; NaN without an axis.
    pub psi_d_rad: f32,
    /// Signed lateral offset from the axis (left positive), m; NaN without an axis.
    pub lateral_m: f32,
    /// Arc length of the nearest axis point, m; NaN without an axis.
    pub arc_length_m: f32,
    /// Reserved, zero.
    pub _pad: u32,
}
