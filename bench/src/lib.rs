//! The closed-loop bench: the simulator plant as a process of its own that talks to the
//! executive only through iceoryx2 samples, the flight record and report it keeps, and the
//! plots drawn from them.
//!
//! [`plant_loop::PlantLoop`] is the plant's process; [`flight::Flight`] the course it flies;
//! [`report::FlightReport`] what a flight reports; [`plot`] draws flights and tunnels.
//!
//! ```
//! use tunnel_bench::plant_loop::PlantOptions;
//!
//! // The plant scans at the LiDARs' rate (60 Hz by default), lock-step unless asked.
//! let opt = PlantOptions::default();
//! assert!(!opt.realtime);
//! ```

#![warn(missing_docs)]

pub mod autopilot;
pub mod campaign;
pub mod child;
pub mod ended_by;
pub mod fault;
pub mod fault_expect;
pub mod fault_inject;
pub mod fault_table;
pub mod flight;
pub mod flight_error;
pub mod local_frame;
pub mod nan;
pub mod net_progress;
pub mod plant_error;
pub mod plant_loop;
pub mod plant_ports;
pub mod plot;
pub mod pose_history;
pub mod record;
pub mod report;
pub mod row;
pub mod sweep_clock;
pub mod wall_stop;
