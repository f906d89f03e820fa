//! HdrHistogram interval logs (`.hlog`), the standard format read by the HdrHistogram log
//! tools (`HistogramLogProcessor`, HistogramLogAnalyzer, `hdrhistogram`'s own iterator).
//!
//! Writing and reading are **not** frame-path operations (they serialize, compress and
//! allocate): record per-interval data with [`crate::IntervalSeries`] during the run and write
//! the log after it, or from a logging thread. Values are nanoseconds; the `Interval_Max`
//! column is written in the same unit (max value divisor 1).
//!
//! ```
//! use std::time::{Duration, SystemTime};
//! use tunnel_timing::{read_hlog, HistogramBounds, HlogWriter, LatencyHistogram};
//! let mut h = LatencyHistogram::new(HistogramBounds::default()).unwrap();
//! h.record(1_000);
//! h.record(2_000);
//! let mut w = HlogWriter::new(Vec::new(), "release jitter, ns", SystemTime::now()).unwrap();
//! w.write_interval(&h, Duration::ZERO, Duration::from_secs(1), Some("jitter")).unwrap();
//! let bytes = w.into_inner();
//! let back = read_hlog(&bytes).unwrap();
//! assert_eq!(back.intervals[0].histogram.len(), 2);
//! assert_eq!(back.intervals[0].tag.as_deref(), Some("jitter"));
//! ```

use std::io::Write;
use std::time::{Duration, SystemTime};

use base64::Engine as _;
use hdrhistogram::Histogram;
use hdrhistogram::serialization::interval_log::{
    IntervalLogIterator, IntervalLogWriterBuilder, IntervalLogWriterError, LogEntry, Tag,
};
use hdrhistogram::serialization::{Deserializer, V2DeflateSerializeError, V2DeflateSerializer};

use crate::histogram::LatencyHistogram;

/// The log format version line the Java `HistogramLogWriter` writes (as a comment).
const FORMAT_VERSION_COMMENT: &str = "[Histogram log format version 1.3]";
/// The column legend line the Java writer puts before the first interval.
const LEGEND: &str =
    "\"StartTimestamp\",\"Interval_Length\",\"Interval_Max\",\"Interval_Compressed_Histogram\"\n";

/// Why writing an interval log failed.
#[derive(Debug, thiserror::Error)]
pub enum HlogWriteError {
    /// The underlying writer failed.
    #[error("writing the interval log failed: {0}")]
    Io(#[from] std::io::Error),
    /// The histogram could not be serialized (V2 + deflate).
    #[error("serializing a histogram for the interval log failed: {0:?}")]
    Serialize(V2DeflateSerializeError),
    /// The tag is empty or holds ',', ' ', '\r' or '\n'.
    #[error("invalid interval log tag {0:?}")]
    InvalidTag(String),
}

/// Writes an `.hlog`: header (comment, format version, StartTime, BaseTime, legend), then one
/// line per interval histogram, compressed with HdrHistogram's V2 deflate serializer.
pub struct HlogWriter<W: Write> {
    out: W,
    serializer: V2DeflateSerializer,
}

impl<W: Write> HlogWriter<W> {
    /// Starts a log on `out`. `comment` is written as a `#` comment line (newlines become
    /// several comment lines); `start` is both StartTime and BaseTime, so interval timestamps
    /// are offsets from it.
    pub fn new(mut out: W, comment: &str, start: SystemTime) -> Result<Self, HlogWriteError> {
        let mut serializer = V2DeflateSerializer::new();
        {
            let mut builder = IntervalLogWriterBuilder::new();
            if !comment.is_empty() {
                builder.add_comment(comment);
            }
            builder
                .add_comment(FORMAT_VERSION_COMMENT)
                .with_start_time(start)
                .with_base_time(start);
            let _headers = builder.begin_log_with(&mut out, &mut serializer)?;
        }
        out.write_all(LEGEND.as_bytes())?;
        Ok(Self { out, serializer })
    }

    /// Appends one interval: `hist` recorded from `start_offset` (since the log's start) for
    /// `duration`, with an optional tag (no ',', spaces or newlines).
    pub fn write_interval(
        &mut self,
        hist: &LatencyHistogram,
        start_offset: Duration,
        duration: Duration,
        tag: Option<&str>,
    ) -> Result<(), HlogWriteError> {
        self.write_histogram(hist.histogram(), start_offset, duration, tag)
    }

    /// Like [`Self::write_interval`] for a raw HdrHistogram.
    pub fn write_histogram(
        &mut self,
        hist: &Histogram<u64>,
        start_offset: Duration,
        duration: Duration,
        tag: Option<&str>,
    ) -> Result<(), HlogWriteError> {
        let tag = match tag {
            None => None,
            Some(t) => Some(Tag::new(t).ok_or_else(|| HlogWriteError::InvalidTag(t.into()))?),
        };
        // A builder without headers writes nothing; it only lends the writer for this line.
        let mut w =
            IntervalLogWriterBuilder::new().begin_log_with(&mut self.out, &mut self.serializer)?;
        w.write_histogram(hist, start_offset, duration, tag)
            .map_err(|e| match e {
                IntervalLogWriterError::IoError(io) => HlogWriteError::Io(io),
                IntervalLogWriterError::SerializeError(s) => HlogWriteError::Serialize(s),
            })
    }

    /// Writes a `#` comment line.
    pub fn write_comment(&mut self, comment: &str) -> Result<(), HlogWriteError> {
        let mut w =
            IntervalLogWriterBuilder::new().begin_log_with(&mut self.out, &mut self.serializer)?;
        w.write_comment(comment)?;
        Ok(())
    }

    /// Flushes and returns the underlying writer.
    pub fn into_inner(mut self) -> W {
        // A flush failure surfaces on the caller's next write or close; the bytes are in `out`.
        let _ = self.out.flush();
        self.out
    }
}

/// Why reading an interval log failed.
#[derive(Debug, thiserror::Error)]
pub enum HlogReadError {
    /// A line is neither a comment, a header, the legend nor an interval.
    #[error("interval log parse error at byte {offset}")]
    Parse {
        /// Byte offset of the line that failed.
        offset: usize,
    },
    /// An interval's histogram is not valid base64.
    #[error("interval {index}: histogram is not base64: {reason}")]
    Base64 {
        /// Index of the interval in the log.
        index: usize,
        /// Decoder message.
        reason: String,
    },
    /// An interval's histogram could not be decoded.
    #[error("interval {index}: histogram does not deserialize: {reason}")]
    Deserialize {
        /// Index of the interval in the log.
        index: usize,
        /// Deserializer message.
        reason: String,
    },
}

/// One interval read back from an `.hlog`.
#[derive(Debug, Clone)]
pub struct HlogInterval {
    /// The interval's tag, if any.
    pub tag: Option<String>,
    /// Start of the interval, as written (offset from BaseTime when present).
    pub start: Duration,
    /// Length of the interval.
    pub duration: Duration,
    /// The `Interval_Max` column (ns here).
    pub max: f64,
    /// The decoded histogram.
    pub histogram: Histogram<u64>,
}

/// A parsed `.hlog`.
#[derive(Debug, Clone, Default)]
pub struct HlogFile {
    /// `#[StartTime: ...]`, since the Unix epoch.
    pub start_time: Option<Duration>,
    /// `#[BaseTime: ...]`, since the Unix epoch.
    pub base_time: Option<Duration>,
    /// The interval histograms, in file order.
    pub intervals: Vec<HlogInterval>,
}

/// Parses a whole `.hlog` with HdrHistogram's interval log reader and decodes every histogram.
pub fn read_hlog(bytes: &[u8]) -> Result<HlogFile, HlogReadError> {
    let mut file = HlogFile::default();
    let mut de = Deserializer::new();
    for entry in IntervalLogIterator::new(bytes) {
        match entry.map_err(|e| match e {
            hdrhistogram::serialization::interval_log::LogIteratorError::ParseError { offset } => {
                HlogReadError::Parse { offset }
            }
        })? {
            LogEntry::StartTime(t) => file.start_time = Some(t),
            LogEntry::BaseTime(t) => file.base_time = Some(t),
            LogEntry::Interval(ih) => {
                let index = file.intervals.len();
                let raw = base64::engine::general_purpose::STANDARD
                    .decode(ih.encoded_histogram())
                    .map_err(|e| HlogReadError::Base64 {
                        index,
                        reason: e.to_string(),
                    })?;
                let histogram: Histogram<u64> =
                    de.deserialize(&mut raw.as_slice()).map_err(|e| {
                        HlogReadError::Deserialize {
                            index,
                            reason: format!("{e:?}"),
                        }
                    })?;
                file.intervals.push(HlogInterval {
                    tag: ih.tag().map(|t| t.as_str().to_owned()),
                    start: ih.start_timestamp(),
                    duration: ih.duration(),
                    max: ih.max(),
                    histogram,
                });
            }
        }
    }
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::histogram::HistogramBounds;

    #[test]
    fn bad_tag_is_an_error() {
        let h = LatencyHistogram::new(HistogramBounds::default()).unwrap();
        let mut w = HlogWriter::new(Vec::new(), "", SystemTime::now()).unwrap();
        assert!(matches!(
            w.write_interval(&h, Duration::ZERO, Duration::from_secs(1), Some("a,b")),
            Err(HlogWriteError::InvalidTag(_))
        ));
    }

    #[test]
    fn garbage_is_a_parse_error() {
        assert!(matches!(
            read_hlog(b"Tag=x,not,a,line\n"),
            Err(HlogReadError::Parse { .. }) | Err(HlogReadError::Base64 { .. })
        ));
    }
}
