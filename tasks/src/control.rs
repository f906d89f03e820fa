//! Control: ψd and circle C → body velocity and yaw-rate command (paper,
//! "Estimating the Safest Spot and Speed" and "Avoiding restless motion").
//!
//! - yaw_rate = −kψ·ψd (turn back toward the axis);
//! - vy = ky·yc, vz = kz·zc, except in the deadband: while the safety circle
//!   (radius rsc, centred on the UAV at the origin) lies inside C, i.e.
//!   |c| + rsc ≤ rc, there is no lateral or vertical correction;
//! - vx by Eq. (1) with **R = rc / rsc**: vmax if R ≥ 1, vmax·R⁴ (never
//!   below vmin) if th < R < 1, vmin if R ≤ th. vmin is the law's floor, so
//!   vmin = vmax is a constant speed by Eq. (1) itself (what `tunnel fly
//!   --speed V` asks for), with its branch still reported. The paper prints
//!   R = rsc/rc, but it also states rsc < rc and "vmax if R ≥ 1", which only read consistently as
//!   rc/rsc (docs/DESIGN.md) — a bigger free circle must mean a faster flight;
//! - every output is clamped to its limit and slew-limited by its
//!   acceleration limit (relative to the previous command).
//!
//! ```
//! use tunnel_tasks::control::*;
//! use tunnel_tasks::polylabel::InscribedCircle;
//! let mut ctl = Controller::new(ControlConfig::default()).unwrap();
//! let c = InscribedCircle { center_m: [0.0, 0.0], radius_m: 2.0, converged: true, probed_cells: 40 };
//! let mut cmd = ctl.step(0.0, &c, 1.0 / 60.0).unwrap();
//! for _ in 0..600 { cmd = ctl.step(0.0, &c, 1.0 / 60.0).unwrap(); }
//! assert_eq!(cmd.vx_mps, 3.0);           // R = 2 / 0.8 ≥ 1 → vmax
//! assert_eq!(cmd.speed_branch, SpeedBranch::Max);
//! assert!(cmd.in_deadband && cmd.vy_mps == 0.0);
//! ```

use crate::polylabel::InscribedCircle;
use thiserror::Error;

/// Gains and limits of the [`Controller`].
///
/// Defaults: the paper's rough-tunnel speeds (vmax 3 m/s, vmin 1 m/s). The
/// paper gives no gains; these were tuned in closed loop on the bench
/// (`tunnel fly`, README) for a hector-like quadrotor of 80 cm span at 60 Hz:
/// kψ = 4 /s keeps the steady heading lag in a bend at ω/kψ (0.15 rad at
/// 0.6 rad/s, the tightest bend of the `eight` circuit at 3 m/s), and
/// ky = kz = 2 /s with |vy| ≤ 1.5 m/s corrects the drift that lag causes
/// before the airframe reaches the wall of a 1 m tunnel. Both are 15–30
/// frames long, slow against the frame rate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// Top forward speed vmax, m/s (paper: 3).
    pub vmax_mps: f32,
    /// Minimum forward speed vmin, m/s (paper: 1).
    pub vmin_mps: f32,
    /// Radius rsc of the safety circle around the UAV, m: the quadrotor's
    /// half span (0.4 m) plus 0.4 m margin.
    pub rsc_m: f32,
    /// Threshold th of R = rc/rsc at and below which vx = vmin; the default
    /// 0.76 makes Eq. (1) continuous there (3·0.76⁴ ≈ 1.0 = vmin).
    pub th: f32,
    /// Yaw gain kψ, 1/s (yaw_rate = −kψ·ψd; 0.17 s time constant; tuned in closed loop, see README).
    pub k_psi: f32,
    /// Lateral gain ky, 1/s (vy = ky·yc; 0.5 s time constant).
    pub ky: f32,
    /// Vertical gain kz, 1/s (vz = kz·zc).
    pub kz: f32,
    /// Limit on |vy|, m/s.
    pub max_vy_mps: f32,
    /// Limit on |vz|, m/s.
    pub max_vz_mps: f32,
    /// Limit on |yaw_rate|, rad/s.
    pub max_yaw_rate_radps: f32,
    /// Limit on the change of vx per second, m/s².
    pub max_accel_x_mps2: f32,
    /// Limit on the change of vy and vz per second, m/s².
    pub max_accel_yz_mps2: f32,
    /// Limit on the change of yaw rate per second, rad/s².
    pub max_yaw_accel_radps2: f32,
    /// Longest accepted dt, s (longer: the step is rejected).
    pub max_dt_s: f32,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            vmax_mps: 3.0,
            vmin_mps: 1.0,
            rsc_m: 0.8,
            th: 0.76,
            k_psi: 6.0,
            ky: 2.0,
            kz: 2.0,
            max_vy_mps: 1.5,
            max_vz_mps: 1.0,
            max_yaw_rate_radps: 2.5,
            max_accel_x_mps2: 2.0,
            max_accel_yz_mps2: 3.0,
            max_yaw_accel_radps2: 8.0,
            max_dt_s: 0.1,
        }
    }
}

/// Errors of [`ControlConfig::validate`].
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ControlConfigError {
    /// A field is NaN, infinite or negative (all must be finite and ≥ 0).
    #[error("field `{0}` must be finite and >= 0")]
    NotFiniteNonNegative(&'static str),
    /// rsc must be > 0 (it divides rc).
    #[error("rsc_m must be > 0")]
    ZeroSafetyRadius,
    /// Need vmin ≤ vmax.
    #[error("vmin_mps must not exceed vmax_mps")]
    SpeedOrder,
    /// Need 0 < th < 1 (else a branch of Eq. (1) is empty).
    #[error("th must lie in (0, 1)")]
    Threshold,
    /// vmax, every limit and max_dt_s must be finite and > 0 (a zero vmax
    /// never flies, a zero limit freezes the output).
    #[error("field `{0}` must be finite and > 0")]
    ZeroLimit(&'static str),
    /// A field is above its upper bound ([`ControlConfig::UPPER_BOUNDS`]).
    #[error("field `{0}` must be at most {1}")]
    AboveBound(&'static str, f32),
}

impl ControlConfig {
    /// Checks the configuration before the first frame.
    pub fn validate(&self) -> Result<(), ControlConfigError> {
        let fields = [
            ("vmax_mps", self.vmax_mps),
            ("vmin_mps", self.vmin_mps),
            ("rsc_m", self.rsc_m),
            ("th", self.th),
            ("k_psi", self.k_psi),
            ("ky", self.ky),
            ("kz", self.kz),
            ("max_vy_mps", self.max_vy_mps),
            ("max_vz_mps", self.max_vz_mps),
            ("max_yaw_rate_radps", self.max_yaw_rate_radps),
            ("max_accel_x_mps2", self.max_accel_x_mps2),
            ("max_accel_yz_mps2", self.max_accel_yz_mps2),
            ("max_yaw_accel_radps2", self.max_yaw_accel_radps2),
            ("max_dt_s", self.max_dt_s),
        ];
        // vmax and every limit first: a zero vmax never flies, whatever vmin says.
        let mut limits = fields[..1].iter().chain(&fields[7..]);
        if let Some((name, _)) = limits.find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return Err(ControlConfigError::ZeroLimit(name));
        }
        if let Some((name, _)) = fields.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
            return Err(ControlConfigError::NotFiniteNonNegative(name));
        }
        if self.rsc_m <= 0.0 {
            return Err(ControlConfigError::ZeroSafetyRadius);
        }
        if self.vmin_mps > self.vmax_mps {
            return Err(ControlConfigError::SpeedOrder);
        }
        if !(self.th > 0.0 && self.th < 1.0) {
            return Err(ControlConfigError::Threshold);
        }
        for (name, bound) in Self::UPPER_BOUNDS {
            if let Some((_, v)) = fields.iter().find(|(n, _)| *n == name)
                && *v > bound
            {
                return Err(ControlConfigError::AboveBound(name, bound));
            }
        }
        Ok(())
    }

    /// Upper bounds of the speeds, limits and time step. vmax ≤ 10 m/s: the
    /// 30 m LiDAR range covers the 25 m a 2 m/s² deceleration needs from it;
    /// |vy|, |vz| ≤ 5 m/s (a lateral correction faster than that crosses a
    /// 2 m tunnel in under a second); yaw rate ≤ 2π rad/s; accelerations
    /// ≤ 20 m/s² (2 g, beyond a quadrotor's authority); yaw acceleration ≤
    /// 50 rad/s²; max_dt_s ≤ 1 s (a longer step is no control). The gains'
    /// bounds depend on the frame rate and are the executive's
    /// (`Config::validate`).
    pub const UPPER_BOUNDS: [(&'static str, f32); 9] = [
        ("vmax_mps", Self::VMAX_BOUND_MPS),
        ("rsc_m", 5.0),
        ("max_vy_mps", Self::LATERAL_BOUND_MPS),
        ("max_vz_mps", Self::LATERAL_BOUND_MPS),
        ("max_yaw_rate_radps", Self::YAW_RATE_BOUND_RADPS),
        ("max_accel_x_mps2", 20.0),
        ("max_accel_yz_mps2", 20.0),
        ("max_yaw_accel_radps2", 50.0),
        ("max_dt_s", 1.0),
    ];

    /// The bound on `vmax_mps`, m/s.
    pub const VMAX_BOUND_MPS: f32 = 10.0;
    /// The bound on `max_vy_mps` and `max_vz_mps`, m/s.
    pub const LATERAL_BOUND_MPS: f32 = 5.0;
    /// The bound on `max_yaw_rate_radps`, rad/s.
    pub const YAW_RATE_BOUND_RADPS: f32 = core::f32::consts::TAU;

    /// Whether (vx, vy, vz, yaw rate) is a command some valid configuration
    /// could give: 0 ≤ vx ≤ the bound on `vmax_mps`, |vy|, |vz| and the yaw
    /// rate within the bounds on their limits. False for NaN.
    pub fn within_upper_bounds(v: [f32; 4]) -> bool {
        let [vx, vy, vz, yaw] = v;
        (0.0..=Self::VMAX_BOUND_MPS).contains(&vx)
            && vy.abs() <= Self::LATERAL_BOUND_MPS
            && vz.abs() <= Self::LATERAL_BOUND_MPS
            && yaw.abs() <= Self::YAW_RATE_BOUND_RADPS
    }
}

/// Which branch of Eq. (1) set vx.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpeedBranch {
    /// R ≥ 1: vmax.
    Max,
    /// th < R < 1: vmax·R⁴.
    Scaled,
    /// R ≤ th: vmin.
    Min,
    /// The speed override was active: vx = V.
    Override,
}

/// Errors of [`Controller::step`] (the state is left unchanged).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum ControlError {
    /// ψd, the centre or the radius of C is NaN or infinite, or rc < 0.
    #[error("psi_d or circle C is not finite")]
    NonFiniteInput,
    /// dt is not in (0, max_dt_s].
    #[error("dt is not in (0, max_dt_s]")]
    InvalidDt,
}

/// Errors of [`Controller::set_speed_override`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum SpeedOverrideError {
    /// The override speed must be finite and ≥ 0.
    #[error("override speed must be finite and >= 0")]
    Invalid,
}

/// The command of one frame, in the body frame (FLU).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityCommand {
    /// Forward velocity, m/s.
    pub vx_mps: f32,
    /// Lateral velocity (left), m/s.
    pub vy_mps: f32,
    /// Vertical velocity (up), m/s.
    pub vz_mps: f32,
    /// Yaw rate, rad/s.
    pub yaw_rate_radps: f32,
    /// R = rc / rsc of this frame.
    pub r_ratio: f32,
    /// True when the safety circle lay inside C and no y/z correction was
    /// made (never while centring: [`Controller::set_centring`]).
    pub in_deadband: bool,
    /// The Eq. (1) branch that set the vx target.
    pub speed_branch: SpeedBranch,
}

/// The control task: configuration, speed override and the previous command
/// (for the acceleration limits).
#[derive(Debug, Clone)]
pub struct Controller {
    config: ControlConfig,
    speed_override_mps: Option<f32>,
    centring: bool,
    last: [f32; 4],
}

impl Controller {
    /// A controller starting from rest (previous command all zero).
    pub fn new(config: ControlConfig) -> Result<Self, ControlConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            speed_override_mps: None,
            centring: false,
            last: [0.0; 4],
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &ControlConfig {
        &self.config
    }

    /// Sets (Some(V)) or clears (None) the speed override: with it, vmin =
    /// vmax = V, so vx = V whatever R (degraded mode, constant-speed trials).
    pub fn set_speed_override(&mut self, speed_mps: Option<f32>) -> Result<(), SpeedOverrideError> {
        if speed_mps.is_some_and(|v| !(v.is_finite() && v >= 0.0)) {
            return Err(SpeedOverrideError::Invalid);
        }
        self.speed_override_mps = speed_mps;
        Ok(())
    }

    /// Sets whether the UAV is held at C's centre whatever the deadband
    /// (true: vy = ky·yc and vz = kz·zc always) or, as by the paper, only
    /// corrected once the safety circle leaves C (false, the default).
    pub fn set_centring(&mut self, on: bool) {
        self.centring = on;
    }

    /// Forgets the previous command (e.g. after the executive sent Hover):
    /// the slew limits start again from `last` = (vx, vy, vz, yaw_rate).
    pub fn reset(&mut self, last: [f32; 4]) {
        self.last = last.map(|v| if v.is_finite() { v } else { 0.0 });
    }

    /// The forward-speed target of Eq. (1) for R = rc/rsc (before limits).
    pub fn speed_target(&self, r_ratio: f32) -> (f32, SpeedBranch) {
        let c = &self.config;
        if let Some(v) = self.speed_override_mps {
            return (v, SpeedBranch::Override);
        }
        if r_ratio >= 1.0 {
            (c.vmax_mps, SpeedBranch::Max)
        } else if r_ratio > c.th {
            // vmin is the law's floor: vmax·R⁴ dips below it just above th
            // unless vmax·th⁴ = vmin exactly.
            let v = (c.vmax_mps * r_ratio.powi(4)).max(c.vmin_mps);
            (v, SpeedBranch::Scaled)
        } else {
            (c.vmin_mps, SpeedBranch::Min)
        }
    }

    /// One frame: `psi_d_rad` (ψd), circle C (in the UAV's section frame) and
    /// the time since the previous step `dt_s`.
    pub fn step(
        &mut self,
        psi_d_rad: f32,
        circle: &InscribedCircle,
        dt_s: f32,
    ) -> Result<VelocityCommand, ControlError> {
        let [yc, zc] = circle.center_m;
        let rc = circle.radius_m;
        if !(psi_d_rad.is_finite()
            && yc.is_finite()
            && zc.is_finite()
            && rc.is_finite()
            && rc >= 0.0)
        {
            return Err(ControlError::NonFiniteInput);
        }
        let c = self.config;
        if !(dt_s > 0.0 && dt_s <= c.max_dt_s) {
            return Err(ControlError::InvalidDt);
        }
        let r_ratio = rc / c.rsc_m;
        let (vx_target, speed_branch) = self.speed_target(r_ratio);
        let in_deadband = !self.centring && yc.hypot(zc) + c.rsc_m <= rc;
        let (vy_target, vz_target) = if in_deadband {
            (0.0, 0.0)
        } else {
            (c.ky * yc, c.kz * zc)
        };
        let targets = [
            vx_target,
            vy_target.clamp(-c.max_vy_mps, c.max_vy_mps),
            vz_target.clamp(-c.max_vz_mps, c.max_vz_mps),
            (-c.k_psi * psi_d_rad).clamp(-c.max_yaw_rate_radps, c.max_yaw_rate_radps),
        ];
        let slew = [
            c.max_accel_x_mps2 * dt_s,
            c.max_accel_yz_mps2 * dt_s,
            c.max_accel_yz_mps2 * dt_s,
            c.max_yaw_accel_radps2 * dt_s,
        ];
        for k in 0..4 {
            self.last[k] += (targets[k] - self.last[k]).clamp(-slew[k], slew[k]);
        }
        let [vx_mps, vy_mps, vz_mps, yaw_rate_radps] = self.last;
        Ok(VelocityCommand {
            vx_mps,
            vy_mps,
            vz_mps,
            yaw_rate_radps,
            r_ratio,
            in_deadband,
            speed_branch,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(yc: f32, zc: f32, rc: f32) -> InscribedCircle {
        InscribedCircle {
            center_m: [yc, zc],
            radius_m: rc,
            converged: true,
            probed_cells: 1,
        }
    }

    /// Runs long enough for every slew limit to settle.
    fn settle(ctl: &mut Controller, psi: f32, c: &InscribedCircle) -> VelocityCommand {
        let mut cmd = ctl.step(psi, c, 1.0 / 60.0).unwrap();
        for _ in 0..600 {
            cmd = ctl.step(psi, c, 1.0 / 60.0).unwrap();
        }
        cmd
    }

    #[test]
    fn vmin_is_the_floor_of_eq1_so_vmin_equal_to_vmax_is_a_constant_speed() {
        // th = 0.7: just above it, vmax·R⁴ = 3·0.72⁴ ≈ 0.81 < vmin = 1.
        let low_th = ControlConfig {
            th: 0.7,
            ..ControlConfig::default()
        };
        let ctl = Controller::new(low_th).unwrap();
        for k in 0..=1000 {
            let r = k as f32 * 0.002;
            let (v, _) = ctl.speed_target(r);
            assert!(v >= 1.0, "R = {r}: vx {v} below vmin");
        }
        let (v, branch) = ctl.speed_target(0.72);
        assert_eq!((v, branch), (1.0, SpeedBranch::Scaled));
        // vmin = vmax = 2: every R gives 2 m/s, by Eq. (1), no override.
        let constant = ControlConfig {
            vmin_mps: 2.0,
            vmax_mps: 2.0,
            ..ControlConfig::default()
        };
        let ctl = Controller::new(constant).unwrap();
        for r in [0.1, 0.76, 0.8, 0.9, 0.99, 1.0, 3.0] {
            let (v, branch) = ctl.speed_target(r);
            assert_eq!(v, 2.0, "R = {r}");
            assert_ne!(branch, SpeedBranch::Override);
        }
    }

    #[test]
    fn every_branch_of_eq1() {
        let cfg = ControlConfig::default();
        let mut ctl = Controller::new(cfg).unwrap();
        // R ≥ 1 (R = 1 exactly included).
        let cmd = settle(&mut ctl, 0.0, &circle(0.0, 0.0, cfg.rsc_m));
        assert_eq!((cmd.speed_branch, cmd.vx_mps), (SpeedBranch::Max, 3.0));
        // th < R < 1.
        let r = 0.9;
        let cmd = settle(&mut ctl, 0.0, &circle(0.0, 0.0, r * cfg.rsc_m));
        assert_eq!(cmd.speed_branch, SpeedBranch::Scaled);
        assert!((cmd.vx_mps - 3.0 * r.powi(4)).abs() < 1e-5);
        assert!((cmd.r_ratio - r).abs() < 1e-6);
        // R = th exactly, and below.
        assert_eq!(ctl.speed_target(cfg.th), (1.0, SpeedBranch::Min));
        assert_eq!(ctl.speed_target(1.0), (3.0, SpeedBranch::Max));
        let cmd = settle(&mut ctl, 0.0, &circle(0.0, 0.0, 0.1));
        assert_eq!((cmd.speed_branch, cmd.vx_mps), (SpeedBranch::Min, 1.0));
        // Override: vmin = vmax = V.
        ctl.set_speed_override(Some(5.0)).unwrap();
        let cmd = settle(&mut ctl, 0.0, &circle(0.0, 0.0, 0.1));
        assert_eq!((cmd.speed_branch, cmd.vx_mps), (SpeedBranch::Override, 5.0));
        assert_eq!(
            ctl.set_speed_override(Some(f32::NAN)),
            Err(SpeedOverrideError::Invalid)
        );
    }

    #[test]
    fn deadband_and_proportional_yz() {
        let cfg = ControlConfig::default();
        let mut ctl = Controller::new(cfg).unwrap();
        // |c| + rsc = 0.3 + 0.8 ≤ 1.2: inside → no correction.
        let cmd = settle(&mut ctl, 0.0, &circle(0.3, 0.0, 1.2));
        assert!(cmd.in_deadband && cmd.vy_mps == 0.0 && cmd.vz_mps == 0.0);
        // Exactly on the edge still counts as inside.
        let cmd = settle(&mut ctl, 0.0, &circle(0.0, 0.5, 0.5 + cfg.rsc_m));
        assert!(cmd.in_deadband);
        // Outside: vy = ky·yc, vz = kz·zc.
        let cmd = settle(&mut ctl, 0.0, &circle(0.5, -0.3, 1.2));
        assert!(!cmd.in_deadband);
        assert!(
            (cmd.vy_mps - cfg.ky * 0.5).abs() < 1e-5 && (cmd.vz_mps + cfg.kz * 0.3).abs() < 1e-5
        );
        // Clamped to the lateral limit.
        let cmd = settle(&mut ctl, 0.0, &circle(3.0, 0.0, 1.2));
        assert_eq!(cmd.vy_mps, cfg.max_vy_mps);
        // Centring: held at C's centre inside the deadband too, until cleared.
        ctl.set_centring(true);
        let cmd = settle(&mut ctl, 0.0, &circle(0.3, -0.2, 1.2));
        assert!(!cmd.in_deadband);
        assert!(
            (cmd.vy_mps - cfg.ky * 0.3).abs() < 1e-5 && (cmd.vz_mps + cfg.kz * 0.2).abs() < 1e-5
        );
        ctl.set_centring(false);
        assert!(settle(&mut ctl, 0.0, &circle(0.3, -0.2, 1.2)).in_deadband);
    }

    #[test]
    fn yaw_sign_limits_and_slew() {
        let cfg = ControlConfig::default();
        let mut ctl = Controller::new(cfg).unwrap();
        let c = circle(0.0, 0.0, 2.0);
        let first = ctl.step(0.2, &c, 0.01).unwrap();
        // Slew: from rest, at most accel·dt per step.
        assert!((first.vx_mps - cfg.max_accel_x_mps2 * 0.01).abs() < 1e-6);
        assert!((first.yaw_rate_radps + cfg.max_yaw_accel_radps2 * 0.01).abs() < 1e-6);
        let cmd = settle(&mut ctl, 0.2, &c);
        assert!((cmd.yaw_rate_radps + cfg.k_psi * 0.2).abs() < 1e-5);
        let cmd = settle(&mut ctl, -3.0, &c);
        assert_eq!(cmd.yaw_rate_radps, cfg.max_yaw_rate_radps);
    }

    #[test]
    fn rejects_bad_input_and_config() {
        let mut ctl = Controller::new(ControlConfig::default()).unwrap();
        let before = ctl.clone().last;
        assert_eq!(
            ctl.step(f32::NAN, &circle(0.0, 0.0, 1.0), 0.01),
            Err(ControlError::NonFiniteInput)
        );
        assert_eq!(
            ctl.step(0.0, &circle(0.0, f32::INFINITY, 1.0), 0.01),
            Err(ControlError::NonFiniteInput)
        );
        assert_eq!(
            ctl.step(0.0, &circle(0.0, 0.0, 1.0), 0.0),
            Err(ControlError::InvalidDt)
        );
        assert_eq!(
            ctl.step(0.0, &circle(0.0, 0.0, 1.0), 1.0),
            Err(ControlError::InvalidDt)
        );
        assert_eq!(ctl.last, before);
        let bad = ControlConfig {
            th: 1.0,
            ..Default::default()
        };
        assert_eq!(bad.validate(), Err(ControlConfigError::Threshold));
        let bad = ControlConfig {
            vmin_mps: 4.0,
            ..Default::default()
        };
        assert_eq!(bad.validate(), Err(ControlConfigError::SpeedOrder));
        let bad = ControlConfig {
            ky: f32::NAN,
            ..Default::default()
        };
        assert_eq!(
            bad.validate(),
            Err(ControlConfigError::NotFiniteNonNegative("ky"))
        );
        let bad = ControlConfig {
            rsc_m: 0.0,
            ..Default::default()
        };
        assert_eq!(bad.validate(), Err(ControlConfigError::ZeroSafetyRadius));
        let bad = ControlConfig {
            max_accel_x_mps2: 0.0,
            ..Default::default()
        };
        assert_eq!(
            bad.validate(),
            Err(ControlConfigError::ZeroLimit("max_accel_x_mps2"))
        );
        let bad = ControlConfig {
            vmax_mps: 30.0,
            ..Default::default()
        };
        assert_eq!(
            bad.validate(),
            Err(ControlConfigError::AboveBound("vmax_mps", 10.0))
        );
        assert!(ControlConfig::default().validate().is_ok());
    }
}
