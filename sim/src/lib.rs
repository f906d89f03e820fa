//! The simulator plant: procedural tunnels and mesh I/O, LiDAR ray casting against a
//! parry3d BVH, the quadrotor and its IMU, and the paper's scenarios.
//!
//! Conventions (docs/DESIGN.md): world x east-ish, y north-ish, z up; poses are
//! `nalgebra::Isometry3<f64>` world←body with the body FLU; the plant integrates in f64 and
//! publishes f32 samples.
//!
//! ```
//! use rand::SeedableRng;
//! use tunnel_sim::{lidar, scenario::Scenario, world::World};
//! let mut sc = Scenario::by_name("straight").unwrap();
//! sc.spec.length_m = 20.0;
//! let tunnel = sc.generate().unwrap();
//! let world = World::from_tunnel(&tunnel).unwrap();
//! let pose = sc.start_pose(&tunnel.axis);
//! let mut scan = lidar::empty_scan_sample();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! lidar::LidarPair::paper_default().cast(&world, &pose, 0, 0, &mut rng, &mut scan);
//! assert!(world.axis().unwrap().psi_d(&pose).abs() < 1e-9);
//! ```

#![warn(missing_docs)]

pub mod lidar;
pub mod mesh;
pub mod network;
pub mod scenario;
pub mod tunnel;
pub mod vehicle;
pub mod world;
