//! IMU model: gyroscope and accelerometer at the centre of mass, body frame
//! (FLU), with white noise, a turn-on bias and a bias random walk per axis,
//! and an optional ideal inclinometer (true roll and pitch).
//!
//! The accelerometer measures specific force, R^T·(a − g) with g = (0, 0, −9.81):
//! +9.81 m/s² on body z at rest, zero in free fall.
//!
//! ```
//! use rand::SeedableRng;
//! use tunnel_sim::vehicle::{Imu, ImuConfig, Quadrotor, QuadrotorParams};
//! let quad = Quadrotor::new(QuadrotorParams::default(), nalgebra::Isometry3::identity())?;
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let mut imu = Imu::new(ImuConfig::default(), &mut rng)?;
//! let mut sample = Imu::blank_sample();
//! imu.sample(quad.state(), 0, &mut rng, &mut sample);
//! assert!((sample.accel_mps2[2] - 9.81).abs() < 0.5);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use super::quadrotor::VehicleState;
use nalgebra::Vector3;
use rand::Rng;
use rand_distr::StandardNormal;
use thiserror::Error;
use tunnel_ipc::ImuSample;

/// Noise and rate settings of the simulated IMU.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuConfig {
    /// Output rate, Hz; at least 200.
    pub rate_hz: f64,
    /// Standard deviation of the gyro white noise per sample, rad/s.
    pub gyro_sigma_radps: f64,
    /// Standard deviation of the accelerometer white noise per sample, m/s².
    pub accel_sigma_mps2: f64,
    /// Fixed gyro bias added to every sample, rad/s.
    pub gyro_bias_radps: [f64; 3],
    /// Fixed accelerometer bias added to every sample, m/s².
    pub accel_bias_mps2: [f64; 3],
    /// Standard deviation of the random turn-on gyro bias per axis, rad/s.
    pub gyro_turn_on_sigma_radps: f64,
    /// Standard deviation of the random turn-on accelerometer bias per axis, m/s².
    pub accel_turn_on_sigma_mps2: f64,
    /// Gyro bias random walk, rad/s per √s.
    pub gyro_walk_radps_per_sqrt_s: f64,
    /// Accelerometer bias random walk, m/s² per √s.
    pub accel_walk_mps2_per_sqrt_s: f64,
    /// When true, each sample also carries the true roll and pitch.
    pub inclinometer: bool,
}

impl Default for ImuConfig {
    /// A consumer-grade MEMS IMU at 200 Hz (MPU-6000 class noise, a few
    /// hundredths of a degree per second of bias), inclinometer off.
    fn default() -> Self {
        Self {
            rate_hz: 200.0,
            gyro_sigma_radps: 0.003,
            accel_sigma_mps2: 0.04,
            gyro_bias_radps: [0.0; 3],
            accel_bias_mps2: [0.0; 3],
            gyro_turn_on_sigma_radps: 0.002,
            accel_turn_on_sigma_mps2: 0.03,
            gyro_walk_radps_per_sqrt_s: 1e-4,
            accel_walk_mps2_per_sqrt_s: 1e-3,
            inclinometer: false,
        }
    }
}

impl ImuConfig {
    /// A noise-free, bias-free IMU with the inclinometer on (for tests and truth runs).
    pub fn ideal() -> Self {
        Self {
            gyro_sigma_radps: 0.0,
            accel_sigma_mps2: 0.0,
            gyro_turn_on_sigma_radps: 0.0,
            accel_turn_on_sigma_mps2: 0.0,
            gyro_walk_radps_per_sqrt_s: 0.0,
            accel_walk_mps2_per_sqrt_s: 0.0,
            inclinometer: true,
            ..Self::default()
        }
    }

    /// The sample period, ns.
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.rate_hz).round() as u64
    }
}

/// Why an [`ImuConfig`] was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ImuConfigError {
    /// The rate is below 200 Hz or not finite.
    #[error("IMU rate {0} Hz is below 200 Hz or not finite")]
    Rate(f64),
    /// A noise or bias value is negative or not finite.
    #[error("IMU parameter `{0}` must be finite (and non-negative for a sigma)")]
    Value(&'static str),
}

/// The IMU with its present biases.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Imu {
    config: ImuConfig,
    gyro_bias: Vector3<f64>,
    accel_bias: Vector3<f64>,
    gyro_walk_step: f64,
    accel_walk_step: f64,
}

fn normal3<R: Rng + ?Sized>(rng: &mut R) -> Vector3<f64> {
    Vector3::new(
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
    )
}

impl Imu {
    /// Validates `config` and draws the turn-on biases from `rng`.
    pub fn new<R: Rng + ?Sized>(config: ImuConfig, rng: &mut R) -> Result<Self, ImuConfigError> {
        let c = &config;
        if !(c.rate_hz.is_finite() && c.rate_hz >= 200.0) {
            return Err(ImuConfigError::Rate(c.rate_hz));
        }
        for (name, x) in [
            ("gyro_sigma_radps", c.gyro_sigma_radps),
            ("accel_sigma_mps2", c.accel_sigma_mps2),
            ("gyro_turn_on_sigma_radps", c.gyro_turn_on_sigma_radps),
            ("accel_turn_on_sigma_mps2", c.accel_turn_on_sigma_mps2),
            ("gyro_walk_radps_per_sqrt_s", c.gyro_walk_radps_per_sqrt_s),
            ("accel_walk_mps2_per_sqrt_s", c.accel_walk_mps2_per_sqrt_s),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(ImuConfigError::Value(name));
            }
        }
        if !c.gyro_bias_radps.iter().all(|x| x.is_finite()) {
            return Err(ImuConfigError::Value("gyro_bias_radps"));
        }
        if !c.accel_bias_mps2.iter().all(|x| x.is_finite()) {
            return Err(ImuConfigError::Value("accel_bias_mps2"));
        }
        let sqrt_dt = (1.0 / c.rate_hz).sqrt();
        Ok(Self {
            gyro_bias: Vector3::from(c.gyro_bias_radps) + normal3(rng) * c.gyro_turn_on_sigma_radps,
            accel_bias: Vector3::from(c.accel_bias_mps2)
                + normal3(rng) * c.accel_turn_on_sigma_mps2,
            gyro_walk_step: c.gyro_walk_radps_per_sqrt_s * sqrt_dt,
            accel_walk_step: c.accel_walk_mps2_per_sqrt_s * sqrt_dt,
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ImuConfig {
        &self.config
    }

    /// Present gyro bias, rad/s (for tests and reports).
    pub fn gyro_bias_radps(&self) -> Vector3<f64> {
        self.gyro_bias
    }

    /// Present accelerometer bias, m/s².
    pub fn accel_bias_mps2(&self) -> Vector3<f64> {
        self.accel_bias
    }

    /// An all-zero sample to fill in place.
    pub fn blank_sample() -> ImuSample {
        ImuSample {
            seq: 0,
            stamp_ns: 0,
            gyro_radps: [0.0; 3],
            accel_mps2: [0.0; 3],
            inclinometer_rad: [0.0; 2],
            inclinometer_valid: 0,
            _pad: [0; 7],
        }
    }

    /// Fills `out` with one reading of `state` stamped `stamp_ns` (the seq is
    /// left to the caller), then advances the bias random walk by one period.
    pub fn sample<R: Rng + ?Sized>(
        &mut self,
        state: &VehicleState,
        stamp_ns: u64,
        rng: &mut R,
        out: &mut ImuSample,
    ) {
        let c = &self.config;
        let gyro = state.rate_body_radps + self.gyro_bias + normal3(rng) * c.gyro_sigma_radps;
        let accel =
            state.specific_force_body_mps2 + self.accel_bias + normal3(rng) * c.accel_sigma_mps2;
        out.stamp_ns = stamp_ns;
        out.gyro_radps = [gyro.x as f32, gyro.y as f32, gyro.z as f32];
        out.accel_mps2 = [accel.x as f32, accel.y as f32, accel.z as f32];
        if c.inclinometer {
            let (roll, pitch, _) = state.pose.rotation.euler_angles();
            out.inclinometer_rad = [roll as f32, pitch as f32];
            out.inclinometer_valid = 1;
        } else {
            out.inclinometer_rad = [0.0; 2];
            out.inclinometer_valid = 0;
        }
        out._pad = [0; 7];
        self.gyro_bias += normal3(rng) * self.gyro_walk_step;
        self.accel_bias += normal3(rng) * self.accel_walk_step;
    }
}
