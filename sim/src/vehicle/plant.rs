//! The vehicle side of the simulator plant: quadrotor, IMU and crash
//! detection together, as the bench process drives them.
//!
//! Time is the plant's own (ns from the start). The caller advances it to
//! each event it needs (an IMU sample every [`ImuConfig::period_ns`], a scan
//! every 1/60 s) and hands over commands as they arrive. With a mesh given,
//! every integration step checks the airframe sphere against it; the first
//! contact is a crash: it is recorded and the vehicle stops.
//!
//! ```
//! use nalgebra::Isometry3;
//! use rand::SeedableRng;
//! use tunnel_sim::vehicle::{ImuConfig, Plant, PlantConfig};
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
//! let mut plant = Plant::new(PlantConfig::default(), Isometry3::translation(0.0, 0.0, 1.0), &mut rng)?;
//! let mut imu = tunnel_sim::vehicle::Imu::blank_sample();
//! let frame_ns = 16_666_667; // one 60 Hz frame
//! for frame in 1..=60u64 {
//!     // IMU samples due within this frame, then the rest of the frame.
//!     while plant.next_imu_due_ns() <= frame * frame_ns {
//!         plant.advance_to(plant.next_imu_due_ns(), None); // no mesh: nothing to hit
//!         plant.imu_sample(&mut rng, &mut imu);
//!     }
//!     plant.advance_to(frame * frame_ns, None);
//! }
//! assert_eq!(imu.seq, 200); // 201 samples at 200 Hz, t = 0 … 1 s
//! assert_eq!(imu.stamp_ns, 1_000_000_000);
//! assert!((plant.state().pose.translation.z - 1.0).abs() < 0.01); // held position
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use super::collision::{Collision, CrashRecord};
use super::imu::{Imu, ImuConfig, ImuConfigError};
use super::params::QuadrotorParams;
use super::quadrotor::{MAX_STEPS_PER_ADVANCE, Quadrotor, QuadrotorError, VehicleState};
use nalgebra::Isometry3;
use parry3d::shape::TriMesh;
use rand::Rng;
use thiserror::Error;
use tunnel_ipc::{CommandSample, ImuSample};

/// Configuration of the vehicle plant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantConfig {
    /// Airframe, controller, integration rate and watchdog timeout.
    pub quadrotor: QuadrotorParams,
    /// IMU rate and noise.
    pub imu: ImuConfig,
    /// Collision sphere radius, m; `None` takes the airframe's half span.
    pub collision_radius_m: Option<f64>,
}

/// Why a plant could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum PlantError {
    /// The quadrotor parameters or initial pose are invalid.
    #[error(transparent)]
    Quadrotor(#[from] QuadrotorError),
    /// The IMU configuration is invalid.
    #[error(transparent)]
    Imu(#[from] ImuConfigError),
    /// The collision radius is not finite and positive.
    #[error("collision radius {0} m must be finite and positive")]
    Radius(f64),
}

/// Quadrotor + IMU + collision.
#[derive(Debug, Clone)]
pub struct Plant {
    quad: Quadrotor,
    imu: Imu,
    collision: Collision,
    crash: Option<CrashRecord>,
    imu_seq: u64,
}

impl Plant {
    /// Builds the plant at `pose` (world ← body), hovering; the IMU's turn-on
    /// biases are drawn from `rng`.
    pub fn new<R: Rng + ?Sized>(
        config: PlantConfig,
        pose: Isometry3<f64>,
        rng: &mut R,
    ) -> Result<Self, PlantError> {
        let radius = config
            .collision_radius_m
            .unwrap_or(config.quadrotor.airframe.half_span_m);
        if !(radius.is_finite() && radius > 0.0) {
            return Err(PlantError::Radius(radius));
        }
        Ok(Self {
            quad: Quadrotor::new(config.quadrotor, pose)?,
            imu: Imu::new(config.imu, rng)?,
            collision: Collision::new(radius),
            crash: None,
            imu_seq: 0,
        })
    }

    /// Hands a command to the watchdog at the present plant time; false when
    /// its `seq` is not newer than the last one.
    pub fn set_command(&mut self, cmd: &CommandSample) -> bool {
        let now = self.quad.time_ns();
        self.quad.set_command(cmd, now)
    }

    /// Integrates up to plant time `t_ns` (at most [`MAX_STEPS_PER_ADVANCE`]
    /// steps), checking every step against `mesh` when one is given. Returns
    /// the crash record once the vehicle has crashed (then it no longer moves).
    pub fn advance_to(&mut self, t_ns: u64, mesh: Option<&TriMesh>) -> Option<CrashRecord> {
        let step = self.quad.step_ns();
        let mut n = 0;
        while self.crash.is_none()
            && n < MAX_STEPS_PER_ADVANCE
            && self.quad.time_ns() + step <= t_ns
        {
            self.quad.step();
            n += 1;
            if let Some(mesh) = mesh {
                self.check(mesh);
            }
        }
        self.crash
    }

    /// Checks the present pose against `mesh` (also usable right after
    /// construction, to reject a start pose inside a wall).
    pub fn check(&mut self, mesh: &TriMesh) -> Option<CrashRecord> {
        if self.crash.is_none() {
            let s = self.quad.state();
            if let Some(contact) = self.collision.check(mesh, &s.pose) {
                self.crash = Some(CrashRecord {
                    time_ns: s.time_ns,
                    position_m: s.pose.translation.vector,
                    velocity_mps: s.velocity_world_mps,
                    contact,
                });
                self.quad.freeze();
            }
        }
        self.crash
    }

    /// Fills `out` with an IMU reading at the present plant time, with the next
    /// sequence number (0, 1, 2, …).
    pub fn imu_sample<R: Rng + ?Sized>(&mut self, rng: &mut R, out: &mut ImuSample) {
        let s = *self.quad.state();
        self.imu.sample(&s, s.time_ns, rng, out);
        out.seq = self.imu_seq;
        self.imu_seq += 1;
    }

    /// The IMU sample period, ns.
    pub fn imu_period_ns(&self) -> u64 {
        self.imu.config().period_ns()
    }

    /// Plant time at which the next IMU sample is due on the fixed IMU grid
    /// (sample n at n · period), ns: advance to it, then call [`Self::imu_sample`].
    pub fn next_imu_due_ns(&self) -> u64 {
        self.imu_seq.saturating_mul(self.imu_period_ns())
    }

    /// The state after the last step.
    pub fn state(&self) -> &VehicleState {
        self.quad.state()
    }

    /// Plant time, ns.
    pub fn time_ns(&self) -> u64 {
        self.quad.time_ns()
    }

    /// The crash, if there was one.
    pub fn crash(&self) -> Option<&CrashRecord> {
        self.crash.as_ref()
    }

    /// The quadrotor (for its parameters and gusts).
    pub fn quadrotor(&self) -> &Quadrotor {
        &self.quad
    }

    /// The IMU (for its present biases).
    pub fn imu(&self) -> &Imu {
        &self.imu
    }

    /// The collision sphere.
    pub fn collision(&self) -> &Collision {
        &self.collision
    }
}
