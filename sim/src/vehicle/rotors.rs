//! The four rotors of the X airframe: mixing a wanted thrust and torque into
//! per-rotor thrusts within their limits, and each rotor's first-order lag.
//!
//! Rotors sit at 45°, 135°, 225° and 315° around body z (front-left,
//! rear-left, rear-right, front-right) at `arm_m`; a rotor of thrust f at
//! r = (rx, ry, 0) gives the torque (ry·f, −rx·f, s·k·f) with spin sign
//! s = +1, −1, +1, −1. Saturation keeps thrust, roll and pitch first and gives
//! up yaw torque, then clips each rotor to [0, f_max].

use super::params::AirframeParams;
use nalgebra::{Matrix4, Vector3, Vector4};
use thiserror::Error;

/// Why a rotor set could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum RotorError {
    /// The mixing matrix is singular (zero arm or zero torque coefficient).
    #[error("rotor mixing matrix is singular")]
    Singular,
}

/// Mixer and rotor states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotors {
    /// Maps rotor thrusts to (thrust, τx, τy, τz).
    allocation: Matrix4<f64>,
    /// Its inverse: wrench to rotor thrusts.
    mixing: Matrix4<f64>,
    max_thrust_n: f64,
    /// Per-step fraction of the gap to the command a rotor closes.
    lag_alpha: f64,
    thrust_n: Vector4<f64>,
}

impl Rotors {
    /// Builds the mixer for `a`, rotors already at `initial_each_n` thrust,
    /// for an integration step of `dt_s`.
    pub fn new(a: &AirframeParams, dt_s: f64, initial_each_n: f64) -> Result<Self, RotorError> {
        let d = a.arm_m * core::f64::consts::FRAC_1_SQRT_2;
        let k = a.rotor_torque_per_thrust_m;
        // Columns: rotors at 45°, 135°, 225°, 315°: (rx, ry) = (d,d), (−d,d), (−d,−d), (d,−d).
        let allocation = Matrix4::new(
            1.0, 1.0, 1.0, 1.0, //
            d, d, -d, -d, //
            -d, d, d, -d, //
            k, -k, k, -k,
        );
        let mixing = allocation.try_inverse().ok_or(RotorError::Singular)?;
        let f = initial_each_n.clamp(0.0, a.rotor_max_thrust_n);
        Ok(Self {
            allocation,
            mixing,
            max_thrust_n: a.rotor_max_thrust_n,
            lag_alpha: 1.0 - (-dt_s / a.rotor_time_constant_s).exp(),
            thrust_n: Vector4::repeat(f),
        })
    }

    /// Per-rotor thrust commands for the wanted total thrust and body torque,
    /// within [0, f_max]; yaw torque is scaled down first when they do not fit.
    pub fn mix(&self, thrust_n: f64, torque_nm: &Vector3<f64>) -> Vector4<f64> {
        let base = self.mixing * Vector4::new(thrust_n, torque_nm.x, torque_nm.y, 0.0);
        let yaw = self.mixing * Vector4::new(0.0, 0.0, 0.0, torque_nm.z);
        // Largest k in [0, 1] with base + k·yaw inside [0, f_max] for every rotor.
        let mut k: f64 = 1.0;
        for i in 0..4 {
            let (b, y) = (base[i], yaw[i]);
            if y > 0.0 && b + y > self.max_thrust_n {
                k = k.min(((self.max_thrust_n - b) / y).max(0.0));
            } else if y < 0.0 && b + y < 0.0 {
                k = k.min((-b / y).max(0.0));
            }
        }
        (base + yaw * k).map(|f| {
            if f.is_finite() {
                f.clamp(0.0, self.max_thrust_n)
            } else {
                0.0
            }
        })
    }

    /// Moves each rotor one step toward its command (first-order lag).
    pub fn step(&mut self, command_n: &Vector4<f64>) {
        self.thrust_n += (command_n - self.thrust_n) * self.lag_alpha;
    }

    /// Present rotor thrusts, N.
    pub fn thrust_n(&self) -> [f64; 4] {
        self.thrust_n.into()
    }

    /// Present total thrust (N) and body torque (N·m) of the rotors.
    pub fn wrench(&self) -> (f64, Vector3<f64>) {
        let w = self.allocation * self.thrust_n;
        (w[0], Vector3::new(w[1], w[2], w[3]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mixing_inverts_allocation_inside_limits() {
        let a = AirframeParams::default();
        let mut r = Rotors::new(&a, 1e-3, 0.0).unwrap_or_else(|e| panic!("{e}"));
        let torque = Vector3::new(0.1, -0.2, 0.05);
        let cmd = r.mix(15.0, &torque);
        for _ in 0..2000 {
            r.step(&cmd);
        }
        let (t, tau) = r.wrench();
        assert!((t - 15.0).abs() < 1e-6);
        assert!((tau - torque).norm() < 1e-6);
    }

    #[test]
    fn saturation_gives_up_yaw_and_respects_limits() {
        let a = AirframeParams::default();
        let r = Rotors::new(&a, 1e-3, 0.0).unwrap_or_else(|e| panic!("{e}"));
        let cmd = r.mix(
            4.0 * a.rotor_max_thrust_n * 0.95,
            &Vector3::new(0.0, 0.0, 1.0),
        );
        for f in cmd.iter() {
            assert!((0.0..=a.rotor_max_thrust_n).contains(f));
        }
        let total: f64 = cmd.iter().sum();
        assert!((total - 4.0 * a.rotor_max_thrust_n * 0.95).abs() < 1e-9);
    }

    #[test]
    fn roll_torque_comes_from_the_right_side() {
        let a = AirframeParams::default();
        let r = Rotors::new(&a, 1e-3, 0.0).unwrap_or_else(|e| panic!("{e}"));
        // Positive roll (right side down, left side up) needs more thrust on the left (+y) rotors.
        let cmd = r.mix(14.0, &Vector3::new(0.2, 0.0, 0.0));
        assert!(cmd[0] > cmd[3] && cmd[1] > cmd[2]);
    }
}
