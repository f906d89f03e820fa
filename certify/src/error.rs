//! Why a certification run, or the executive's side of one, failed: one variant per step
//! that can fail, with the file or the step it was at.

use std::path::PathBuf;
use std::process::ExitStatus;
use std::time::Duration;
use tunnel_bench::child::ChildError;
use tunnel_executive::config::ConfigError;
use tunnel_executive::runner::RunError;
use tunnel_ipc::BusError;
use tunnel_timing::{HistogramCreateError, HlogWriteError, RtError};

/// Why a certification run failed.
#[derive(Debug, thiserror::Error)]
pub enum CertifyError {
    /// The flight recorder of `--record` failed.
    #[error("recording: {0}")]
    Record(#[from] tunnel_recorder::RecordError),
    /// `--duration 0` was asked for.
    #[error("--duration must be at least 1 s")]
    ZeroDuration,
    /// The configuration needs CNN weights that are not on disk.
    #[error(
        "the CNN weights {weights} are missing: train them (`tunnel train`) or certify with --estimator geometric"
    )]
    MissingWeights {
        /// The weights file the configuration names.
        weights: PathBuf,
    },
    /// The executive's configuration is invalid or could not be read.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A file or directory could not be created.
    #[error("creating {path}")]
    Create {
        /// The file or directory.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A file could not be read.
    #[error("reading {path}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A file could not be written.
    #[error("writing {path}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A child process or thread could not be started; `step` says which.
    #[error("{step}")]
    Start {
        /// What was being started, e.g. `"starting the plant process"`.
        step: &'static str,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Another I/O operation failed (the configuration file, a thread).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A JSON file could not be parsed; `what` says which.
    #[error("{what}")]
    Parse {
        /// What was being parsed, e.g. `"parsing the noise report"`.
        what: &'static str,
        /// Why.
        #[source]
        source: serde_json::Error,
    },
    /// A report could not be serialised.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// Waiting for or stopping a child process failed.
    #[error(transparent)]
    Child(#[from] ChildError),
    /// The plant process could not be found to stop.
    #[error("the plant process vanished")]
    PlantVanished,
    /// The plant's process failed before the executive finished (its own
    /// message is on stderr above); the executive was stopped.
    #[error(
        "the plant process exited with {0} before the executive finished; the executive was stopped"
    )]
    PlantFailed(ExitStatus),
    /// The executive's process did not exit successfully.
    #[error("the executive process exited with {0}")]
    ExecutiveFailed(ExitStatus),
    /// The executive did not finish its frames in time.
    #[error("the executive did not finish {frames} frames within {limit:?}")]
    ExecutiveTimeout {
        /// Frames asked for.
        frames: u64,
        /// Time allowed.
        limit: Duration,
    },
    /// SIGINT or SIGTERM while the run's processes were up; they and the load were stopped.
    #[error("stopped by a signal; the run's processes and load were stopped")]
    Stopped,
    /// SIGINT or SIGTERM during the `tunnel noise` or the cyclictest step.
    #[error("stopped by a signal during {step}")]
    StoppedDuring {
        /// The step: `"tunnel noise"` or `"cyclictest"`.
        step: &'static str,
    },
    /// `tunnel noise` did not exit successfully.
    #[error("tunnel noise exited with {0}")]
    NoiseFailed(ExitStatus),
    /// cyclictest did not exit successfully.
    #[error("{command} exited with {status}: {stderr}")]
    CyclictestFailed {
        /// The command line.
        command: String,
        /// Its exit status.
        status: ExitStatus,
        /// Its standard error, trimmed.
        stderr: String,
    },
    /// cyclictest's JSON lacks a field of thread 0.
    #[error("cyclictest JSON has no thread.0.{0}")]
    CyclictestField(String),
    /// `--load-tool stress-ng` was asked for but stress-ng is not on `PATH`.
    #[error("--load-tool stress-ng: stress-ng is not installed (apt-get install stress-ng)")]
    NoStressNg,
    /// The command consumer thread panicked.
    #[error("the command consumer thread panicked")]
    ConsumerPanicked,
    /// The consumer's or the executive's iceoryx2 node or ports could not be opened.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// The real-time setup (policy, affinity, locking) failed where it is required.
    #[error(transparent)]
    Rt(#[from] RtError),
    /// The executive could not be built for the run.
    #[error("building the executive for certification")]
    BuildExecutive(#[source] RunError),
    /// The executive failed during its frames.
    #[error(transparent)]
    Run(#[from] RunError),
    /// capget(2) or capset(2) failed while dropping real-time capabilities.
    #[error("{call} failed: {os_error}")]
    Capabilities {
        /// `"capget"` or `"capset"`.
        call: &'static str,
        /// The OS error.
        os_error: std::io::Error,
    },
    /// A latency histogram could not be created.
    #[error(transparent)]
    Histogram(#[from] HistogramCreateError),
    /// An HdrHistogram log could not be written.
    #[error(transparent)]
    Hlog(#[from] HlogWriteError),
    /// A series the analysis needs was not recorded.
    #[error("no series {0}")]
    NoSeries(String),
    /// A task's series was not recorded.
    #[error("no series for task {0}")]
    NoTaskSeries(String),
    /// The finished percentile plot could not be written to its file.
    #[error("writing {path}")]
    PlotWrite {
        /// The plot file.
        path: PathBuf,
        /// Why.
        #[source]
        source: plotters::prelude::DrawingAreaErrorKind<std::io::Error>,
    },
    /// Drawing the percentile plot failed.
    #[error(transparent)]
    Plot(#[from] plotters::prelude::DrawingAreaErrorKind<std::io::Error>),
}

/// The result of a certification step.
pub type Result<T> = std::result::Result<T, CertifyError>;

/// `e` and its causes joined by `": "`, as a report note shows them.
pub fn with_causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}
