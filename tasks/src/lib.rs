//! Per-frame algorithms of the paper, written to the real-time rules of
//! docs/DESIGN.md: each step is a struct holding its preallocated state, with one
//! `step` method over fixed-capacity inputs and outputs. No step allocates,
//! panics on bad data, or runs a loop that is not bounded by a constant.
//!
//! Frame order (paper, docs/DESIGN.md): [`attitude`] (roll, pitch) → [`fusion`]
//! (stabilized points) → [`raster`] (CNN image) → ψd from the CNN (crate
//! `tunnel-models`) → [`section`] → [`rdp`] → [`polylabel`] (circle C) →
//! [`control`]. [`chain::Chain`] runs them in that order for tests and
//! benches; [`synthetic`] makes analytic scans of ideal tunnels.
//!
//! ```
//! use tunnel_tasks::{chain::{Chain, ChainConfig}, synthetic::SyntheticTunnel};
//! let scan = SyntheticTunnel::horseshoe(2.0, 1.2).scan();
//! let mut chain = Box::new(Chain::new(&scan, ChainConfig::default()).unwrap());
//! let out = chain.step(&scan, 0.0, 0.0, 0.0, 1.0 / 60.0).unwrap();
//! assert!(out.rdp.vertices_in >= 10 * out.rdp.vertices_out);
//! assert!(out.circle.radius_m > 1.0);
//! ```

#![warn(missing_docs)]

pub mod ahead;
pub mod angle;
pub mod attitude;
pub mod chain;
pub mod coast;
pub mod control;
pub mod distance;
pub mod forward;
pub mod fusion;
pub mod junction;
pub mod key_error;
pub mod multi_scan;
pub mod points;
pub mod polylabel;
pub mod raster;
pub mod rdp;
pub mod section;
pub mod synthetic;

pub use points::{MAX_POINTS, PointCloud};
