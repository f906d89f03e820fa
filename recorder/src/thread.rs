//! `Recorder`: the thread that drains the executive's tap into a
//! [`FlightWriter`]. It runs at the process's ordinary scheduling (start it
//! before the frame thread takes its real-time setup); when the queue is
//! empty it sleeps [`IDLE_SLEEP`], so it never spins against the frame. On the bench it
//! also takes the simulator's truth from the bus ([`crate::truth`]).
//!
//! A write that fails (a full disk) is logged at once, from this thread, and
//! the file is given up; the thread goes on draining the queue, counting the
//! steps it could not record, so the frame side sees nothing change and the
//! run goes on. [`Recorder::finish`] then returns [`RecordError::WriteFailed`].

use crate::truth::{TruthFeed, TruthSource};
use crate::writer::{FlightWriter, WriteCounts};
use crate::{RecordError, RunInfo};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;
use tunnel_executive::tap::{TapReader, TapRecord};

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
        let sink = Sink::new(writer, path);
        // The truth is subscribed to before this returns, so the run's first samples are
        // taken; the subscriber lives on the thread that made it.
        let (opened, subscribed) = std::sync::mpsc::channel();
        let handle = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || {
                let feed = truth.as_ref().map(TruthFeed::open).transpose();
                let _ = opened.send(feed.as_ref().map(|_| ()).map_err(ToString::to_string));
                drain(reader, sink, feed?, &flag)
            })
            .map_err(|error| RecordError::Io {
                path: path.to_path_buf(),
                error,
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
    mut sink: Sink,
    mut truth: Option<TruthFeed>,
    stop: &AtomicBool,
) -> Result<WriteCounts, RecordError> {
    loop {
        let mut taken = 0;
        while taken < BATCH
            && let Some(r) = reader.pop()
        {
            sink.record(r);
            taken += 1;
        }
        if let Some(feed) = truth.as_mut() {
            let now_ns = tunnel_timing::now_ns();
            taken += feed.drain(|t| sink.truth(t, now_ns))?;
        }
        sink.write(|w| w.tick(tunnel_timing::now_ns()));
        if taken == 0 {
            if stop.load(Ordering::Acquire) || reader.is_abandoned() {
                // The frame side pushes nothing after it is stopped: one
                // more look takes what raced with the flag, and the truth
                // published since the last turn.
                while let Some(r) = reader.pop() {
                    sink.record(r);
                }
                if let Some(feed) = truth.as_mut() {
                    let now_ns = tunnel_timing::now_ns();
                    feed.drain_all(|t| sink.truth(t, now_ns))?;
                }
                return sink.finish();
            }
            std::thread::sleep(IDLE_SLEEP);
        }
    }
}

/// The writer until its first failure; after it, the failure and the steps
/// that were not recorded.
struct Sink {
    writer: Option<FlightWriter>,
    path: PathBuf,
    failed: Option<(WriteCounts, String)>,
    steps_lost: u64,
}

impl Sink {
    fn new(writer: FlightWriter, path: &Path) -> Self {
        Self {
            writer: Some(writer),
            path: path.to_path_buf(),
            failed: None,
            steps_lost: 0,
        }
    }

    /// Writes one record of the tap, or counts its step as lost.
    fn record(&mut self, r: TapRecord) {
        if self.writer.is_none() {
            self.steps_lost += u64::from(matches!(r, TapRecord::Step(_)));
            return;
        }
        self.write(|w| w.record(r));
    }

    /// A truth sample (never an error: a write failure is kept, not returned).
    fn truth(&mut self, t: &tunnel_ipc::TruthSample, now_ns: u64) -> Result<(), RecordError> {
        self.write(|w| w.truth(t, now_ns));
        Ok(())
    }

    /// Runs `f` on the writer, if it has not failed; the first failure is
    /// logged at once and the file given up.
    fn write(&mut self, f: impl FnOnce(&mut FlightWriter) -> Result<(), RecordError>) {
        let Some(w) = self.writer.as_mut() else {
            return;
        };
        if let Err(e) = f(w) {
            let counts = w.counts();
            let why = crate::with_causes(&e);
            tracing::error!(
                steps_written = counts.steps,
                "the recording {} failed: {why}; the run goes on without it",
                self.path.display()
            );
            self.failed = Some((counts, why));
            self.writer = None;
        }
    }

    /// Closes the file; after a failure, the failure.
    fn finish(self) -> Result<WriteCounts, RecordError> {
        match (self.writer, self.failed) {
            (Some(w), _) => w.finish(),
            (None, Some((counts, why))) => Err(RecordError::WriteFailed {
                steps_written: counts.steps,
                steps_lost: self.steps_lost,
                why,
            }),
            (None, None) => unreachable!("the writer is given up only on a failure"),
        }
    }
}
