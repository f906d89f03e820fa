//! Child processes of the bench (`fly`, `certify`): killed when dropped, so a
//! failed run leaves nothing behind, and stopped with SIGTERM then SIGKILL.

use std::process::{Child, ExitStatus};
use std::time::{Duration, Instant};
use tunnel_timing::signals::termination_requested;

/// Why waiting for, stopping or preparing a child process failed.
#[derive(Debug, thiserror::Error)]
pub enum ChildError {
    /// Waiting for or signalling the child failed.
    #[error(transparent)]
    Wait(#[from] std::io::Error),
    /// This process was asked to stop (SIGINT or SIGTERM) while waiting; the child was stopped.
    #[error("stopped by a signal")]
    Stopped,
    /// The child had already been waited for.
    #[error("the child process was already reaped")]
    AlreadyReaped,
    /// The scratch directory could not be created.
    #[error("creating {path}: {io_error}")]
    ScratchDir {
        /// The directory.
        path: std::path::PathBuf,
        /// Why it could not be created.
        io_error: std::io::Error,
    },
}

/// A per-run service-name prefix: `"{what}/{pid}/{nanoseconds}"`.
pub fn unique_prefix(what: &str) -> String {
    format!(
        "{what}/{}/{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    )
}

/// A child process killed when dropped.
pub struct Reaped(Option<Child>);

impl Drop for Reaped {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Reaped {
    /// Takes ownership of a started child.
    pub fn new(child: Child) -> Self {
        Self(Some(child))
    }

    /// The child's pid, while it runs.
    pub fn id(&self) -> Option<u32> {
        self.0.as_ref().map(Child::id)
    }

    /// Waits for the child to exit.
    pub fn wait(&mut self) -> Result<Option<ExitStatus>, ChildError> {
        match self.0.take() {
            None => Ok(None),
            Some(mut c) => Ok(Some(c.wait()?)),
        }
    }

    /// Exit status if the child has exited (it is then forgotten).
    pub fn try_wait(&mut self) -> Result<Option<ExitStatus>, ChildError> {
        match self.0.as_mut() {
            None => Ok(None),
            Some(c) => {
                let s = c.try_wait()?;
                if s.is_some() {
                    self.0 = None;
                }
                Ok(s)
            }
        }
    }

    /// Waits for the child to exit. When this process is asked to stop
    /// (SIGINT or SIGTERM with `signals::install_termination_handler`), stops
    /// the child first ([`Reaped::terminate`]) and fails.
    pub fn wait_unless_stopped(&mut self, grace: Duration) -> Result<ExitStatus, ChildError> {
        loop {
            if termination_requested() {
                self.terminate(grace)?;
                return Err(ChildError::Stopped);
            }
            if self.0.is_none() {
                return Err(ChildError::AlreadyReaped);
            }
            if let Some(s) = self.try_wait()? {
                return Ok(s);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// SIGTERM, then wait up to `grace` (SIGKILL after it).
    pub fn terminate(&mut self, grace: Duration) -> Result<Option<ExitStatus>, ChildError> {
        let Some(c) = self.0.as_mut() else {
            return Ok(None);
        };
        // SAFETY: kill(2) on our own child's pid.
        unsafe {
            libc::kill(c.id() as libc::pid_t, libc::SIGTERM);
        }
        let start = Instant::now();
        while start.elapsed() < grace {
            if let Some(s) = c.try_wait()? {
                self.0 = None;
                return Ok(Some(s));
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = c.kill();
        let s = c.wait()?;
        self.0 = None;
        Ok(Some(s))
    }
}

/// A scratch directory of one run (configuration, child outputs), removed
/// however the run ends.
pub struct ScratchDir(std::path::PathBuf);

impl ScratchDir {
    /// Creates `std::env::temp_dir()/name`.
    pub fn create(name: &str) -> Result<Self, ChildError> {
        let dir = std::env::temp_dir().join(name);
        if let Err(io_error) = std::fs::create_dir_all(&dir) {
            return Err(ChildError::ScratchDir {
                path: dir,
                io_error,
            });
        }
        Ok(Self(dir))
    }

    /// The directory.
    pub fn path(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
