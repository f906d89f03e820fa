//! Configuration of one tilted 2D LiDAR (DESIGN.md, "LiDAR mounts").

use std::f64::consts::PI;

use tunnel_ipc::MAX_BEAMS;

/// One LiDAR: beam geometry, mount, range limits, rate and error model.
///
/// The scan plane holds the body y axis and the direction (cos τ, 0, sin τ) (τ = `tilt_rad`);
/// beam `i` at β = `angle_min_rad + i·angle_increment_rad` points along
/// cos β·(cos τ, 0, sin τ) + sin β·(0, 1, 0) in the body frame (FLU).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LidarConfig {
    /// Number of beams (1 ..= `tunnel_ipc::MAX_BEAMS`).
    pub beams: usize,
    /// β of beam 0, rad.
    pub angle_min_rad: f64,
    /// β step between beams, rad.
    pub angle_increment_rad: f64,
    /// Tilt τ of the scan plane about body y, rad (+ looks up ahead).
    pub tilt_rad: f64,
    /// Optical centre in the body frame (FLU), m.
    pub mount_offset_m: [f64; 3],
    /// Shortest valid range, m.
    pub range_min_m: f64,
    /// Longest valid range, m.
    pub range_max_m: f64,
    /// Sweep rate, Hz.
    pub rate_hz: f64,
    /// Standard deviation of the Gaussian range noise, m.
    pub range_noise_sigma_m: f64,
    /// Probability that a beam returns nothing, 0..=1.
    pub dropout_probability: f64,
}

/// Why a LiDAR configuration is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LidarConfigError {
    /// Beam count is zero or exceeds the sample capacity.
    #[error("beam count {0} outside 1..={MAX_BEAMS}")]
    BeamCount(usize),
    /// A field is NaN or infinite.
    #[error("lidar parameter {0} is not finite")]
    NonFinite(&'static str),
    /// Range limits are not 0 ≤ min < max.
    #[error("lidar range limits {min_m} .. {max_m} m are not 0 ≤ min < max")]
    RangeLimits {
        /// Configured minimum, m.
        min_m: f64,
        /// Configured maximum, m.
        max_m: f64,
    },
    /// Rate, noise or dropout probability out of range.
    #[error("lidar parameter {name} = {value} out of range ({expected})")]
    OutOfRange {
        /// The field.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The valid range.
        expected: &'static str,
    },
}

impl LidarConfig {
    /// The paper's top LiDAR: 360 beams at 1° from β = −180°, τ = +45°, 10 cm above the
    /// body origin, 0.1–30 m, 60 Hz, σ = 1 cm, no dropouts.
    pub fn default_top() -> LidarConfig {
        LidarConfig {
            beams: 360,
            angle_min_rad: -PI,
            angle_increment_rad: 1f64.to_radians(),
            tilt_rad: 45f64.to_radians(),
            mount_offset_m: [0.0, 0.0, 0.1],
            range_min_m: 0.1,
            range_max_m: 30.0,
            rate_hz: 60.0,
            range_noise_sigma_m: 0.01,
            dropout_probability: 0.0,
        }
    }

    /// The paper's bottom LiDAR: as [`LidarConfig::default_top`] but τ = −45° and 10 cm
    /// below the body origin.
    pub fn default_bottom() -> LidarConfig {
        LidarConfig {
            tilt_rad: -45f64.to_radians(),
            mount_offset_m: [0.0, 0.0, -0.1],
            ..LidarConfig::default_top()
        }
    }

    /// A Hokuyo UST-10LX on top: 1081 beams over 270° at 0.25°, 40 Hz, 0.06–10 m,
    /// σ = 2 cm (datasheet ±40 mm), τ = +45°.
    pub fn hokuyo_ust10lx_top() -> LidarConfig {
        LidarConfig {
            beams: 1081,
            angle_min_rad: -135f64.to_radians(),
            angle_increment_rad: 0.25f64.to_radians(),
            range_min_m: 0.06,
            range_max_m: 10.0,
            rate_hz: 40.0,
            range_noise_sigma_m: 0.02,
            ..LidarConfig::default_top()
        }
    }

    /// The Hokuyo UST-10LX below: as [`LidarConfig::hokuyo_ust10lx_top`] with τ = −45°,
    /// 10 cm below the body origin.
    pub fn hokuyo_ust10lx_bottom() -> LidarConfig {
        LidarConfig {
            tilt_rad: -45f64.to_radians(),
            mount_offset_m: [0.0, 0.0, -0.1],
            ..LidarConfig::hokuyo_ust10lx_top()
        }
    }

    /// Beam angle β of beam `i`, rad.
    pub fn beam_angle_rad(&self, i: usize) -> f64 {
        self.angle_min_rad + i as f64 * self.angle_increment_rad
    }

    /// Unit direction of beam `i` in the body frame.
    pub fn beam_direction(&self, i: usize) -> [f64; 3] {
        let (sb, cb) = self.beam_angle_rad(i).sin_cos();
        let (st, ct) = self.tilt_rad.sin_cos();
        [cb * ct, sb, cb * st]
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), LidarConfigError> {
        if self.beams == 0 || self.beams > MAX_BEAMS {
            return Err(LidarConfigError::BeamCount(self.beams));
        }
        let fields = [
            ("angle_min_rad", self.angle_min_rad),
            ("angle_increment_rad", self.angle_increment_rad),
            ("tilt_rad", self.tilt_rad),
            ("mount_offset_m", self.mount_offset_m.iter().sum::<f64>()),
            ("range_min_m", self.range_min_m),
            ("range_max_m", self.range_max_m),
            ("rate_hz", self.rate_hz),
            ("range_noise_sigma_m", self.range_noise_sigma_m),
            ("dropout_probability", self.dropout_probability),
        ];
        if let Some((name, _)) = fields.iter().find(|(_, v)| !v.is_finite()) {
            return Err(LidarConfigError::NonFinite(name));
        }
        if !(self.range_min_m >= 0.0 && self.range_min_m < self.range_max_m) {
            return Err(LidarConfigError::RangeLimits {
                min_m: self.range_min_m,
                max_m: self.range_max_m,
            });
        }
        let out = |name, value, expected| {
            Err(LidarConfigError::OutOfRange {
                name,
                value,
                expected,
            })
        };
        if self.rate_hz <= 0.0 {
            return out("rate_hz", self.rate_hz, "> 0");
        }
        if self.range_noise_sigma_m < 0.0 {
            return out("range_noise_sigma_m", self.range_noise_sigma_m, "≥ 0");
        }
        if !(0.0..=1.0).contains(&self.dropout_probability) {
            return out("dropout_probability", self.dropout_probability, "0 ..= 1");
        }
        Ok(())
    }
}
