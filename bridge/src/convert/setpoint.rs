//! The executive's command as a PX4/ArduPilot velocity setpoint, and the inverse.
//!
//! (MAVLink marks `MAV_FRAME_BODY_NED` superseded by `MAV_FRAME_BODY_FRD`, but PX4's
//! offboard mode and ArduPilot's GUIDED accept frame 8 with exactly this meaning, so it is
//! the frame used here.)
//!
//! The command is in the heading frame, FLU (x along the horizontal heading, y left, z up,
//! yaw rate about the vertical, counter-clockwise seen from above). The setpoint is
//! `SET_POSITION_TARGET_LOCAL_NED` in `MAV_FRAME_BODY_NED` (8): PX4 and ArduPilot rotate
//! its velocity by the vehicle's heading only, so it is the same heading frame, FRD (x
//! forward, y right, z down, yaw rate clockwise seen from above). Hence
//! vx = vx, vy = −vy, vz = −vz, yaw_rate = −yaw_rate. The type mask 1479 tells the
//! autopilot to use the velocity and the yaw rate only.
//!
//! ```
//! use tunnel_bridge::convert::setpoint::{HeadingVelocity, TYPE_MASK_VELOCITY_YAW_RATE};
//! let v = HeadingVelocity { vx_mps: 1.0, vy_mps: 0.5, vz_mps: 0.25, yaw_rate_radps: 0.1 };
//! let d = v.to_setpoint(0, 1, 1);
//! assert_eq!(d.type_mask.bits(), TYPE_MASK_VELOCITY_YAW_RATE);
//! assert_eq!((d.vx, d.vy, d.vz, d.yaw_rate), (1.0, -0.5, -0.25, -0.1));
//! ```

#![allow(deprecated)]

use mavlink::dialects::common::{
    MavFrame, PositionTargetTypemask, SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use tunnel_ipc::{CommandSample, Mode};
use tunnel_tasks::control::ControlConfig;

/// `type_mask` that keeps velocity and yaw rate and ignores position, acceleration and
/// yaw (bits 0–2, 6–8 and 10).
pub const TYPE_MASK_VELOCITY_YAW_RATE: u16 = 1479;

/// A velocity and yaw rate in the heading frame, FLU.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeadingVelocity {
    /// Forward, m/s.
    pub vx_mps: f32,
    /// Left, m/s.
    pub vy_mps: f32,
    /// Up, m/s.
    pub vz_mps: f32,
    /// About the vertical, counter-clockwise seen from above, rad/s.
    pub yaw_rate_radps: f32,
}

/// Why a received setpoint is not a heading-frame velocity the emulator follows.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SetpointError {
    /// Another coordinate frame than `MAV_FRAME_BODY_NED`.
    #[error("setpoint frame {0:?} is not MAV_FRAME_BODY_NED")]
    Frame(MavFrame),
    /// A type mask that does not select velocity and yaw rate only.
    #[error("setpoint type_mask {0} is not {TYPE_MASK_VELOCITY_YAW_RATE} (velocity and yaw rate)")]
    Mask(u16),
    /// A NaN or infinite velocity or yaw rate.
    #[error("setpoint holds a non-finite velocity or yaw rate")]
    NonFinite,
}

impl HeadingVelocity {
    /// Zero velocity and yaw rate: hold position.
    pub const HOVER: Self = Self {
        vx_mps: 0.0,
        vy_mps: 0.0,
        vz_mps: 0.0,
        yaw_rate_radps: 0.0,
    };

    /// The velocity a command asks for: its numbers in Nominal and Degraded, zero for
    /// Hover, an unknown mode, or numbers no executive could send (NaN, vx < 0, any
    /// beyond the bound every executive configuration is held to,
    /// [`ControlConfig::within_upper_bounds`]): the board is shared memory, and this is
    /// the last process before the autopilot.
    pub fn from_command(cmd: &CommandSample) -> Self {
        let v = Self {
            vx_mps: cmd.vx_mps,
            vy_mps: cmd.vy_mps,
            vz_mps: cmd.vz_mps,
            yaw_rate_radps: cmd.yaw_rate_radps,
        };
        let numbers = [v.vx_mps, v.vy_mps, v.vz_mps, v.yaw_rate_radps];
        match cmd.mode() {
            Some(Mode::Nominal | Mode::Degraded) if ControlConfig::within_upper_bounds(numbers) => {
                v
            }
            _ => Self::HOVER,
        }
    }

    /// All four numbers are finite.
    pub fn is_finite(&self) -> bool {
        [self.vx_mps, self.vy_mps, self.vz_mps, self.yaw_rate_radps]
            .iter()
            .all(|x| x.is_finite())
    }

    /// The setpoint for the autopilot `target_system`/`target_component`, stamped with the
    /// companion's time since boot.
    pub fn to_setpoint(
        &self,
        time_boot_ms: u32,
        target_system: u8,
        target_component: u8,
    ) -> SET_POSITION_TARGET_LOCAL_NED_DATA {
        SET_POSITION_TARGET_LOCAL_NED_DATA {
            time_boot_ms,
            target_system,
            target_component,
            coordinate_frame: MavFrame::MAV_FRAME_BODY_NED,
            type_mask: PositionTargetTypemask::from_bits_truncate(TYPE_MASK_VELOCITY_YAW_RATE),
            vx: self.vx_mps,
            vy: -self.vy_mps,
            vz: -self.vz_mps,
            yaw_rate: -self.yaw_rate_radps,
            ..SET_POSITION_TARGET_LOCAL_NED_DATA::DEFAULT
        }
    }

    /// The heading-frame velocity of a received body-NED velocity setpoint (the
    /// emulator's side).
    pub fn from_setpoint(d: &SET_POSITION_TARGET_LOCAL_NED_DATA) -> Result<Self, SetpointError> {
        if d.coordinate_frame != MavFrame::MAV_FRAME_BODY_NED {
            return Err(SetpointError::Frame(d.coordinate_frame));
        }
        if d.type_mask.bits() != TYPE_MASK_VELOCITY_YAW_RATE {
            return Err(SetpointError::Mask(d.type_mask.bits()));
        }
        let v = Self {
            vx_mps: d.vx,
            vy_mps: -d.vy,
            vz_mps: -d.vz,
            yaw_rate_radps: -d.yaw_rate,
        };
        if v.is_finite() {
            Ok(v)
        } else {
            Err(SetpointError::NonFinite)
        }
    }

    /// The same velocity in the local NED frame of an autopilot whose heading (yaw from
    /// north, clockwise) is `yaw_ned_rad`: the rotation PX4 applies to a body-NED
    /// setpoint. Returns (north, east, down) m/s.
    pub fn to_local_ned(&self, yaw_ned_rad: f64) -> [f64; 3] {
        let (s, c) = yaw_ned_rad.sin_cos();
        let (fwd, right) = (f64::from(self.vx_mps), -f64::from(self.vy_mps));
        [
            c * fwd - s * right,
            s * fwd + c * right,
            -f64::from(self.vz_mps),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tunnel_ipc::Reason;

    fn nominal(vx: f32, vy: f32, vz: f32, r: f32) -> CommandSample {
        let mut c = CommandSample::hover(1, 0, [0, 0], 0);
        c.mode = Mode::Nominal as u8;
        (c.vx_mps, c.vy_mps, c.vz_mps, c.yaw_rate_radps) = (vx, vy, vz, r);
        c
    }

    #[test]
    fn every_sign_is_pinned() {
        let v = HeadingVelocity::from_command(&nominal(1.5, 0.5, 0.25, 0.125));
        let d = v.to_setpoint(7, 1, 1);
        assert_eq!(d.vx, 1.5, "forward stays forward");
        assert_eq!(d.vy, -0.5, "left is −right");
        assert_eq!(d.vz, -0.25, "up is −down");
        assert_eq!(d.yaw_rate, -0.125, "counter-clockwise is −clockwise");
        let v = HeadingVelocity::from_command(&nominal(1.5, -0.5, -0.25, -0.125));
        let d = v.to_setpoint(7, 1, 1);
        assert_eq!((d.vx, d.vy, d.vz, d.yaw_rate), (1.5, 0.5, 0.25, 0.125));
    }

    #[test]
    fn frame_and_mask_select_body_velocity_and_yaw_rate() {
        let d = HeadingVelocity::HOVER.to_setpoint(0, 1, 1);
        assert_eq!(d.coordinate_frame as u8, 8);
        assert_eq!(d.type_mask.bits(), 1479);
        let keep = PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VX_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VY_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VZ_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_FORCE_SET;
        assert!(
            !d.type_mask.intersects(keep),
            "velocity and yaw rate are used"
        );
        assert_eq!(d.type_mask.bits() | keep.bits(), 0x0FFF);
    }

    #[test]
    fn hover_unknown_mode_and_non_finite_command_zero() {
        let mut c = nominal(1.0, 1.0, 1.0, 1.0);
        c.mode = Mode::Hover as u8;
        assert_eq!(HeadingVelocity::from_command(&c), HeadingVelocity::HOVER);
        c.mode = 9;
        assert_eq!(HeadingVelocity::from_command(&c), HeadingVelocity::HOVER);
        let mut c = nominal(1.0, f32::NAN, 0.0, 0.0);
        assert_eq!(HeadingVelocity::from_command(&c), HeadingVelocity::HOVER);
        c.vy_mps = 0.0;
        c.mode = Mode::Degraded as u8;
        c.reason = Reason::RECOVERING.0;
        assert_eq!(HeadingVelocity::from_command(&c).vx_mps, 1.0);
    }

    #[test]
    fn a_command_no_executive_could_send_is_hover() {
        for numbers in [
            [1e6, 0.0, 0.0, 0.0],
            [-0.5, 0.0, 0.0, 0.0],
            [1.0, 5.5, 0.0, 0.0],
            [1.0, 0.0, -40.0, 0.0],
            [1.0, 0.0, 0.0, 100.0],
            [1.0, 0.0, 0.0, f32::INFINITY],
        ] {
            let [vx, vy, vz, yaw] = numbers;
            let c = nominal(vx, vy, vz, yaw);
            assert_eq!(
                HeadingVelocity::from_command(&c),
                HeadingVelocity::HOVER,
                "{numbers:?}"
            );
        }
        // The largest command some configuration allows is forwarded as it is.
        let c = nominal(10.0, -5.0, 5.0, -core::f32::consts::TAU);
        assert_eq!(HeadingVelocity::from_command(&c).vz_mps, 5.0);
    }

    #[test]
    fn parsing_inverts_the_conversion_and_refuses_other_setpoints() {
        let v = HeadingVelocity {
            vx_mps: 1.0,
            vy_mps: -0.5,
            vz_mps: 0.3,
            yaw_rate_radps: 0.2,
        };
        let d = v.to_setpoint(0, 1, 1);
        assert_eq!(HeadingVelocity::from_setpoint(&d), Ok(v));
        let mut local = d.clone();
        local.coordinate_frame = MavFrame::MAV_FRAME_LOCAL_NED;
        assert!(matches!(
            HeadingVelocity::from_setpoint(&local),
            Err(SetpointError::Frame(_))
        ));
        let mut mask = d.clone();
        mask.type_mask = PositionTargetTypemask::from_bits_truncate(3527);
        assert_eq!(
            HeadingVelocity::from_setpoint(&mask),
            Err(SetpointError::Mask(3527))
        );
        let mut nan = d.clone();
        nan.vz = f32::INFINITY;
        assert_eq!(
            HeadingVelocity::from_setpoint(&nan),
            Err(SetpointError::NonFinite)
        );
    }

    #[test]
    fn heading_rotation_is_px4s() {
        let fwd_left = HeadingVelocity {
            vx_mps: 1.0,
            vy_mps: 1.0,
            ..HeadingVelocity::HOVER
        };
        // Heading north: forward is north, left is west.
        let n = fwd_left.to_local_ned(0.0);
        assert!((n[0] - 1.0).abs() < 1e-12 && (n[1] + 1.0).abs() < 1e-12);
        // Heading east: forward is east, left is north.
        let e = fwd_left.to_local_ned(core::f64::consts::FRAC_PI_2);
        assert!((e[0] - 1.0).abs() < 1e-12 && (e[1] - 1.0).abs() < 1e-12);
        let up = HeadingVelocity {
            vz_mps: 2.0,
            ..HeadingVelocity::HOVER
        };
        assert_eq!(up.to_local_ned(1.0)[2], -2.0);
    }
}
