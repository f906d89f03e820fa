//! What a file that is not a flight recording is, said in the error: an
//! empty file, not MCAP at all, cut short before its metadata, a driver's wire
//! recording, or another MCAP file (named by what it holds).

use crate::RecordError;
use crate::info::METADATA;
use crate::scan::{End, Scan};
use crate::wire::WIRE_METADATA;
use mcap::MAGIC;
use std::collections::BTreeMap;

/// Refuses a file that is empty or does not begin with the MCAP magic.
pub(crate) fn check_magic(bytes: &[u8]) -> Result<(), RecordError> {
    if bytes.is_empty() {
        return Err(RecordError::Format(
            "an empty file (0 bytes): not a flight recording".into(),
        ));
    }
    if bytes.len() < MAGIC.len() && MAGIC.starts_with(bytes) {
        return Err(RecordError::Format(format!(
            "cut short after {} bytes, inside the MCAP magic: nothing was recorded",
            bytes.len()
        )));
    }
    if !bytes.starts_with(MAGIC) {
        return Err(RecordError::Format(
            "not an MCAP file: it does not begin with the MCAP magic bytes".into(),
        ));
    }
    Ok(())
}

/// Why an MCAP file without the `tunnel` metadata is no flight recording.
pub(crate) fn not_a_flight(
    metadata: &[String],
    topics: &BTreeMap<u16, String>,
    scanned: &Scan,
) -> RecordError {
    if metadata.iter().any(|m| m == WIRE_METADATA) {
        return RecordError::Format(format!(
            "a driver's wire recording (metadata `{WIRE_METADATA}`, from `tunnel lidar --record` or `tunnel bridge --record`): `tunnel replay` re-runs the executive's recordings (`tunnel exec --record`, `tunnel fly --record`); open this one in Foxglove or any MCAP reader"
        ));
    }
    if let End::CutShort { offset, .. } = scanned.end
        && metadata.is_empty()
    {
        return RecordError::Format(format!(
            "cut short after {offset} bytes, before its `{METADATA}` metadata: nothing of the run was written"
        ));
    }
    if !scanned.damage.is_empty() {
        let list: Vec<String> = scanned.damage.iter().map(ToString::to_string).collect();
        return RecordError::Corrupt(format!(
            "no readable `{METADATA}` metadata; {}",
            list.join("; ")
        ));
    }
    let topics: Vec<&str> = topics.values().map(String::as_str).collect();
    RecordError::Format(format!(
        "an MCAP file without the `{METADATA}` metadata (metadata {metadata:?}, topics {topics:?}): not a flight recording"
    ))
}
