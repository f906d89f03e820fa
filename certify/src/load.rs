//! The bounded background stressor of a certification run (`--load`).
//!
//! It runs on the cores other than the executive's: on every online CPU but
//! the one `rt.cpu` pins the executive to, or, without pinning, on all CPUs
//! but CPU 0 (one worker per such CPU; on a one-CPU machine, one worker on
//! that CPU). It uses `stress-ng` (Debian package `stress-ng`) when installed,
//! else the built-in stressor: spinning threads (`cpu`), threads writing over
//! a 64 MiB buffer each (`memory`), threads writing and fsyncing a temporary
//! file of at most 64 MiB each (`io`). Both are bounded: by a timeout, and by
//! [`RunningLoad::stop`] at the end of the run.

use super::error::{CertifyError, Result};
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What kind of load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LoadKind {
    /// No stressor.
    None,
    /// CPU-bound spinning.
    Cpu,
    /// Memory bandwidth and page touching.
    Memory,
    /// File writes with fsync.
    Io,
}

/// Which stressor to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LoadTool {
    /// stress-ng when installed, else the built-in one.
    Auto,
    /// stress-ng (an error when it is not installed).
    StressNg,
    /// The project's own stressor threads.
    BuiltIn,
}

/// The load as reported.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LoadReport {
    /// Kind of load.
    pub kind: LoadKind,
    /// "stress-ng", "built-in" or "none".
    pub tool: String,
    /// Workers started.
    pub workers: usize,
    /// CPUs the workers were pinned to.
    pub cpus: Vec<usize>,
    /// The stress-ng command line, if used.
    pub command: Option<String>,
    /// The stressor was still running when stopped (it did not die early).
    pub ran_to_end: bool,
}

/// Bytes each memory worker writes over.
const MEMORY_BYTES: usize = 64 << 20;
/// Largest temporary file of an io worker, bytes.
const IO_FILE_BYTES: u64 = 64 << 20;
/// Bytes written per io call.
const IO_CHUNK: usize = 1 << 20;

/// The CPUs the load runs on, given the executive's pinned CPU and the CPUs online.
pub fn load_cpus(exec_cpu: Option<usize>, online: usize) -> Vec<usize> {
    let online = online.max(1);
    let avoid = exec_cpu.filter(|c| *c < online).unwrap_or(0);
    let others: Vec<usize> = (0..online).filter(|c| *c != avoid).collect();
    if others.is_empty() { vec![0] } else { others }
}

/// Whether `program` is found on `PATH`.
pub fn on_path(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

enum Running {
    None,
    StressNg(Child),
    BuiltIn(Arc<AtomicBool>, Vec<JoinHandle<()>>),
}

/// A started stressor.
pub struct RunningLoad {
    running: Running,
    report: LoadReport,
}

impl Drop for RunningLoad {
    fn drop(&mut self) {
        self.halt();
    }
}

impl RunningLoad {
    /// Starts `kind` on `cpus` for at most `timeout`, with `tool`; io files go in `tmp`.
    pub fn start(
        kind: LoadKind,
        tool: LoadTool,
        cpus: &[usize],
        timeout: Duration,
        tmp: &Path,
    ) -> Result<Self> {
        let mut report = LoadReport {
            kind,
            tool: "none".into(),
            workers: 0,
            cpus: Vec::new(),
            command: None,
            ran_to_end: true,
        };
        if kind == LoadKind::None {
            return Ok(Self {
                running: Running::None,
                report,
            });
        }
        report.workers = cpus.len().max(1);
        report.cpus = cpus.to_vec();
        let stress_ng = on_path("stress-ng");
        let use_stress_ng = match tool {
            LoadTool::Auto => stress_ng.is_some(),
            LoadTool::StressNg => true,
            LoadTool::BuiltIn => false,
        };
        let running = if use_stress_ng {
            let exe = stress_ng.ok_or(CertifyError::NoStressNg)?;
            let n = report.workers.to_string();
            let mut args: Vec<String> = match kind {
                LoadKind::Cpu => vec!["--cpu".into(), n],
                LoadKind::Memory => vec![
                    "--vm".into(),
                    n,
                    "--vm-bytes".into(),
                    format!("{}M", MEMORY_BYTES >> 20),
                ],
                LoadKind::Io => vec![
                    "--hdd".into(),
                    n,
                    "--hdd-bytes".into(),
                    format!("{}M", IO_FILE_BYTES >> 20),
                    "--temp-path".into(),
                    tmp.display().to_string(),
                ],
                LoadKind::None => Vec::new(),
            };
            let list: Vec<String> = cpus.iter().map(|c| c.to_string()).collect();
            args.extend([
                "--taskset".into(),
                list.join(","),
                "--timeout".into(),
                format!("{}s", timeout.as_secs().max(1)),
                "--quiet".into(),
            ]);
            report.command = Some(format!("stress-ng {}", args.join(" ")));
            report.tool = "stress-ng".into();
            let mut cmd = Command::new(exe);
            cmd.args(&args).stdout(Stdio::null()).stderr(Stdio::null());
            std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
            Running::StressNg(cmd.spawn().map_err(|source| CertifyError::Start {
                step: "starting stress-ng",
                source,
            })?)
        } else {
            report.tool = "built-in".into();
            let stop = Arc::new(AtomicBool::new(false));
            let deadline = Instant::now() + timeout;
            let mut handles = Vec::new();
            for (i, &cpu) in cpus.iter().enumerate() {
                let stop = stop.clone();
                let file = tmp.join(format!("certify-io-{}-{i}.tmp", std::process::id()));
                handles.push(
                    std::thread::Builder::new()
                        .name(format!("certify-load-{i}"))
                        .spawn(move || {
                            pin_current_thread(cpu);
                            let running =
                                || !stop.load(Ordering::Relaxed) && Instant::now() < deadline;
                            match kind {
                                LoadKind::Cpu => spin(running),
                                LoadKind::Memory => touch_memory(running),
                                LoadKind::Io => write_file(&file, running),
                                LoadKind::None => {}
                            }
                        })
                        .map_err(|source| CertifyError::Start {
                            step: "starting a load thread",
                            source,
                        })?,
                );
            }
            Running::BuiltIn(stop, handles)
        };
        Ok(Self { running, report })
    }

    /// Stops the stressor and returns its report.
    pub fn stop(mut self) -> LoadReport {
        self.halt();
        self.report.clone()
    }

    fn halt(&mut self) {
        match std::mem::replace(&mut self.running, Running::None) {
            Running::None => {}
            Running::StressNg(mut child) => {
                if let Ok(Some(_)) = child.try_wait() {
                    self.report.ran_to_end = false;
                }
                let pgid = child.id() as libc::pid_t;
                // SAFETY: signals our own child's process group (stress-ng and its workers).
                unsafe {
                    libc::kill(-pgid, libc::SIGTERM);
                }
                let start = Instant::now();
                while start.elapsed() < Duration::from_secs(5) {
                    if let Ok(Some(_)) = child.try_wait() {
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
                // SAFETY: as above; a no-op when the group is gone.
                unsafe {
                    libc::kill(-pgid, libc::SIGKILL);
                }
                let _ = child.wait();
            }
            Running::BuiltIn(stop, handles) => {
                if handles.iter().any(|h| h.is_finished()) {
                    self.report.ran_to_end = false;
                }
                stop.store(true, Ordering::SeqCst);
                for h in handles {
                    let _ = h.join();
                }
            }
        }
    }
}

fn pin_current_thread(cpu: usize) {
    if cpu >= tunnel_timing::rt::CPU_SET_CAPACITY {
        return;
    }
    // SAFETY: cpu_set_t is plain data and cpu is below its capacity.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
    }
}

fn spin(running: impl Fn() -> bool) {
    let mut x = 1u64;
    while running() {
        for _ in 0..100_000 {
            x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        }
        std::hint::black_box(x);
    }
}

fn touch_memory(running: impl Fn() -> bool) {
    let mut buf = vec![0u8; MEMORY_BYTES];
    let mut v = 0u8;
    while running() {
        v = v.wrapping_add(1);
        for chunk in buf.chunks_mut(64) {
            chunk[0] = v;
        }
        std::hint::black_box(&buf);
    }
}

fn write_file(path: &Path, running: impl Fn() -> bool) {
    let Ok(mut f) = std::fs::File::create(path) else {
        return;
    };
    let chunk = vec![0x5au8; IO_CHUNK];
    let mut written = 0u64;
    while running() {
        if f.write_all(&chunk).is_err() {
            break;
        }
        written += IO_CHUNK as u64;
        if written.is_multiple_of(8 * IO_CHUNK as u64) {
            let _ = f.sync_data();
        }
        if written >= IO_FILE_BYTES {
            written = 0;
            let _ = f.rewind();
        }
    }
    drop(f);
    let _ = std::fs::remove_file(path);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn load_avoids_the_executive_cpu() {
        assert_eq!(load_cpus(Some(1), 2), vec![0]);
        assert_eq!(load_cpus(None, 2), vec![1]);
        assert_eq!(load_cpus(Some(0), 4), vec![1, 2, 3]);
        assert_eq!(load_cpus(None, 1), vec![0]);
        // A pinned CPU that does not exist: treated as unpinned.
        assert_eq!(load_cpus(Some(999), 2), vec![1]);
    }
}
