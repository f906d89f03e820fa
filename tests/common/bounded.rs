//! Every process a test starts ends within a limit: a child that outlives it is killed
//! and the test fails naming it, with what it printed and where each of its threads
//! stood (gdb's backtrace), so a hang is a failure with a reason and never a test run
//! that runs out of time.
//!
//! ```ignore
//! use common::bounded::{Within, MINUTE};
//! let out = Command::new("true").output_within(MINUTE);
//! assert!(out.status.success());
//! ```

use std::io::Read;
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::thread::JoinHandle;
use std::time::Duration;
use wait_timeout::ChildExt;

/// The limit of a short command (a refusal, a generated mesh, a short flight).
pub const MINUTE: Duration = Duration::from_secs(60);

/// The limit of a whole flight or run: the longest of the suite takes about a minute on
/// an idle machine.
pub const FLIGHT: Duration = Duration::from_secs(600);

/// Waits for `child` at most `limit`; kills it and fails the test naming `what` if it
/// is still running then.
pub fn wait_within(child: &mut Child, limit: Duration, what: &str) -> ExitStatus {
    match child.wait_timeout(limit).expect("waiting for a child") {
        Some(status) => status,
        None => {
            let stacks = backtraces(child.id());
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "{what} (pid {}) still ran after {limit:?}: killed\n{stacks}",
                child.id()
            );
        }
    }
}

/// [`Command::output`] and [`Command::status`] with a time limit.
pub trait Within {
    /// Runs to the end with stdout and stderr captured, within `limit`.
    fn output_within(&mut self, limit: Duration) -> Output;
    /// Runs to the end with the streams as configured, within `limit`.
    fn status_within(&mut self, limit: Duration) -> ExitStatus;
}

impl Within for Command {
    fn output_within(&mut self, limit: Duration) -> Output {
        let what = format!("{self:?}");
        // Its own process group: the processes it starts hold the pipes too, and are
        // killed with it.
        let mut child = self
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .process_group(0)
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {what}: {e}"));
        let stdout = drain(child.stdout.take());
        let stderr = drain(child.stderr.take());
        let status = child.wait_timeout(limit).expect("waiting for a child");
        let stacks = if status.is_none() {
            let stacks = backtraces(child.id());
            kill_group(&mut child);
            stacks
        } else {
            String::new()
        };
        let (stdout, stderr) = (join(stdout), join(stderr));
        let Some(status) = status else {
            panic!(
                "{what} still ran after {limit:?}: killed\n{}\n{}\n{stacks}",
                String::from_utf8_lossy(&stdout),
                String::from_utf8_lossy(&stderr)
            );
        };
        Output {
            status,
            stdout,
            stderr,
        }
    }

    fn status_within(&mut self, limit: Duration) -> ExitStatus {
        let what = format!("{self:?}");
        let mut child = self
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {what}: {e}"));
        wait_within(&mut child, limit, &what)
    }
}

/// Where every thread of `pid` stands, from gdb (on the test machines; a line saying why
/// not otherwise).
fn backtraces(pid: u32) -> String {
    let gdb = Command::new("gdb")
        .args([
            "-p",
            &pid.to_string(),
            "-batch",
            "-ex",
            "thread apply all bt",
        ])
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .output();
    match gdb {
        Ok(out) => format!(
            "backtraces of pid {pid}:\n{}",
            String::from_utf8_lossy(&out.stdout)
        ),
        Err(e) => format!("no backtraces of pid {pid}: gdb: {e}"),
    }
}

/// SIGKILL to the child's process group (it leads it), then reaps the child.
fn kill_group(child: &mut Child) {
    let group = libc::pid_t::try_from(child.id()).expect("a pid fits pid_t");
    // SAFETY: kill(2) takes any pid; a negative one names the process group.
    unsafe { libc::kill(-group, libc::SIGKILL) };
    let _ = child.wait();
}

/// Reads a pipe to its end on its own thread, so a full pipe never blocks the child.
fn drain(pipe: Option<impl Read + Send + 'static>) -> Option<JoinHandle<Vec<u8>>> {
    pipe.map(|mut p| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            let _ = p.read_to_end(&mut bytes);
            bytes
        })
    })
}

fn join(reader: Option<JoinHandle<Vec<u8>>>) -> Vec<u8> {
    reader.and_then(|r| r.join().ok()).unwrap_or_default()
}
