//! Cascaded flight controller in the style of hector_quadrotor's velocity
//! interface: (position hold →) velocity → attitude → body rate → rotor thrusts.
//!
//! Like hector's Gazebo controllers it reads the true state of the plant; the
//! IMU model's noise only reaches the executive through the IMU samples.
//!
//! 1. Velocity loop (world frame): a_d = Kv·(v_d − v) + Ki·∫(v_d − v) + D·v_d/m
//!    (drag feed-forward) + r·ẑ × v_d (turn feed-forward), vertical
//!    acceleration clamped; the integrator runs only near the setpoint.
//! 2. Thrust vector f = m·(a_d + g·ẑ), its tilt limited; the wanted body z axis
//!    is f/|f|, the thrust is f projected on the present body z.
//! 3. Attitude: the wanted rotation from that axis and a yaw reference (the
//!    integral of the commanded yaw rate, kept near the actual yaw); error
//!    e_R = ½·vee(R_dᵀR − RᵀR_d) (Lee, Leok, McClamroch 2010) → rate command.
//! 4. Rate loop: τ = I·Kω·(ω_d − ω) + ω × Iω.
//!
//! So accelerating and turning tilt the body, as on a real multirotor.

use super::params::{ControllerGains, G_MPS2, QuadrotorParams};
use super::rigid_body::BodyState;
use nalgebra::{Matrix3, Vector3};

/// What the controller tracks this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setpoint {
    /// Velocity in the heading frame (x along the horizontal heading, z up), m/s, and yaw rate, rad/s.
    Velocity {
        /// (vx, vy, vz) in the heading frame, m/s.
        velocity_mps: Vector3<f64>,
        /// Yaw rate about world z, rad/s.
        yaw_rate_radps: f64,
    },
    /// Hold this world position at the present yaw reference.
    Position(Vector3<f64>),
}

/// Output of one controller update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// Wanted total thrust, N.
    pub thrust_n: f64,
    /// Wanted body torque, N·m.
    pub torque_nm: Vector3<f64>,
}

/// The vehicle's velocity-interface controller (velocity → attitude → rates →
/// rotor thrusts); its state is the velocity integrator and the yaw reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityController {
    gains: ControllerGains,
    mass_kg: f64,
    inertia: Vector3<f64>,
    drag: Vector3<f64>,
    integral: Vector3<f64>,
    yaw_ref_rad: f64,
}

/// Wraps an angle to (−π, π].
pub fn wrap_pi(a: f64) -> f64 {
    let two_pi = core::f64::consts::TAU;
    let mut r = a.rem_euclid(two_pi);
    if r > core::f64::consts::PI {
        r -= two_pi;
    }
    r
}

/// Yaw ψ of a rotation matrix R = Rz(ψ)·Ry(θ)·Rx(φ), rad.
pub fn yaw_of(r: &Matrix3<f64>) -> f64 {
    r[(1, 0)].atan2(r[(0, 0)])
}

impl VelocityController {
    /// A controller for `p`, its yaw reference at `yaw_rad`.
    pub fn new(p: &QuadrotorParams, yaw_rad: f64) -> Self {
        Self {
            gains: p.gains,
            mass_kg: p.airframe.mass_kg,
            inertia: Vector3::from(p.airframe.inertia_kgm2),
            drag: Vector3::from(p.airframe.drag_n_per_mps),
            integral: Vector3::zeros(),
            yaw_ref_rad: yaw_rad,
        }
    }

    /// Present yaw reference, rad.
    pub fn yaw_ref_rad(&self) -> f64 {
        self.yaw_ref_rad
    }

    /// One update of the cascade for state `s` and setpoint `sp`, step `dt_s`.
    pub fn update(&mut self, s: &BodyState, sp: &Setpoint, dt_s: f64) -> ControlOutput {
        let g = &self.gains;
        let rot: Matrix3<f64> = *s.attitude.to_rotation_matrix().matrix();
        let yaw = yaw_of(&rot);

        // Velocity setpoint in the world frame, and the yaw rate.
        let (mut v_d, yaw_rate) = match sp {
            Setpoint::Velocity {
                velocity_mps,
                yaw_rate_radps,
            } => {
                let (sy, cy) = yaw.sin_cos();
                let v = Vector3::new(
                    cy * velocity_mps.x - sy * velocity_mps.y,
                    sy * velocity_mps.x + cy * velocity_mps.y,
                    velocity_mps.z,
                );
                (
                    v,
                    yaw_rate_radps.clamp(-g.max_yaw_rate_radps, g.max_yaw_rate_radps),
                )
            }
            Setpoint::Position(hold) => {
                let mut v = (hold - s.position_m) * g.position_p;
                let n = v.norm();
                if n > g.hold_max_speed_mps {
                    v *= g.hold_max_speed_mps / n;
                }
                (v, 0.0)
            }
        };
        let n_xy = v_d.xy().norm();
        if n_xy > g.max_speed_xy_mps {
            let k = g.max_speed_xy_mps / n_xy;
            v_d.x *= k;
            v_d.y *= k;
        }
        v_d.z = v_d.z.clamp(-g.max_speed_z_mps, g.max_speed_z_mps);

        // 1. Velocity loop.
        let e_v = v_d - s.velocity_mps;
        let i_lim = if g.velocity_i > 0.0 {
            g.velocity_i_max_mps2 / g.velocity_i
        } else {
            0.0
        };
        // Conditional integration: only near the setpoint, so a step does not
        // wind the integrator up; it trims model errors, not transients.
        for i in 0..3 {
            if e_v[i].abs() < g.velocity_i_band_mps {
                self.integral[i] = (self.integral[i] + e_v[i] * dt_s).clamp(-i_lim, i_lim);
            }
        }
        // Drag feed-forward: the body-frame drag at the wanted velocity, in the world.
        let drag_ff = rot * self.drag.component_mul(&(rot.transpose() * v_d)) / self.mass_kg;
        // Turn feed-forward: a heading-frame velocity turns with the heading, so
        // the world setpoint changes at r·ẑ × v_d (the centripetal acceleration).
        let turn_ff = Vector3::new(-yaw_rate * v_d.y, yaw_rate * v_d.x, 0.0);
        let mut a_d = Vector3::new(
            g.velocity_p_xy * e_v.x,
            g.velocity_p_xy * e_v.y,
            g.velocity_p_z * e_v.z,
        ) + self.integral * g.velocity_i
            + drag_ff
            + turn_ff;
        a_d.z = a_d.z.clamp(-g.max_accel_down_mps2, g.max_accel_up_mps2);

        // 2. Thrust vector with the tilt limit.
        let mut f = (a_d + Vector3::new(0.0, 0.0, G_MPS2)) * self.mass_kg;
        f.z = f.z.max(0.1 * self.mass_kg * G_MPS2);
        let f_xy = f.xy().norm();
        let max_xy = f.z * g.max_tilt_rad.tan();
        if f_xy > max_xy {
            let k = max_xy / f_xy;
            f.x *= k;
            f.y *= k;
        }
        let b3_d = f.normalize();
        let b3 = rot.column(2).into_owned();
        let thrust_n = f.dot(&b3).max(0.0);

        // 3. Attitude loop with a yaw reference kept near the actual yaw.
        self.yaw_ref_rad = wrap_pi(self.yaw_ref_rad + yaw_rate * dt_s);
        let lead = wrap_pi(self.yaw_ref_rad - yaw).clamp(-g.max_yaw_error_rad, g.max_yaw_error_rad);
        self.yaw_ref_rad = wrap_pi(yaw + lead);
        let (sr, cr) = self.yaw_ref_rad.sin_cos();
        let b1_c = Vector3::new(cr, sr, 0.0);
        let b2_d = b3_d.cross(&b1_c).normalize();
        let b1_d = b2_d.cross(&b3_d);
        let r_d = Matrix3::from_columns(&[b1_d, b2_d, b3_d]);
        let e_m = (r_d.transpose() * rot - rot.transpose() * r_d) * 0.5;
        let e_r = Vector3::new(e_m[(2, 1)], e_m[(0, 2)], e_m[(1, 0)]);
        let ff = rot.transpose() * Vector3::new(0.0, 0.0, yaw_rate);
        let w_d = Vector3::new(
            (-g.attitude_p_xy * e_r.x + ff.x).clamp(-g.max_rate_xy_radps, g.max_rate_xy_radps),
            (-g.attitude_p_xy * e_r.y + ff.y).clamp(-g.max_rate_xy_radps, g.max_rate_xy_radps),
            (-g.attitude_p_z * e_r.z + ff.z).clamp(-g.max_rate_z_radps, g.max_rate_z_radps),
        );

        // 4. Rate loop.
        let w = s.rate_radps;
        let e_w = w_d - w;
        let alpha = Vector3::new(g.rate_p_xy * e_w.x, g.rate_p_xy * e_w.y, g.rate_p_z * e_w.z);
        let torque_nm =
            self.inertia.component_mul(&alpha) + w.cross(&self.inertia.component_mul(&w));

        ControlOutput {
            thrust_n,
            torque_nm,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn wrap_pi_stays_in_range() {
        for a in [
            -10.0,
            -3.2,
            -1.0,
            0.0,
            1.0,
            3.2,
            10.0,
            core::f64::consts::PI,
        ] {
            let w = wrap_pi(a);
            assert!(w > -core::f64::consts::PI - 1e-12 && w <= core::f64::consts::PI + 1e-12);
            assert!(
                ((a - w) / core::f64::consts::TAU).fract().abs() < 1e-9
                    || ((a - w) / core::f64::consts::TAU).fract().abs() > 1.0 - 1e-9
            );
        }
    }

    #[test]
    fn at_rest_asks_for_hover_thrust_and_no_torque() {
        let p = QuadrotorParams::default();
        let mut c = VelocityController::new(&p, 0.3);
        let s = BodyState {
            position_m: Vector3::zeros(),
            velocity_mps: Vector3::zeros(),
            attitude: UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3),
            rate_radps: Vector3::zeros(),
        };
        let out = c.update(&s, &Setpoint::Position(Vector3::zeros()), 1e-3);
        assert!((out.thrust_n - p.hover_thrust_n()).abs() < 1e-9);
        assert!(out.torque_nm.norm() < 1e-9);
    }

    #[test]
    fn forward_velocity_error_pitches_nose_down() {
        let p = QuadrotorParams::default();
        let mut c = VelocityController::new(&p, 0.0);
        let s = BodyState {
            position_m: Vector3::zeros(),
            velocity_mps: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            rate_radps: Vector3::zeros(),
        };
        let sp = Setpoint::Velocity {
            velocity_mps: Vector3::new(1.0, 0.0, 0.0),
            yaw_rate_radps: 0.0,
        };
        let out = c.update(&s, &sp, 1e-3);
        // Tilting body z toward +x is a positive rotation about body y.
        assert!(out.torque_nm.y > 0.0);
        assert!(out.torque_nm.x.abs() < 1e-9);
    }
}
