//! The plant's flight controller over MAVLink (`tunnel sim --mavlink URL`): the PX4
//! emulator of `tunnel-bridge` takes the bridge's setpoints and reports the vehicle's
//! attitude and IMU; this adapter turns its guidance into the command the simulated
//! vehicle follows, one per IMU step, so the vehicle's own command watchdog stays fed
//! while setpoints stream and the emulator's offboard-loss failsafe holds position when
//! they stop.

use tunnel_bridge::convert::setpoint::HeadingVelocity;
use tunnel_bridge::emulator::{
    AutopilotEmulator, EmulatorConfig, EmulatorStats, Guidance, HoldCause, VehicleState,
};
use tunnel_ipc::{CommandSample, ImuSample, Mode, Reason};

/// The run every command of this autopilot carries: one flight controller, one run.
const AUTOPILOT_EPOCH: u64 = 0x4D41_564C_494E_4B31;

/// Most changes of what the autopilot flew kept for the report.
pub const MAX_PHASES: usize = 64;

/// What the emulated autopilot flew.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Flown {
    /// Setpoints with a velocity or a yaw rate.
    Setpoints,
    /// Zero setpoints: the bridge's (or the executive's) hover.
    ZeroSetpoints,
    /// Position hold before any setpoint.
    HoldNoSetpoint,
    /// Position hold after the setpoints stopped: the offboard-loss failsafe.
    HoldOffboardLost,
}

impl Flown {
    fn of(g: &Guidance) -> Self {
        match g {
            Guidance::Velocity(v) if *v == HeadingVelocity::HOVER => Self::ZeroSetpoints,
            Guidance::Velocity(_) => Self::Setpoints,
            Guidance::Hold(HoldCause::NoSetpoint) => Self::HoldNoSetpoint,
            Guidance::Hold(HoldCause::OffboardLost) => Self::HoldOffboardLost,
        }
    }
}

/// A change of what the autopilot flew, at simulated time `t_s`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Phase {
    /// Simulated time, s.
    pub t_s: f64,
    /// What it flew from then on.
    pub flown: Flown,
}

/// The autopilot's part of the flight report.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AutopilotReport {
    /// The emulator's counts.
    pub stats: EmulatorStats,
    /// The changes of what it flew, in order (at most [`MAX_PHASES`]).
    pub phases: Vec<Phase>,
}

/// The emulator and the numbering of the commands it hands the vehicle.
pub struct AutopilotLink {
    emulator: AutopilotEmulator,
    seq: u64,
    phases: Vec<Phase>,
}

/// The emulator's endpoint could not be opened.
#[derive(Debug, thiserror::Error)]
#[error(transparent)]
pub struct AutopilotLinkError(#[from] tunnel_bridge::emulator::EmulatorError);

impl AutopilotLink {
    /// Opens the emulator on `url` (e.g. `udpin:127.0.0.1:14540`) with PX4's defaults but
    /// for its offboard-loss timeout `offboard_loss_s` (`COM_OF_LOSS_T`).
    pub fn open(url: &str, offboard_loss_s: f64) -> Result<Self, AutopilotLinkError> {
        let cfg = EmulatorConfig {
            offboard_loss_timeout_ns: (offboard_loss_s * 1e9) as u64,
            ..EmulatorConfig::default()
        };
        Ok(Self {
            emulator: AutopilotEmulator::connect(url, cfg)?,
            seq: 0,
            phases: Vec::with_capacity(MAX_PHASES),
        })
    }

    /// One IMU step at `now_ns` (simulated time `t_s`): reports `attitude_rad` (roll,
    /// pitch, yaw, FLU) and the IMU sample `imu` as the autopilot's state, reads the link
    /// and returns the command the vehicle follows: the setpoint streaming, or Hover when
    /// the emulator holds.
    pub fn step(
        &mut self,
        now_ns: u64,
        t_s: f64,
        attitude_rad: [f64; 3],
        imu: &ImuSample,
    ) -> CommandSample {
        let state = VehicleState {
            time_ns: now_ns,
            attitude_rad,
            body_rates_radps: imu.gyro_radps.map(f64::from),
            specific_force_mps2: imu.accel_mps2.map(f64::from),
        };
        self.emulator.publish_state(&state);
        let guidance = self.emulator.poll(now_ns);
        self.note(t_s, Flown::of(&guidance));
        self.seq += 1;
        let mut c = CommandSample::hover(self.seq, now_ns, [0, 0], 0).with_epoch(AUTOPILOT_EPOCH);
        match guidance {
            Guidance::Velocity(v) => {
                c.mode = Mode::Nominal as u8;
                [c.vx_mps, c.vy_mps, c.vz_mps, c.yaw_rate_radps] =
                    [v.vx_mps, v.vy_mps, v.vz_mps, v.yaw_rate_radps];
            }
            Guidance::Hold(_) => c.reason = Reason::STALE_COMMAND.0,
        }
        c
    }

    /// The emulator's counts and what it flew, so far.
    pub fn report(&self) -> AutopilotReport {
        AutopilotReport {
            stats: self.emulator.stats(),
            phases: self.phases.clone(),
        }
    }

    fn note(&mut self, t_s: f64, flown: Flown) {
        let changed = self.phases.last().is_none_or(|p| p.flown != flown);
        if changed && self.phases.len() < MAX_PHASES {
            self.phases.push(Phase { t_s, flown });
        }
    }
}
