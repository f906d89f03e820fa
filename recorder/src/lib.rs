//! The flight recorder and deterministic replay of the tunnel executive.
//!
//! The executive hands a copy of every step's inputs and outputs to a
//! bounded queue ([`tunnel_executive::tap`]); [`Recorder`] drains it on its
//! own thread into an MCAP file (zstd chunks, one closed at least every
//! second, so a killed process loses at most the last second): one channel per
//! input service with the exact sample bytes (schema: the versioned type
//! name), the command, the telemetry and each step's clocks, plus
//! Foxglove-displayable JSON channels ([`foxglove`]). The configuration, the
//! weights' SHA-256 and manifest and the binary's version are attachments and
//! metadata ([`RunInfo`]). On the bench the simulator's ground truth is recorded
//! beside them ([`truth`]).
//!
//! [`Recording::read`] reads a file back, checking every chunk's and
//! attachment's CRC, the data section's and the summary's ([`scan`]), and tells a file cut
//! short (read up to its last whole chunk) from a corrupt one; and
//! [`replay::replay`] re-runs the executive's frames on its inputs, comparing
//! every command and telemetry field bit for bit.

#![warn(missing_docs)]

pub mod channels;
pub mod diff;
pub mod foxglove;
mod identify;
pub mod info;
pub mod plot;
pub mod read;
pub mod replay;
pub mod scan;
pub mod thread;
pub mod truth;
pub mod wire;
pub mod writer;

pub use info::RunInfo;
pub use read::{Recording, Step};
pub use thread::Recorder;
pub use writer::FlightWriter;

/// `e` and its causes, on one line (a write failure's OS error is a cause).
pub(crate) fn with_causes(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        s += &format!(": {c}");
        cause = c.source();
    }
    s
}

/// Why recording or reading a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created, written or read (the OS error is part
    /// of the message, not a separate cause, so a chain prints it once).
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The MCAP library refused a record.
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A record could not be encoded or decoded as JSON.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// The file holds something this build cannot read.
    #[error("{0}")]
    Format(String),
    /// A record of the file fails its CRC or its framing, or records that
    /// must agree do not.
    #[error("recording corrupt: {0}")]
    Corrupt(String),
    /// The simulator's truth could not be subscribed to or read.
    #[error("the truth topic: {0}")]
    Bus(String),
    /// A write failed mid-run; the run went on without recording.
    #[error(
        "writing the recording failed after {steps_written} steps; {steps_lost} steps after it were not recorded: {why}"
    )]
    WriteFailed {
        /// Steps handed to the writer before the failure (the last open
        /// chunk's may not be in the file).
        steps_written: u64,
        /// Steps taken from the queue after it and not recorded.
        steps_lost: u64,
        /// The failure, with its causes.
        why: String,
    },
    /// The recorder thread panicked.
    #[error("the recorder thread panicked")]
    Panicked,
}
