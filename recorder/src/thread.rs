//! `Recorder`: the thread that drains the executive's tap into a
//! [`FlightWriter`]. It runs at the process's ordinary scheduling (start it
//! before the frame thread takes its real-time setup); when the queue is
//! empty it sleeps [`IDLE_SLEEP`], so it never spins against the frame.

use crate::writer::{FlightWriter, WriteCounts};
use crate::{RecordError, RunInfo};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;
use tunnel_executive::tap::TapReader;

/// How long the recorder sleeps when the queue is empty.
pub const IDLE_SLEEP: Duration = Duration::from_millis(5);

/// Records taken before the writer's clock is looked at again.
const BATCH: usize = 256;

/// A running recorder thread.
#[derive(Debug)]
pub struct Recorder {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<Result<WriteCounts, RecordError>>,
}

impl Recorder {
    /// Creates `path` for the run `info` and starts draining `reader` into it.
    pub fn start(reader: TapReader, path: &Path, info: &RunInfo) -> Result<Self, RecordError> {
        let writer = FlightWriter::create(path, info)?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let handle = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || drain(reader, writer, &flag))
            .map_err(|source| RecordError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(Self { stop, handle })
    }

    /// Takes what is left in the queue, writes the file's summary and
    /// closes it.
    pub fn finish(self) -> Result<WriteCounts, RecordError> {
        self.stop.store(true, Ordering::Release);
        self.handle.join().map_err(|_| RecordError::Panicked)?
    }
}

/// The thread: records in, the chunk closed every flush interval; ends once
/// asked (or the executive is gone) and the queue is empty.
fn drain(
    mut reader: TapReader,
    mut writer: FlightWriter,
    stop: &AtomicBool,
) -> Result<WriteCounts, RecordError> {
    loop {
        let mut taken = 0;
        while taken < BATCH
            && let Some(r) = reader.pop()
        {
            writer.record(r)?;
            taken += 1;
        }
        writer.tick(tunnel_timing::now_ns())?;
        if taken == 0 {
            if stop.load(Ordering::Acquire) || reader.is_abandoned() {
                // The frame side pushes nothing after it is stopped: one
                // more look takes what raced with the flag.
                while let Some(r) = reader.pop() {
                    writer.record(r)?;
                }
                return writer.finish();
            }
            std::thread::sleep(IDLE_SLEEP);
        }
    }
}
