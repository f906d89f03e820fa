//! Damage anywhere in a real recording (the committed fixture, a flight the
//! executive recorded) is reported as damage, never a crash and never a
//! sound file: a byte flipped in a chunk, in the summary or the footer, in
//! the closing magic or a record's length; a file cut after its writer
//! finished; two recordings run together.

use mcap::MAGIC;
use tunnel_recorder::{RecordError, Recording};

/// The committed fixture's bytes.
fn fixture() -> Vec<u8> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/straight.mcap"
    );
    std::fs::read(path).unwrap()
}

/// The fixture's chunks: (offset, length of the record).
fn chunks(bytes: &[u8]) -> Vec<(usize, usize)> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let mut c: Vec<_> = summary
        .chunk_indexes
        .iter()
        .map(|c| (c.chunk_start_offset as usize, c.chunk_length as usize))
        .collect();
    c.sort_unstable();
    c
}

/// The records from `at` to the footer: (offset, opcode).
fn records(bytes: &[u8], mut at: usize) -> impl Iterator<Item = (usize, u8)> + '_ {
    std::iter::from_fn(move || {
        let op = *bytes.get(at)?;
        let len = u64::from_le_bytes(bytes.get(at + 1..at + 9)?.try_into().ok()?);
        let r = (at, op);
        at += 9 + len as usize;
        (op != 0x02).then_some(r)
    })
}

/// What reading `bytes` says: its damage as text, or the error it is refused with.
fn said(bytes: &[u8]) -> Result<Vec<String>, RecordError> {
    Recording::from_bytes(bytes).map(|r| r.damage.iter().map(ToString::to_string).collect())
}

/// Flips `offsets` one at a time (xor `x`) and asserts that each is reported
/// as damage (a corrupt file, or damage listed), never read as sound, and
/// never a panic or an abort.
fn assert_each_flip_is_damage(bytes: &[u8], offsets: impl Iterator<Item = usize>, x: u8) -> usize {
    let mut n = 0;
    let mut e = bytes.to_vec();
    for o in offsets {
        e[o] ^= x;
        match said(&e) {
            Ok(damage) => assert!(!damage.is_empty(), "byte {o} ^ {x:#04x}: read as sound"),
            Err(err) => assert!(
                matches!(err, RecordError::Corrupt(_)),
                "byte {o} ^ {x:#04x}: {err}"
            ),
        }
        e[o] ^= x;
        n += 1;
    }
    n
}

#[test]
fn every_byte_flipped_in_a_chunk_is_damage_never_a_crash() {
    let bytes = fixture();
    let c = chunks(&bytes);
    // The first chunk (schemas and channels) byte by byte, with two values.
    let (at, len) = c[0];
    assert_each_flip_is_damage(&bytes, at..at + len, 0xff);
    assert_each_flip_is_damage(&bytes, at..at + len, 0x01);
    // The data chunk: its header and the start of its compressed records byte
    // by byte, then every 61st byte to its end.
    let (at, len) = c[1];
    let head = at..at + 2048;
    let rest = (at + 2048..at + len).step_by(61);
    let n = assert_each_flip_is_damage(&bytes, head.chain(rest), 0xff);
    assert!(n > 10_000, "{n} flips");
}

#[test]
fn a_byte_flipped_in_the_summary_or_footer_is_damage_and_its_counts_are_not_used() {
    let bytes = fixture();
    let footer = mcap::read::footer(&bytes).unwrap();
    let start = footer.summary_start as usize;
    // The summary every 5th byte; the footer (opcode, length, fields) byte by byte.
    let footer_at = bytes.len() - MAGIC.len() - 29;
    let offsets = (start..footer_at)
        .step_by(5)
        .chain(footer_at..footer_at + 29);
    assert_each_flip_is_damage(&bytes, offsets.clone(), 0x01);
    for o in offsets.step_by(3) {
        let mut e = bytes.clone();
        e[o] ^= 0x01;
        let rec = Recording::from_bytes(&e).unwrap();
        let listed = rec.listed.map(|l| l.frames);
        assert!(
            listed.is_none() || listed == Some(120),
            "byte {o}: {listed:?}"
        );
        assert_eq!(rec.frames(), 120, "byte {o}");
    }
    // A flip in the statistics' message count (its byte 6: 2^48 more
    // messages): the damage is named.
    let stats = records(&bytes, start).find(|r| r.1 == 0x0b).unwrap().0;
    let mut e = bytes.clone();
    e[stats + 9 + 6] ^= 0x01;
    let damage = said(&e).unwrap().join("\n");
    assert!(damage.contains("the summary fails its CRC"), "{damage}");
}

#[test]
fn a_file_without_its_whole_closing_magic_is_damage() {
    let bytes = fixture();
    let n = bytes.len();
    for cut in 1..=MAGIC.len() {
        let damage = said(&bytes[..n - cut]).unwrap().join("\n");
        assert!(damage.contains("closing magic"), "cut {cut}: {damage}");
    }
    assert_each_flip_is_damage(&bytes, n - MAGIC.len()..n, 0x01);
}

#[test]
fn a_file_cut_after_its_writer_finished_says_it_was_truncated_after_it_was_written() {
    let bytes = fixture();
    for cut in [9, 20, 37, 200, 1000] {
        let rec = Recording::from_bytes(&bytes[..bytes.len() - cut]).unwrap();
        assert!(rec.truncated, "cut {cut}");
        let damage: Vec<String> = rec.damage.iter().map(ToString::to_string).collect();
        assert!(
            damage
                .iter()
                .any(|d| d.contains("truncated after it was written")),
            "cut {cut}: {damage:?}"
        );
    }
}

#[test]
fn a_second_recording_after_the_footer_is_damage() {
    let bytes = fixture();
    let twice = [bytes.as_slice(), bytes.as_slice()].concat();
    let damage = said(&twice).unwrap().join("\n");
    let at = format!("data after the footer at offset {}", bytes.len());
    assert!(damage.contains(&at), "{damage}");
}

#[test]
fn damage_to_a_metadata_key_is_corruption_first() {
    let bytes = fixture();
    let meta = 37..5029;
    let key = b"\x06\x00\x00\x00config";
    let at = meta.start
        + bytes[meta]
            .windows(key.len())
            .position(|w| w == key)
            .unwrap();
    let mut e = bytes.clone();
    e[at + 5] ^= 0x01;
    let err = Recording::from_bytes(&e).unwrap_err();
    let text = err.to_string();
    assert!(
        matches!(err, RecordError::Corrupt(_)) && text.contains("data section fails its CRC"),
        "{text}"
    );
}

#[test]
fn a_damaged_length_names_the_record_where_the_walk_lost_its_place() {
    let bytes = fixture();
    // The header's length (offset 8 + 1), the metadata's (37 + 1).
    for (at, name) in [
        (9 + 1, "the header record at offset 8"),
        (38 + 1, "the metadata record at offset 37"),
    ] {
        let mut e = bytes.clone();
        e[at] ^= 0x01;
        let rec = Recording::from_bytes(&e);
        let damage = match &rec {
            Ok(r) => r
                .damage
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join("\n"),
            Err(err) => err.to_string(),
        };
        assert!(damage.contains(name), "byte {at}: {damage}");
        assert!(
            !damage.contains("next chunk")
                || damage.contains("the next chunk the summary lists, at offset 9716"),
            "byte {at}: {damage}"
        );
        if let Ok(r) = rec {
            assert_eq!(r.continuous_frames(), 120, "byte {at}: no chunk was lost");
        }
    }
}
