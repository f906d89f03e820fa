//! Airframe, controller and integration parameters of the simulated quadrotor.
//!
//! Defaults follow the paper's `hector_quadrotor` (Sec. "Simulations"): inertia
//! ixx = iyy = 0.01152, izz = 0.0218 kg·m², 80 cm span, and hector's mass of
//! 1.477 kg. Everything else (rotor limits, drag, gains) is chosen here and
//! documented on each field.

use thiserror::Error;

/// Standard gravity, m/s² (world z is up, so gravity is (0, 0, −G_MPS2)).
pub const G_MPS2: f64 = 9.81;

/// Physical parameters of the airframe (X configuration, four rotors).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirframeParams {
    /// Total mass, kg (hector_quadrotor: 1.477).
    pub mass_kg: f64,
    /// Principal moments of inertia about body x, y, z, kg·m² (paper: 0.01152, 0.01152, 0.0218).
    pub inertia_kgm2: [f64; 3],
    /// Distance from the centre of mass to each rotor hub, m. With 0.125 m
    /// propeller radius, 0.275 m gives the paper's 0.8 m tip-to-tip span.
    pub arm_m: f64,
    /// Half of the tip-to-tip span, m: the radius of the collision sphere.
    pub half_span_m: f64,
    /// Maximum thrust of one rotor, N. Default: 4 rotors give 2.2·m·g in total.
    pub rotor_max_thrust_n: f64,
    /// Yaw reaction torque per newton of rotor thrust, m.
    pub rotor_torque_per_thrust_m: f64,
    /// First-order time constant of a rotor's thrust response, s.
    pub rotor_time_constant_s: f64,
    /// Linear drag force per unit body velocity along body x, y, z, N/(m/s).
    pub drag_n_per_mps: [f64; 3],
    /// Linear aerodynamic damping torque per unit body rate, N·m/(rad/s).
    pub angular_drag_nm_per_radps: f64,
}

impl Default for AirframeParams {
    fn default() -> Self {
        let mass_kg = 1.477;
        Self {
            mass_kg,
            inertia_kgm2: [0.01152, 0.01152, 0.0218],
            arm_m: 0.275,
            half_span_m: 0.4,
            rotor_max_thrust_n: 2.2 * mass_kg * G_MPS2 / 4.0,
            rotor_torque_per_thrust_m: 0.016,
            rotor_time_constant_s: 0.02,
            drag_n_per_mps: [0.25, 0.25, 0.4],
            angular_drag_nm_per_radps: 0.002,
        }
    }
}

/// Gains and limits of the cascaded velocity → attitude → rate controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerGains {
    /// Position-hold gain (hold mode only): commanded velocity per metre of error, 1/s.
    pub position_p: f64,
    /// Largest velocity the position hold commands, m/s.
    pub hold_max_speed_mps: f64,
    /// Velocity loop proportional gain, horizontal, (m/s²)/(m/s).
    pub velocity_p_xy: f64,
    /// Velocity loop proportional gain, vertical, (m/s²)/(m/s).
    pub velocity_p_z: f64,
    /// Velocity loop integral gain (all axes), (m/s²)/m.
    pub velocity_i: f64,
    /// Largest acceleration the velocity integrator may contribute, m/s².
    pub velocity_i_max_mps2: f64,
    /// The integrator of an axis runs only while its velocity error is below this, m/s.
    pub velocity_i_band_mps: f64,
    /// Largest commanded horizontal speed, m/s (commands beyond are clamped).
    pub max_speed_xy_mps: f64,
    /// Largest commanded vertical speed, m/s.
    pub max_speed_z_mps: f64,
    /// Largest commanded yaw rate, rad/s.
    pub max_yaw_rate_radps: f64,
    /// Largest upward acceleration asked of the thrust, m/s².
    pub max_accel_up_mps2: f64,
    /// Largest downward acceleration asked of the thrust, m/s².
    pub max_accel_down_mps2: f64,
    /// Largest tilt of the body z axis from vertical, rad.
    pub max_tilt_rad: f64,
    /// Attitude gain about body x and y: rate per radian of error, 1/s.
    pub attitude_p_xy: f64,
    /// Attitude (yaw) gain about body z, 1/s.
    pub attitude_p_z: f64,
    /// Largest yaw-reference lead over the actual yaw, rad.
    pub max_yaw_error_rad: f64,
    /// Largest commanded roll and pitch rate, rad/s.
    pub max_rate_xy_radps: f64,
    /// Largest commanded yaw rate of the rate loop, rad/s.
    pub max_rate_z_radps: f64,
    /// Rate loop gain about x and y: angular acceleration per rad/s of error, 1/s.
    pub rate_p_xy: f64,
    /// Rate loop gain about z, 1/s.
    pub rate_p_z: f64,
}

impl Default for ControllerGains {
    fn default() -> Self {
        Self {
            position_p: 1.2,
            hold_max_speed_mps: 1.0,
            velocity_p_xy: 4.0,
            velocity_p_z: 4.0,
            velocity_i: 1.0,
            velocity_i_max_mps2: 2.0,
            velocity_i_band_mps: 0.2,
            max_speed_xy_mps: 10.0,
            max_speed_z_mps: 3.0,
            max_yaw_rate_radps: 3.0,
            max_accel_up_mps2: 8.0,
            max_accel_down_mps2: 6.0,
            max_tilt_rad: 35f64.to_radians(),
            attitude_p_xy: 10.0,
            attitude_p_z: 4.0,
            max_yaw_error_rad: 0.02,
            max_rate_xy_radps: 5.0,
            max_rate_z_radps: 3.0,
            rate_p_xy: 40.0,
            rate_p_z: 15.0,
        }
    }
}

/// Optional random force disturbance (gusts) on the airframe: a first-order
/// Gauss–Markov process per world axis. Off (zero sigma) by default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GustParams {
    /// Standard deviation of the steady-state gust force per axis, N.
    pub sigma_n: f64,
    /// Correlation time of the gust, s.
    pub tau_s: f64,
    /// Seed of the gust generator (ChaCha8), so runs repeat exactly.
    pub seed: u64,
}

impl Default for GustParams {
    fn default() -> Self {
        Self {
            sigma_n: 0.0,
            tau_s: 1.0,
            seed: 0,
        }
    }
}

/// Everything that fixes a simulated quadrotor.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QuadrotorParams {
    /// Physical airframe.
    pub airframe: AirframeParams,
    /// Controller gains and limits.
    pub gains: ControllerGains,
    /// Integration and watchdog settings.
    pub timing: PlantTiming,
    /// Gust disturbance.
    pub gust: GustParams,
}

/// Integration rate and the command watchdog timeout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantTiming {
    /// Fixed integration (and controller) rate, Hz; at least 500.
    pub step_hz: f64,
    /// A command older than this makes the plant hold position, s.
    pub command_timeout_s: f64,
}

impl Default for PlantTiming {
    fn default() -> Self {
        Self {
            step_hz: 1000.0,
            command_timeout_s: 0.25,
        }
    }
}

/// Why a [`QuadrotorParams`] was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ParamsError {
    /// The integration rate is below 500 Hz or not finite.
    #[error("step rate {0} Hz is below 500 Hz or not finite")]
    StepRate(f64),
    /// A mass, inertia, length, time constant or limit is not finite and positive.
    #[error("parameter `{0}` must be finite and positive")]
    NotPositive(&'static str),
    /// A drag coefficient or gain is negative or not finite.
    #[error("parameter `{0}` must be finite and non-negative")]
    Negative(&'static str),
    /// The rotors together cannot lift the airframe.
    #[error("total rotor thrust {total_n} N cannot lift the weight {weight_n} N")]
    CannotHover {
        /// Four times the rotor limit, N.
        total_n: f64,
        /// m·g, N.
        weight_n: f64,
    },
    /// The tilt limit is outside (0, 80°].
    #[error("tilt limit {0} rad is outside (0, 80°]")]
    Tilt(f64),
}

fn positive(name: &'static str, x: f64) -> Result<(), ParamsError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(ParamsError::NotPositive(name))
    }
}

fn non_negative(name: &'static str, x: f64) -> Result<(), ParamsError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(ParamsError::Negative(name))
    }
}

impl QuadrotorParams {
    /// Checks every field; called by the constructors.
    pub fn validate(&self) -> Result<(), ParamsError> {
        let a = &self.airframe;
        let g = &self.gains;
        let t = &self.timing;
        if !(t.step_hz.is_finite() && t.step_hz >= 500.0) {
            return Err(ParamsError::StepRate(t.step_hz));
        }
        positive("command_timeout_s", t.command_timeout_s)?;
        positive("mass_kg", a.mass_kg)?;
        for (name, i) in ["ixx", "iyy", "izz"].into_iter().zip(a.inertia_kgm2) {
            positive(name, i)?;
        }
        positive("arm_m", a.arm_m)?;
        positive("half_span_m", a.half_span_m)?;
        positive("rotor_max_thrust_n", a.rotor_max_thrust_n)?;
        positive("rotor_torque_per_thrust_m", a.rotor_torque_per_thrust_m)?;
        positive("rotor_time_constant_s", a.rotor_time_constant_s)?;
        for d in a.drag_n_per_mps {
            non_negative("drag_n_per_mps", d)?;
        }
        non_negative("angular_drag_nm_per_radps", a.angular_drag_nm_per_radps)?;
        let total_n = 4.0 * a.rotor_max_thrust_n;
        let weight_n = a.mass_kg * G_MPS2;
        if total_n <= weight_n {
            return Err(ParamsError::CannotHover { total_n, weight_n });
        }
        for (name, x) in [
            ("position_p", g.position_p),
            ("velocity_i", g.velocity_i),
            ("velocity_i_max_mps2", g.velocity_i_max_mps2),
            ("velocity_i_band_mps", g.velocity_i_band_mps),
        ] {
            non_negative(name, x)?;
        }
        for (name, x) in [
            ("hold_max_speed_mps", g.hold_max_speed_mps),
            ("velocity_p_xy", g.velocity_p_xy),
            ("velocity_p_z", g.velocity_p_z),
            ("max_speed_xy_mps", g.max_speed_xy_mps),
            ("max_speed_z_mps", g.max_speed_z_mps),
            ("max_yaw_rate_radps", g.max_yaw_rate_radps),
            ("max_accel_up_mps2", g.max_accel_up_mps2),
            ("max_accel_down_mps2", g.max_accel_down_mps2),
            ("attitude_p_xy", g.attitude_p_xy),
            ("attitude_p_z", g.attitude_p_z),
            ("max_yaw_error_rad", g.max_yaw_error_rad),
            ("max_rate_xy_radps", g.max_rate_xy_radps),
            ("max_rate_z_radps", g.max_rate_z_radps),
            ("rate_p_xy", g.rate_p_xy),
            ("rate_p_z", g.rate_p_z),
        ] {
            positive(name, x)?;
        }
        if !(g.max_tilt_rad > 0.0 && g.max_tilt_rad <= 80f64.to_radians()) {
            return Err(ParamsError::Tilt(g.max_tilt_rad));
        }
        non_negative("gust.sigma_n", self.gust.sigma_n)?;
        positive("gust.tau_s", self.gust.tau_s)?;
        Ok(())
    }

    /// The integration step, ns (rounded from `step_hz`).
    pub fn step_ns(&self) -> u64 {
        (1e9 / self.timing.step_hz).round() as u64
    }

    /// Total hover thrust m·g, N.
    pub fn hover_thrust_n(&self) -> f64 {
        self.airframe.mass_kg * G_MPS2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_match_the_paper() {
        let p = QuadrotorParams::default();
        assert_eq!(p.validate(), Ok(()));
        assert_eq!(p.airframe.inertia_kgm2, [0.01152, 0.01152, 0.0218]);
        assert!((2.0 * p.airframe.half_span_m - 0.8).abs() < 1e-12);
        assert_eq!(p.step_ns(), 1_000_000);
    }

    #[test]
    fn bad_values_are_rejected() {
        let mut p = QuadrotorParams::default();
        p.timing.step_hz = 400.0;
        assert_eq!(p.validate(), Err(ParamsError::StepRate(400.0)));
        let mut p = QuadrotorParams::default();
        p.airframe.rotor_max_thrust_n = 3.0;
        assert!(matches!(p.validate(), Err(ParamsError::CannotHover { .. })));
        let mut p = QuadrotorParams::default();
        p.airframe.mass_kg = f64::NAN;
        assert_eq!(p.validate(), Err(ParamsError::NotPositive("mass_kg")));
        let mut p = QuadrotorParams::default();
        p.airframe.drag_n_per_mps[1] = -1.0;
        assert_eq!(p.validate(), Err(ParamsError::Negative("drag_n_per_mps")));
    }
}
