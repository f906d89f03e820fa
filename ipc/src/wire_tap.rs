//! The wire tap of a driver process: every byte a driver reads from or writes to its
//! device's socket, handed to a recorder thread through a bounded, preallocated,
//! wait-free single-producer single-consumer byte ring ([`rtrb`]). The driver's side
//! never allocates, blocks or does I/O: a read that does not fit is not recorded and is
//! counted ([`WireTap::dropped`]), so every recorded read or write is whole.
//!
//! Each record is a 13-byte header (direction, the host's CLOCK_MONOTONIC in ns, the
//! length, little-endian) followed by the bytes.
//!
//! ```
//! use tunnel_ipc::wire_tap::{Direction, wire_tap};
//! let (mut tap, mut reader) = wire_tap(1024);
//! assert!(tap.record(Direction::Tx, 7, b"MD0000108001101\n"));
//! let mut bytes = Vec::new();
//! let r = reader.pop(&mut bytes).unwrap();
//! assert_eq!((r.direction, r.host_ns), (Direction::Tx, 7));
//! assert_eq!(bytes, b"MD0000108001101\n");
//! assert!(reader.pop(&mut bytes).is_none());
//! ```

/// Bytes of a record's header.
pub const HEADER_BYTES: usize = 13;

/// Which way the bytes went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Read from the device.
    Rx,
    /// Written to the device.
    Tx,
}

impl Direction {
    fn code(self) -> u8 {
        match self {
            Self::Rx => 0,
            Self::Tx => 1,
        }
    }

    /// The name of the direction: `rx` or `tx`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rx => "rx",
            Self::Tx => "tx",
        }
    }
}

/// The driver's end of the tap.
#[derive(Debug)]
pub struct WireTap {
    producer: rtrb::Producer<u8>,
    dropped: u64,
}

/// The recorder's end of the tap.
#[derive(Debug)]
pub struct WireTapReader {
    consumer: rtrb::Consumer<u8>,
}

/// What a record of the tap says about its bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WireRecord {
    /// Read or written.
    pub direction: Direction,
    /// When, CLOCK_MONOTONIC ns.
    pub host_ns: u64,
}

/// A tap holding `capacity_bytes` of records and headers.
pub fn wire_tap(capacity_bytes: usize) -> (WireTap, WireTapReader) {
    let (producer, consumer) = rtrb::RingBuffer::new(capacity_bytes);
    (
        WireTap {
            producer,
            dropped: 0,
        },
        WireTapReader { consumer },
    )
}

impl WireTap {
    /// Hands `bytes` to the recorder; false (and counted) when they do not fit.
    pub fn record(&mut self, direction: Direction, host_ns: u64, bytes: &[u8]) -> bool {
        let Ok(len) = u32::try_from(bytes.len()) else {
            self.dropped += 1;
            return false;
        };
        let mut header = [0u8; HEADER_BYTES];
        header[0] = direction.code();
        header[1..9].copy_from_slice(&host_ns.to_le_bytes());
        header[9..].copy_from_slice(&len.to_le_bytes());
        let Ok(mut chunk) = self.producer.write_chunk(HEADER_BYTES + bytes.len()) else {
            self.dropped += 1;
            return false;
        };
        let (first, second) = chunk.as_mut_slices();
        let mut source = header.iter().chain(bytes.iter());
        for slot in first.iter_mut().chain(second.iter_mut()) {
            *slot = source.next().copied().unwrap_or(0);
        }
        chunk.commit_all();
        true
    }

    /// Reads and writes that did not fit, so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

impl WireTapReader {
    /// The next record: its bytes into `out` (cleared first) and what they were. `None`
    /// when the ring is empty.
    pub fn pop(&mut self, out: &mut Vec<u8>) -> Option<WireRecord> {
        let mut header = [0u8; HEADER_BYTES];
        {
            let chunk = self.consumer.read_chunk(HEADER_BYTES).ok()?;
            let (a, b) = chunk.as_slices();
            for (h, v) in header.iter_mut().zip(a.iter().chain(b.iter())) {
                *h = *v;
            }
            // Not committed: the header is read again with its bytes.
        }
        let host_ns = u64::from_le_bytes(header[1..9].try_into().ok()?);
        let len = u32::from_le_bytes(header[9..].try_into().ok()?) as usize;
        // The writer commits a header and its bytes together.
        let chunk = self.consumer.read_chunk(HEADER_BYTES + len).ok()?;
        let (a, b) = chunk.as_slices();
        out.clear();
        out.extend(a.iter().chain(b.iter()).skip(HEADER_BYTES));
        chunk.commit_all();
        let direction = if header[0] == 0 {
            Direction::Rx
        } else {
            Direction::Tx
        };
        Some(WireRecord { direction, host_ns })
    }

    /// The driver's end is gone and every record has been taken.
    pub fn is_finished(&self) -> bool {
        self.consumer.is_abandoned() && self.consumer.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_wrap_around_the_ring_whole_and_in_order() {
        let (mut tap, mut reader) = wire_tap(64);
        let mut out = Vec::new();
        for k in 0..100u64 {
            let bytes = [k as u8; 20];
            assert!(tap.record(Direction::Rx, k, &bytes));
            let r = reader.pop(&mut out).unwrap();
            assert_eq!(r.host_ns, k);
            assert_eq!(out, bytes);
        }
        assert_eq!(tap.dropped(), 0);
    }

    #[test]
    fn a_record_that_does_not_fit_is_dropped_and_counted_leaving_the_others() {
        let (mut tap, mut reader) = wire_tap(64);
        assert!(tap.record(Direction::Tx, 1, &[1; 30]));
        assert!(!tap.record(Direction::Rx, 2, &[2; 30]));
        assert_eq!(tap.dropped(), 1);
        let mut out = Vec::new();
        assert_eq!(reader.pop(&mut out).unwrap().direction, Direction::Tx);
        assert_eq!(out, [1; 30]);
        assert!(reader.pop(&mut out).is_none());
        assert!(!reader.is_finished());
        drop(tap);
        assert!(reader.is_finished());
    }
}
