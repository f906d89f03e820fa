//! The bridge's `[bridge]` configuration section: timeouts, rates and the hold, in SI
//! units with the unit in each key, each checked against its range.
//!
//! ```
//! use tunnel_bridge::config::BridgeConfig;
//! let cfg: BridgeConfig = toml::from_str("command_timeout_s = 0.1").unwrap();
//! cfg.validate().unwrap();
//! assert_eq!(cfg.watchdog().command_timeout_ns, 100_000_000);
//! let bad: BridgeConfig = toml::from_str("min_rate_hz = 1.0").unwrap();
//! assert!(bad.validate().unwrap_err().to_string().contains("min_rate_hz"));
//! ```

use crate::watchdog::WatchdogConfig;

/// `[bridge]`: how the bridge watches the executive and the autopilot.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct BridgeConfig {
    /// A command older than this is stale and the bridge hovers, s.
    pub command_timeout_s: f64,
    /// How long the bridge streams hover before it stops streaming, s.
    pub hold_s: f64,
    /// Lowest setpoint rate while streaming (the newest is re-sent), Hz; PX4 needs > 2.
    pub min_rate_hz: f64,
    /// The autopilot link is lost after this long without its heartbeat, s.
    pub heartbeat_timeout_s: f64,
    /// Publish the autopilot's IMU on `"{prefix}/imu"` (and ask for its streams); false
    /// when another IMU driver publishes there.
    pub publish_imu: bool,
    /// ATTITUDE rate asked of the autopilot, Hz.
    pub attitude_rate_hz: f64,
    /// HIGHRES_IMU rate asked of the autopilot, Hz.
    pub imu_rate_hz: f64,
    /// With a mode request: how long setpoints stream before it is sent, s (PX4 wants ≥ 1).
    pub set_mode_after_s: f64,
    /// An ATTITUDE this far from an IMU reading on the autopilot's clock is not its
    /// inclinometer reading, ms.
    pub max_attitude_age_ms: u32,
    /// An IMU sample is stamped at most this long before it was received, ms.
    pub max_imu_lag_ms: u32,
    /// TIMESYNC requests per second to the autopilot, Hz (PX4 and MAVROS use 10).
    pub timesync_rate_hz: f64,
    /// A TIMESYNC reply slower than this round trip is not used, ms.
    pub timesync_max_rtt_ms: u32,
    /// The bridge's MAVLink system id.
    pub system_id: u8,
    /// The autopilot's MAVLink system id.
    pub target_system: u8,
    /// The autopilot's MAVLink component id.
    pub target_component: u8,
}

impl Default for BridgeConfig {
    fn default() -> Self {
        Self {
            command_timeout_s: 0.2,
            hold_s: 1.0,
            min_rate_hz: 10.0,
            heartbeat_timeout_s: 1.5,
            publish_imu: true,
            attitude_rate_hz: 100.0,
            imu_rate_hz: 100.0,
            set_mode_after_s: 1.0,
            max_attitude_age_ms: 50,
            max_imu_lag_ms: 20,
            timesync_rate_hz: 10.0,
            timesync_max_rtt_ms: 10,
            system_id: 1,
            target_system: 1,
            target_component: 1,
        }
    }
}

/// A `[bridge]` key out of its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("[bridge] {key} = {value}: {why}")]
pub struct ConfigError {
    /// The key.
    pub key: &'static str,
    /// Its value, as written.
    pub value: String,
    /// The range it must be in.
    pub why: &'static str,
}

fn check(
    key: &'static str,
    v: f64,
    lo: f64,
    hi: f64,
    why: &'static str,
) -> Result<(), ConfigError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(ConfigError {
            key,
            value: v.to_string(),
            why,
        })
    }
}

impl BridgeConfig {
    /// Checks every key against its range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check(
            "command_timeout_s",
            self.command_timeout_s,
            0.02,
            10.0,
            "must be 0.02..=10 s",
        )?;
        check("hold_s", self.hold_s, 0.0, 60.0, "must be 0..=60 s")?;
        check(
            "min_rate_hz",
            self.min_rate_hz,
            2.5,
            1000.0,
            "must be 2.5..=1000 Hz (PX4 leaves offboard below 2 Hz)",
        )?;
        check(
            "heartbeat_timeout_s",
            self.heartbeat_timeout_s,
            1.1,
            60.0,
            "must be 1.1..=60 s (heartbeats come at 1 Hz)",
        )?;
        check(
            "attitude_rate_hz",
            self.attitude_rate_hz,
            1.0,
            1000.0,
            "must be 1..=1000 Hz",
        )?;
        check(
            "imu_rate_hz",
            self.imu_rate_hz,
            1.0,
            1000.0,
            "must be 1..=1000 Hz",
        )?;
        check(
            "set_mode_after_s",
            self.set_mode_after_s,
            1.0,
            60.0,
            "must be 1..=60 s (PX4 wants a stream first)",
        )?;
        check(
            "max_attitude_age_ms",
            f64::from(self.max_attitude_age_ms),
            1.0,
            1000.0,
            "must be 1..=1000 ms",
        )?;
        check(
            "max_imu_lag_ms",
            f64::from(self.max_imu_lag_ms),
            1.0,
            1000.0,
            "must be 1..=1000 ms",
        )?;
        check(
            "timesync_rate_hz",
            self.timesync_rate_hz,
            0.1,
            100.0,
            "must be 0.1..=100 Hz",
        )?;
        check(
            "timesync_max_rtt_ms",
            f64::from(self.timesync_max_rtt_ms),
            1.0,
            1000.0,
            "must be 1..=1000 ms",
        )?;
        if self.system_id == 0 || self.target_system == 0 {
            return Err(ConfigError {
                key: if self.system_id == 0 {
                    "system_id"
                } else {
                    "target_system"
                },
                value: "0".into(),
                why: "must be 1..=255 (0 is broadcast)",
            });
        }
        Ok(())
    }

    /// The watchdog's timing.
    pub fn watchdog(&self) -> WatchdogConfig {
        WatchdogConfig {
            command_timeout_ns: s_to_ns(self.command_timeout_s),
            hold_ns: s_to_ns(self.hold_s),
            resend_period_ns: s_to_ns(1.0 / self.min_rate_hz),
        }
    }
}

/// Seconds to nanoseconds (for validated, finite, non-negative values).
pub fn s_to_ns(s: f64) -> u64 {
    (s * 1e9).round() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_as_documented() {
        let c = BridgeConfig::default();
        c.validate().unwrap();
        let w = c.watchdog();
        assert_eq!(
            (w.command_timeout_ns, w.hold_ns, w.resend_period_ns),
            (200_000_000, 1_000_000_000, 100_000_000)
        );
    }

    #[test]
    fn bad_values_name_their_key() {
        for (text, key) in [
            ("command_timeout_s = -1.0", "command_timeout_s"),
            ("hold_s = nan", "hold_s"),
            ("min_rate_hz = 2.0", "min_rate_hz"),
            ("heartbeat_timeout_s = 0.5", "heartbeat_timeout_s"),
            ("imu_rate_hz = 0.0", "imu_rate_hz"),
            ("set_mode_after_s = 0.5", "set_mode_after_s"),
            ("timesync_rate_hz = 0.0", "timesync_rate_hz"),
            ("timesync_max_rtt_ms = 0", "timesync_max_rtt_ms"),
            ("target_system = 0", "target_system"),
        ] {
            let c: BridgeConfig = toml::from_str(text).unwrap();
            let e = c.validate().unwrap_err();
            assert_eq!(e.key, key, "{text}");
            assert!(
                e.to_string().starts_with(&format!("[bridge] {key} = ")),
                "{e}"
            );
        }
        assert!(
            toml::from_str::<BridgeConfig>("hold = 1.0").is_err(),
            "unknown keys are refused"
        );
    }
}
