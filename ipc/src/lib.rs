//! Zero-copy sample types shared between the executive, the simulator plant,
//! sensor drivers and the flight-controller bridge, and the names of the
//! iceoryx2 services that carry them.
//!
//! Every sample is `#[repr(C)]`, fixed size, pointer free and derives
//! iceoryx2's [`ZeroCopySend`](iceoryx2::prelude::ZeroCopySend), so a
//! publisher can loan a chunk of shared memory, write it in place and send it
//! without a copy. Each type carries a versioned type name: a process built
//! against an older layout fails to open the service instead of misreading it.
//!
//! ```
//! use tunnel_ipc::{CommandSample, Mode};
//! let hover = CommandSample::hover(7, 1_000, [6, 6], 900);
//! assert_eq!(hover.mode(), Some(Mode::Hover));
//! assert_eq!(hover.vx_mps, 0.0);
//! ```

#![warn(missing_docs)]

pub mod board;
mod branch;
mod bus;
mod bytes;
mod command;
mod driver_stats;
pub mod epoch;
mod fc_link;
mod geometry;
mod imu;
mod mode;
mod mount;
mod names;
pub mod root;
mod scan;
mod telemetry;
pub mod topic;
mod truth;
pub mod wait;
pub mod wire_tap;
mod zeroed;

pub use board::{COMMAND_KEY, OUTPUT_BOARD, OutputLoan, OutputReader, OutputWriter, TELEMETRY_KEY};
pub use branch::{BranchCode, BranchSample};
pub use bus::{Bus, BusError, MAX_WRITERS};
pub use bytes::SampleBytes;
pub use command::CommandSample;
pub use driver_stats::LidarDriverStats;
pub use epoch::{Admission, RunFollower, random_epoch};
pub use fc_link::{FC_LINK_PERIOD_NS, FcLink, FcLinkSample};
pub use geometry::{LidarGeometry, LidarGeometryError};
pub use imu::ImuSample;
pub use mode::{Mode, PsiSource, Reason};
pub use mount::{
    Mount, MountNameError, SCAN_BOTTOM_STATS_TOPIC, SCAN_BOTTOM_TOPIC, SCAN_TOP_STATS_TOPIC,
    SCAN_TOP_TOPIC,
};
pub use names::{
    BRANCH, COMMAND, FC_LINK, IMU, SCAN, SCAN_BOTTOM, SCAN_TOP, ServiceNameError, TELEMETRY, TRUTH,
    service_name,
};
pub use scan::{LidarSample, LidarScan, MAX_BEAMS, ScanSample};
pub use telemetry::{MAX_TASKS, TelemetrySample};
pub use topic::{BRANCH_TOPIC, FC_LINK_TOPIC, IMU_TOPIC, TRUTH_TOPIC, Topic};
pub use truth::TruthSample;
pub use zeroed::Zeroed;
