//! The executive's process during a certification run: builds the executive
//! from the prepared configuration, reserves one frame record per expected
//! frame, applies the real-time setup (warning, not failing, on what cannot
//! be applied unless `rt.required`), runs `frames` time-triggered frames and
//! writes [`ExecOutput`] as JSON.

use super::error::{CertifyError, Result};
use iceoryx2::prelude::*;
use std::path::Path;
use tunnel_executive::config::Config;
use tunnel_executive::{Executive, FrameRecord, RunSummary};
use tunnel_ipc::Bus;
use tunnel_timing::RtReport;
use tunnel_timing::signals;

/// What the executive's process hands back to the certification run.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ExecOutput {
    /// The executive's own run summary.
    pub summary: RunSummary,
    /// The real-time setup obtained.
    pub rt: RtReport,
    /// Task names of the budget table, in table order (index of `task_ns`).
    pub task_names: Vec<String>,
    /// Budget of each task, µs, in table order.
    pub task_budgets_us: Vec<u32>,
    /// One record per frame.
    pub records: Vec<FrameRecord>,
    /// Frames that did not fit in the record buffer.
    pub dropped_records: u64,
    /// Frame period, ns.
    pub period_ns: u64,
}

/// Linux capability numbers (linux/capability.h).
const CAP_IPC_LOCK: u32 = 14;
const CAP_SYS_NICE: u32 = 23;
/// `_LINUX_CAPABILITY_VERSION_3`.
const CAPABILITY_VERSION_3: u32 = 0x2008_0522;

#[repr(C)]
struct CapHeader {
    version: u32,
    pid: libc::c_int,
}

#[repr(C)]
#[derive(Clone, Copy, Default)]
struct CapData {
    effective: u32,
    permitted: u32,
    inheritable: u32,
}

/// Drops CAP_SYS_NICE and CAP_IPC_LOCK from this process, so SCHED_FIFO and
/// `mlockall` are subject to RLIMIT_RTPRIO / RLIMIT_MEMLOCK as for an
/// unprivileged deployment (even when started as root).
pub fn drop_rt_capabilities() -> Result<()> {
    let mut header = CapHeader {
        version: CAPABILITY_VERSION_3,
        pid: 0,
    };
    let mut data = [CapData::default(); 2];
    // SAFETY: header and a two-element data array, as capget(2) requires for
    // version 3.
    let rc = unsafe { libc::syscall(libc::SYS_capget, &mut header, data.as_mut_ptr()) };
    if rc != 0 {
        return Err(CertifyError::Capabilities {
            call: "capget",
            os_error: std::io::Error::last_os_error(),
        });
    }
    for cap in [CAP_IPC_LOCK, CAP_SYS_NICE] {
        let (word, bit) = ((cap / 32) as usize, 1u32 << (cap % 32));
        for d in data.get_mut(word).into_iter() {
            d.effective &= !bit;
            d.permitted &= !bit;
            d.inheritable &= !bit;
        }
    }
    // SAFETY: as above; capset only lowers capabilities here.
    let rc = unsafe { libc::syscall(libc::SYS_capset, &mut header, data.as_ptr()) };
    if rc != 0 {
        return Err(CertifyError::Capabilities {
            call: "capset",
            os_error: std::io::Error::last_os_error(),
        });
    }
    Ok(())
}

/// Frames of each block with and without the flight recorder (`--record`):
/// 1 s at 60 Hz, so slow drifts of the platform fall on both alike.
pub const RECORD_BLOCK_FRAMES: u64 = 60;

/// Runs the executive's side of a certification run and writes `out`; with
/// `record`, the flight recorder records every other block of
/// [`RECORD_BLOCK_FRAMES`] frames there (its thread started before the
/// real-time setup, as `tunnel exec --record` does).
pub fn run_exec_child(
    config: &Path,
    frames: u64,
    out: &Path,
    drop_privileges: bool,
    record: Option<&Path>,
) -> Result<()> {
    signals::install_termination_handler();
    let cfg = Config::from_file(config)?;
    let bus = Bus::<ipc::Service>::open("tunnel-certify-exec", &cfg.ipc.prefix)?;
    let mut exec = Executive::new(cfg.clone(), &bus).map_err(CertifyError::BuildExecutive)?;
    exec.record_frames(
        usize::try_from(frames)
            .unwrap_or(usize::MAX)
            .saturating_add(16),
    );
    // The report and its names are allocated before the frames too.
    let budgets = exec.frame().budgets();
    let task_names: Vec<String> = budgets.iter().map(|(_, t)| t.name.to_string()).collect();
    let task_budgets_us: Vec<u32> = budgets.iter().map(|(_, t)| t.budget_us).collect();
    let recorder = match record {
        Some(path) => {
            let info = tunnel_recorder::RunInfo::of(&cfg, env!("CARGO_PKG_VERSION"))?;
            let reader = exec.tap(tunnel_executive::tap::DEFAULT_CAPACITY);
            exec.alternate_tap(RECORD_BLOCK_FRAMES);
            Some(tunnel_recorder::Recorder::start(reader, path, &info, None)?)
        }
        None => None,
    };
    if drop_privileges {
        drop_rt_capabilities()?;
    }
    let rt = tunnel_timing::rt::apply(&cfg.rt)?;
    for w in &rt.warnings {
        tracing::warn!("real-time setup: {w}");
    }
    let summary = exec.run(Some(frames))?;
    if let Some(r) = recorder {
        r.finish()?;
    }
    let output = ExecOutput {
        summary,
        rt,
        task_names,
        task_budgets_us,
        records: exec.frame_records().to_vec(),
        dropped_records: exec.dropped_records(),
        period_ns: cfg.frame.period_ns(),
    };
    std::fs::write(out, serde_json::to_vec(&output)?).map_err(|source| CertifyError::Write {
        path: out.to_path_buf(),
        source,
    })?;
    Ok(())
}
