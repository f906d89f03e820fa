//! 6-DOF rigid-body dynamics of the airframe, integrated in `f64` with RK4.
//!
//! State: world position and velocity, attitude quaternion (world ← body,
//! body FLU) and body angular rate. Inputs held constant over a step: the
//! rotors' total thrust along body z, their body torque, and an external world
//! force (gusts). Linear drag acts in the body frame; gravity is (0, 0, −g).

use super::params::{AirframeParams, G_MPS2};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// Kinematic state of the rigid body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Position of the centre of mass in the world frame, m.
    pub position_m: Vector3<f64>,
    /// Velocity in the world frame, m/s.
    pub velocity_mps: Vector3<f64>,
    /// Attitude, world ← body.
    pub attitude: UnitQuaternion<f64>,
    /// Angular rate in the body frame, rad/s.
    pub rate_radps: Vector3<f64>,
}

/// Force and torque inputs, constant over one integration step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Total rotor thrust along body +z, N.
    pub thrust_n: f64,
    /// Rotor torque in the body frame, N·m.
    pub torque_nm: Vector3<f64>,
    /// External force in the world frame (gusts), N.
    pub external_n: Vector3<f64>,
}

/// Constant body properties the derivative needs, precomputed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyModel {
    mass_kg: f64,
    inertia: Vector3<f64>,
    inertia_inv: Vector3<f64>,
    drag: Vector3<f64>,
    angular_drag: f64,
}

#[derive(Clone, Copy)]
struct Derivative {
    dp: Vector3<f64>,
    dv: Vector3<f64>,
    dq: Quaternion<f64>,
    dw: Vector3<f64>,
}

impl BodyModel {
    /// Takes mass, inertia and drag from the airframe parameters.
    pub fn new(a: &AirframeParams) -> Self {
        let inertia = Vector3::from(a.inertia_kgm2);
        Self {
            mass_kg: a.mass_kg,
            inertia,
            inertia_inv: inertia.map(|i| 1.0 / i),
            drag: Vector3::from(a.drag_n_per_mps),
            angular_drag: a.angular_drag_nm_per_radps,
        }
    }

    /// Principal inertia, kg·m².
    pub fn inertia(&self) -> Vector3<f64> {
        self.inertia
    }

    /// Non-gravitational force in the body frame (thrust, drag and the
    /// external force), N, for a body in `s` under `w`.
    pub fn body_force_n(&self, s: &BodyState, w: &Wrench) -> Vector3<f64> {
        let rot: Matrix3<f64> = *s.attitude.to_rotation_matrix().matrix();
        let v_body = rot.transpose() * s.velocity_mps;
        let drag = -self.drag.component_mul(&v_body);
        Vector3::new(0.0, 0.0, w.thrust_n) + drag + rot.transpose() * w.external_n
    }

    /// Specific force (what an ideal accelerometer at the centre of mass reads),
    /// body frame, m/s²: R^T (a − g) = non-gravitational force / m.
    pub fn specific_force_mps2(&self, s: &BodyState, w: &Wrench) -> Vector3<f64> {
        self.body_force_n(s, w) / self.mass_kg
    }

    fn derivative(&self, s: &BodyState, q: &Quaternion<f64>, w: &Wrench) -> Derivative {
        let unit = UnitQuaternion::new_unchecked(*q);
        let st = BodyState {
            attitude: unit,
            ..*s
        };
        let f_body = self.body_force_n(&st, w);
        let dv = unit * f_body / self.mass_kg - Vector3::new(0.0, 0.0, G_MPS2);
        let omega = s.rate_radps;
        let dq = q * Quaternion::new(0.0, omega.x, omega.y, omega.z) * 0.5;
        let i_omega = self.inertia.component_mul(&omega);
        let dw = (w.torque_nm - omega.cross(&i_omega) - omega * self.angular_drag)
            .component_mul(&self.inertia_inv);
        Derivative {
            dp: s.velocity_mps,
            dv,
            dq,
            dw,
        }
    }

    /// Advances `s` by `dt_s` with the classical fourth-order Runge–Kutta
    /// method, the wrench held constant; renormalises the quaternion.
    pub fn rk4_step(&self, s: &BodyState, w: &Wrench, dt_s: f64) -> BodyState {
        let q0 = *s.attitude.quaternion();
        let at = |base: &BodyState, q: &Quaternion<f64>, d: &Derivative, h: f64| {
            let st = BodyState {
                position_m: base.position_m + d.dp * h,
                velocity_mps: base.velocity_mps + d.dv * h,
                attitude: base.attitude,
                rate_radps: base.rate_radps + d.dw * h,
            };
            (st, q + d.dq * h)
        };
        let k1 = self.derivative(s, &q0, w);
        let (s2, q2) = at(s, &q0, &k1, 0.5 * dt_s);
        let k2 = self.derivative(&s2, &q2, w);
        let (s3, q3) = at(s, &q0, &k2, 0.5 * dt_s);
        let k3 = self.derivative(&s3, &q3, w);
        let (s4, q4) = at(s, &q0, &k3, dt_s);
        let k4 = self.derivative(&s4, &q4, w);
        let h6 = dt_s / 6.0;
        let q = q0 + (k1.dq + (k2.dq + k3.dq) * 2.0 + k4.dq) * h6;
        BodyState {
            position_m: s.position_m + (k1.dp + (k2.dp + k3.dp) * 2.0 + k4.dp) * h6,
            velocity_mps: s.velocity_mps + (k1.dv + (k2.dv + k3.dv) * 2.0 + k4.dv) * h6,
            attitude: UnitQuaternion::new_normalize(q),
            rate_radps: s.rate_radps + (k1.dw + (k2.dw + k3.dw) * 2.0 + k4.dw) * h6,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rest() -> BodyState {
        BodyState {
            position_m: Vector3::zeros(),
            velocity_mps: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            rate_radps: Vector3::zeros(),
        }
    }

    #[test]
    fn free_fall_matches_the_closed_form() {
        let m = BodyModel::new(&AirframeParams {
            drag_n_per_mps: [0.0; 3],
            ..AirframeParams::default()
        });
        let w = Wrench {
            thrust_n: 0.0,
            torque_nm: Vector3::zeros(),
            external_n: Vector3::zeros(),
        };
        let mut s = rest();
        for _ in 0..1000 {
            s = m.rk4_step(&s, &w, 1e-3);
        }
        assert!((s.position_m.z + 0.5 * G_MPS2).abs() < 1e-9);
        assert!((s.velocity_mps.z + G_MPS2).abs() < 1e-9);
        // An accelerometer in free fall reads zero.
        assert!(m.specific_force_mps2(&s, &w).norm() < 1e-12);
    }

    #[test]
    fn hover_thrust_balances_gravity_and_reads_plus_g() {
        let a = AirframeParams::default();
        let m = BodyModel::new(&a);
        let w = Wrench {
            thrust_n: a.mass_kg * G_MPS2,
            torque_nm: Vector3::zeros(),
            external_n: Vector3::zeros(),
        };
        let mut s = rest();
        for _ in 0..1000 {
            s = m.rk4_step(&s, &w, 1e-3);
        }
        assert!(s.position_m.norm() < 1e-12);
        let f = m.specific_force_mps2(&s, &w);
        assert!((f.z - G_MPS2).abs() < 1e-12 && f.xy().norm() < 1e-12);
    }

    #[test]
    fn torque_free_spin_conserves_angular_momentum_and_energy() {
        let a = AirframeParams {
            angular_drag_nm_per_radps: 0.0,
            ..AirframeParams::default()
        };
        let m = BodyModel::new(&a);
        let w = Wrench {
            thrust_n: 0.0,
            torque_nm: Vector3::zeros(),
            external_n: Vector3::zeros(),
        };
        let mut s = rest();
        s.rate_radps = Vector3::new(1.0, 0.5, 2.0);
        let momentum = |s: &BodyState| s.attitude * m.inertia().component_mul(&s.rate_radps);
        let energy = |s: &BodyState| s.rate_radps.dot(&m.inertia().component_mul(&s.rate_radps));
        let (l0, e0) = (momentum(&s), energy(&s));
        for _ in 0..5000 {
            s = m.rk4_step(&s, &w, 1e-3);
        }
        assert!((momentum(&s) - l0).norm() < 1e-9 * l0.norm().max(1.0));
        assert!((energy(&s) - e0).abs() < 1e-9);
    }
}
