//! `Recorder`: the thread that drains the executive's tap into a
//! [`FlightWriter`]. It runs at the process's ordinary scheduling (start it
//! before the frame thread takes its real-time setup); when the queue is
//! empty it sleeps [`IDLE_SLEEP`], so it never spins against the frame. On the bench it
//! also takes the simulator's truth from the bus ([`crate::truth`]).

use crate::truth::{TruthFeed, TruthSource};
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
    /// Creates `path` for the run `info` and starts draining `reader` into it, and the
    /// truth of `truth` when given (a bench run).
    pub fn start(
        reader: TapReader,
        path: &Path,
        info: &RunInfo,
        truth: Option<TruthSource>,
    ) -> Result<Self, RecordError> {
        let mut writer = FlightWriter::create(path, info)?;
        if truth.is_some() {
            writer = writer.with_truth()?;
        }
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        // The truth is subscribed to before this returns, so the run's first samples are
        // taken; the subscriber lives on the thread that made it.
        let (opened, subscribed) = std::sync::mpsc::channel();
        let handle = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || {
                let feed = truth.as_ref().map(TruthFeed::open).transpose();
                let _ = opened.send(feed.as_ref().map(|_| ()).map_err(ToString::to_string));
                drain(reader, writer, feed?, &flag)
            })
            .map_err(|source| RecordError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        match subscribed.recv() {
            Ok(Err(e)) => return Err(RecordError::Bus(e)),
            Ok(Ok(())) => {}
            Err(_) => return Err(RecordError::Panicked),
        }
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
    mut truth: Option<TruthFeed>,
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
        if let Some(feed) = truth.as_mut() {
            let now_ns = tunnel_timing::now_ns();
            taken += feed.drain(|t| writer.truth(t, now_ns))?;
        }
        writer.tick(tunnel_timing::now_ns())?;
        if taken == 0 {
            if stop.load(Ordering::Acquire) || reader.is_abandoned() {
                // The frame side pushes nothing after it is stopped: one
                // more look takes what raced with the flag, and the truth
                // published since the last turn.
                while let Some(r) = reader.pop() {
                    writer.record(r)?;
                }
                if let Some(feed) = truth.as_mut() {
                    let now_ns = tunnel_timing::now_ns();
                    feed.drain_all(|t| writer.truth(t, now_ns))?;
                }
                return writer.finish();
            }
            std::thread::sleep(IDLE_SLEEP);
        }
    }
}
