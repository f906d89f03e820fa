//! Jitter and latency certification runs (`tunnel certify`), as a library the command line
//! calls.
//!
//! A run starts the simulator plant (`tunnel sim --realtime`, scans on the
//! wall clock at 60 Hz) and the executive (time-triggered, with the real-time
//! setup of its configuration) as two processes that talk only over iceoryx2,
//! plus a command consumer that waits on the command event and measures the
//! IPC latency. The executive keeps one [`tunnel_executive::FrameRecord`] per
//! frame (release, frame time, task wall and CPU times, scan age, processing
//! latency) and hands them over when it stops; [`analysis`] turns them into
//! percentiles, counters and pass/fail checks, [`hlog_out`] into HdrHistogram
//! interval logs, [`markdown`] and [`plot`] into the reviewer's evidence.
//! Optionally a bounded background stressor ([`load`]) runs during the whole
//! run, and `cyclictest` ([`cyclictest`]) measures the OS floor under the
//! same priority, interval, duration and load afterwards.
//!
//! [`run::certify`] is the whole run; [`exec_child`] is the executive's
//! process (a hidden role of `tunnel certify`). The report's per-task rows are the budget
//! table's own [`tunnel_timing::TaskSummary`], and the executive's summary travels as its
//! own [`tunnel_executive::RunSummary`].

#![warn(missing_docs)]

pub mod analysis;
pub mod consumer;
pub mod cyclictest;
pub mod error;
pub mod exec_child;
pub mod hlog_out;
pub mod load;
pub mod markdown;
pub mod plot;
pub mod report;
pub mod run;
