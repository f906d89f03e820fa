//! A chunk's records, read only once the whole chunk decompressed and passed
//! its CRC, with every length bounded so that a damaged one is an error, not
//! an allocation of its size.
//!
//! [`mcap::sans_io::linear_reader::LinearReader`] reads the chunk record with
//! `prevalidate_chunk_crcs` (it decompresses the chunk's `uncompressed_size`
//! bytes and checks their CRC before it parses a record) and a
//! `record_length_limit` (a chunk larger than the limit, or a record in it, is
//! refused before anything is allocated for it).

use mcap::McapResult;
use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

/// The largest chunk read when the summary does not give its size: the
/// writer closes a chunk once it passes 4 MiB (by at most a step's records),
/// so a larger size is a damaged length.
pub(crate) const CHUNK_LIMIT: usize = 64 << 20;

/// The records of the chunk `record` (its opcode, length and body), none
/// longer than `limit` bytes decompressed.
pub(crate) fn records(record: &[u8], limit: usize) -> McapResult<Vec<Record<'static>>> {
    let options = LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_skip_end_magic(true)
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(limit.max(record.len()));
    let mut reader = LinearReader::new_with_options(options);
    let mut rest = record;
    let mut out = Vec::new();
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { data, opcode } => {
                out.push(mcap::parse_record(opcode, data)?.into_owned());
            }
        }
    }
    Ok(out)
}
