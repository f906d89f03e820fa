//! One recorded frame of a flight (one scan), as the plant writes it into the flight record
//! and the report and plots read it back.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use tunnel_ipc::Mode;

/// One recorded frame of the flight (one scan).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Row {
    /// Simulated time, s.
    #[serde(deserialize_with = "crate::nan::f64_or_nan")]
    pub t_s: f64,
    /// Position, world frame, m.
    pub position_m: [f64; 3],
    /// Speed, m/s.
    #[serde(deserialize_with = "crate::nan::f64_or_nan")]
    pub speed_mps: f64,
    /// True ψd, rad (NaN without an axis).
    #[serde(deserialize_with = "crate::nan::f64_or_nan")]
    pub psi_d_rad: f64,
    /// Lateral offset from the axis, m (NaN without an axis).
    #[serde(deserialize_with = "crate::nan::f64_or_nan")]
    pub lateral_m: f64,
    /// Vertical offset from the axis, m (NaN without an axis).
    #[serde(deserialize_with = "crate::nan::f64_or_nan")]
    pub vertical_m: f64,
    /// Distance from the airframe's centre to the nearest wall, m.
    #[serde(deserialize_with = "crate::nan::f64_or_nan")]
    pub clearance_m: f64,
    /// Distance flown along the axis (or flown, without one), m.
    #[serde(deserialize_with = "crate::nan::f64_or_nan")]
    pub progress_m: f64,
    /// Arc length of the nearest axis point, m.
    #[serde(deserialize_with = "crate::nan::f64_or_nan")]
    pub s_m: f64,
    /// Mode of the command in force (`None`: no command yet). In JSON its wire code, with
    /// [`NO_MODE_CODE`] for none.
    #[serde(serialize_with = "mode_to_code", deserialize_with = "mode_from_code")]
    pub mode: Option<Mode>,
    /// The plant's own watchdog is holding position.
    pub plant_hold: bool,
    /// Radius rc of circle C from the executive's telemetry, m (NaN if none).
    #[serde(deserialize_with = "crate::nan::f32_or_nan")]
    pub rc_m: f32,
    /// ψd the executive used, rad.
    #[serde(deserialize_with = "crate::nan::f32_or_nan")]
    pub psi_est_rad: f32,
    /// `psi_est_rad` minus the true ψd at the instant of the sweeps it was computed on,
    /// rad (NaN when not known).
    #[serde(default = "nan_f32", deserialize_with = "crate::nan::f32_or_nan")]
    pub psi_est_error_rad: f32,
    /// The CNN's ψd minus the true ψd at the instant of the sweeps it was computed on, rad,
    /// whichever estimator steered (NaN when not known or no CNN ran).
    #[serde(default = "nan_f32", deserialize_with = "crate::nan::f32_or_nan")]
    pub psi_cnn_error_rad: f32,
    /// Health reasons of the command in force (a `Reason` bit set; 0 without one).
    #[serde(default)]
    pub reason: u32,
    /// The command in force: vx, vy, vz (m/s, heading frame) and yaw rate (rad/s).
    #[serde(default, deserialize_with = "crate::nan::f32x4_or_nan")]
    pub command: [f32; 4],
    /// The executive run ([`tunnel_ipc::CommandSample::epoch`]) of the command in force.
    #[serde(default)]
    pub epoch: u64,
    /// Why the plant's own watchdog holds, as health reasons (STALE_COMMAND for a stale or
    /// missing command stream; 0 while it follows commands or holds because one asked to).
    #[serde(default)]
    pub hold_reason: u32,
    /// A fault of the campaign was in force at this row (`tunnel faults`).
    #[serde(default)]
    pub fault_active: bool,
}

fn nan_f32() -> f32 {
    f32::NAN
}

/// The code a row's `mode` has in JSON before any command arrived: outside the range of
/// [`Mode`] codes.
pub const NO_MODE_CODE: u8 = 255;

fn mode_to_code<S: Serializer>(mode: &Option<Mode>, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_u8(mode.map_or(NO_MODE_CODE, |m| m as u8))
}

fn mode_from_code<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Mode>, D::Error> {
    Ok(Mode::from_code(u8::deserialize(d)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_written_before_the_command_fields_still_reads_and_nulls_read_as_nan() {
        let old = r#"{"t_s":1.0,"position_m":[0,0,0],"speed_mps":1.0,"psi_d_rad":0.0,
            "lateral_m":0.0,"vertical_m":0.0,"clearance_m":1.0,"progress_m":1.0,"s_m":1.0,
            "mode":0,"plant_hold":false,"rc_m":1.0,"psi_est_rad":0.0}"#;
        let r: Row = serde_json::from_str(old).unwrap();
        assert_eq!((r.reason, r.epoch, r.hold_reason), (0, 0, 0));
        assert_eq!(r.command, [0.0; 4]);
        assert!(!r.fault_active);
        assert!(r.psi_est_error_rad.is_nan());
        assert!(r.psi_cnn_error_rad.is_nan());
        let mut r = r;
        r.command = [f32::NAN, 1.0, 0.0, 0.0];
        r.reason = 5;
        let back: Row = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert!(back.command[0].is_nan());
        assert_eq!((back.command[1], back.reason), (1.0, 5));
    }
}
